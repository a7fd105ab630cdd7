// MyGLWidget.cpp
#include "MyGLWidget.h"
#include <iostream>
#include <stdio.h>

#define printOpenGLError() printOglError(__FILE__, __LINE__)
#define CHECK() printOglError(__FILE__, __LINE__,__FUNCTION__)
#define DEBUG() std::cout << __FILE__ << " " << __LINE__ << " " << __FUNCTION__ << std::endl;

int MyGLWidget::printOglError(const char file[], int line, const char func[])
{
    GLenum glErr;
    int    retCode = 0;

    glErr = glGetError();
    const char * error = 0;
    switch (glErr)
    {
        case 0x0500:
            error = "GL_INVALID_ENUM";
            break;
        default:
            error = "unknown error!";
    }
    if (glErr != GL_NO_ERROR)
    {
        printf("glError in file %s @ line %d: %s function: %s\n",
                             file, line, error, func);
        retCode = 1;
    }
    return retCode;
}

MyGLWidget::~MyGLWidget() {
}

void MyGLWidget::initializeGL ()
{
  BL3GLWidget::initializeGL();
  posFocusLoc = glGetUniformLocation (program->programId(), "posFocus");
  colFocusLoc = glGetUniformLocation (program->programId(), "colorFocus");
  llumAmbientLoc = glGetUniformLocation (program->programId(), "llumAmbient");
  posFocus = glm::vec3(1, 1, 1);
  colFocus = glm::vec3(0.8, 0.8, 0.8);
  llumAmbient = glm::vec3(0.2, 0.2, 0.2);
  enviaFocus();
}

void MyGLWidget::enviaFocus ()
{
  glUniform3fv (posFocusLoc, 1, &posFocus[0]);
  glUniform3fv (colFocusLoc, 1, &colFocus[0]);
  glUniform3fv (llumAmbientLoc, 1, &llumAmbient[0]);
}

void MyGLWidget::paintGL ()
{
  BL3GLWidget::paintGL();
}

void MyGLWidget::iniMaterialTerra ()
{
  // Donem valors al material del terra
  //amb = glm::vec3(0.2,0,0.2);
  //diff = glm::vec3(0.8,0,0.8);
  amb = glm::vec3(0, 0, 0.2);
  diff = glm::vec3(0, 0, 0.8);
  spec = glm::vec3(1, 1, 1);
  shin = 100;
}

void MyGLWidget::mouseMoveEvent(QMouseEvent *e)
{
  makeCurrent();
  // Aqui cal que es calculi i s'apliqui la rotacio o el zoom com s'escaigui...
  if (DoingInteractive == ROTATE)
  {
    // Fem la rotació
    angleY += (e->x() - xClick) * M_PI / ample;
    viewTransform ();
  }

  xClick = e->x();
  yClick = e->y();

  update ();
}

void MyGLWidget::keyPressEvent(QKeyEvent* event) {
  makeCurrent();
  switch (event->key()) {
  case Qt::Key_K: {
    posFocus.x -= 0.1;
    enviaFocus();
    break;
	}
  case Qt::Key_L: {
    posFocus.x += 0.1;
    enviaFocus();
    break;
	}
  default: BL3GLWidget::keyPressEvent(event); break;
  }
  update();
}
