#version 330 core

in vec3 vertex;
in vec3 normal;

in vec3 matamb;
in vec3 matdiff;
in vec3 matspec;
in float matshin;

uniform mat4 proj;
uniform mat4 view;
uniform mat4 TG;

// Exercici 5: ara els passa el MyGLWidget
uniform vec3 posFocus;     // en SCA (el mouen les tecles K i L)
uniform vec3 colorFocus;
uniform vec3 llumAmbient;

out vec3 fcolor;

vec3 Ambient() {
    return llumAmbient * matamb;
}

vec3 Difus (vec3 NormSCO, vec3 L, vec3 colFocus)
{
    // Sols retorna el terme de Lambert (sense ambient)
    // s'assumeix que els vectors que rep com a paràmetres estan normalitzats
    vec3 colRes = vec3(0);
    if (dot (L, NormSCO) > 0)
      colRes = colFocus * matdiff * dot (L, NormSCO);
    return (colRes);
}

vec3 Especular (vec3 NormSCO, vec3 L, vec4 vertSCO, vec3 colFocus)
{
    vec3 colRes = vec3(0);
    // Si la llum ve de darrera o el material és mate no fem res
    if ((dot (NormSCO, L) < 0) || (matshin == 0))
      return colRes;

    vec3 R = reflect (-L, NormSCO);
    vec3 V = normalize (-vertSCO.xyz);   // la càmera és a (0,0,0) en SCO

    if (dot (R, V) < 0)
      return colRes;

    float shine = pow (dot (R, V), matshin);
    return (matspec * colFocus * shine);
}

void main()
{
    mat4 VM = view * TG;
    vec4 vSCO = VM * vec4 (vertex, 1.0);
    vec3 NSCO = normalize (inverse (transpose (mat3 (VM))) * normal);
    vec3 focSCO = (view * vec4 (posFocus, 1.0)).xyz;
    vec3 LSCO = normalize (focSCO - vSCO.xyz);

    fcolor = Ambient () + Difus (NSCO, LSCO, colorFocus) + Especular (NSCO, LSCO, vSCO, colorFocus);
    gl_Position = proj * VM * vec4 (vertex, 1.0);
}
