TEMPLATE    = app
QT         += opengl 

INCLUDEPATH +=  /assig/idi/Model

FORMS += MyForm.ui

HEADERS += MyForm.h MyGLWidget.h

SOURCES += main.cpp \
        MyForm.cpp MyGLWidget.cpp 

SOURCES += /assig/idi/Model/model.cpp
