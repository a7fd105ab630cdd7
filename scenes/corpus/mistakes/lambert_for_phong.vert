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

vec3 llumAmbient = vec3(0.2, 0.2, 0.2);
vec3 colorFocus = vec3(0.8, 0.8, 0.8);
vec3 posFocus = vec3(1, 1, 1);  // en SCA

out vec3 fcolor;

vec3 Ambient() {
    return llumAmbient * matamb;
}

vec3 Difus (vec3 NormSCO, vec3 L, vec3 colFocus)
{
    vec3 colRes = vec3(0);
    if (dot (L, NormSCO) > 0)
      colRes = colFocus * matdiff * dot (L, NormSCO);
    return (colRes);
}

vec3 Especular (vec3 NormSCO, vec3 L, vec4 vertSCO, vec3 colFocus)
{
    vec3 colRes = vec3(0);
    if ((dot (NormSCO, L) < 0) || (matshin == 0))
      return colRes;
    vec3 R = reflect (-L, NormSCO);
    vec3 V = normalize (-vertSCO.xyz);
    if (dot (R, V) < 0)
      return colRes;
    float shine = pow (dot (R, V), matshin);
    return (matspec * colFocus * shine);
}

void main()
{
    vec4 vertSCO = view * TG * vec4 (vertex, 1.0);
    mat3 NormalMatrix = inverse (transpose (mat3 (view * TG)));
    vec3 NormSCO = normalize (NormalMatrix * normal);
    vec4 focusSCO = view * vec4 (posFocus, 1.0);
    vec3 L = normalize (focusSCO.xyz - vertSCO.xyz);
    // TODO exercici 2: afegir Especular
    fcolor = Ambient () + Difus (NormSCO, L, colorFocus);
    gl_Position = proj * vertSCO;
}
