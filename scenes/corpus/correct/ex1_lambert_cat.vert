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

// Valors per als components que necessitem del focus de llum
vec3 llumAmbient = vec3(0.2, 0.2, 0.2);
vec3 colorFocus = vec3(0.8, 0.8, 0.8);
vec3 posFocus = vec3(1, 1, 1);  // en SCA

out vec3 fcolor;

vec3 Ambient() {
    return llumAmbient * matamb;
}

vec3 Difus (vec3 NormSCO, vec3 L, vec3 colFocus)
{
    // Sols retorna el terme de Lambert (sense ambient)
    vec3 colRes = vec3(0);
    if (dot (L, NormSCO) > 0)
      colRes = colFocus * matdiff * dot (L, NormSCO);
    return (colRes);
}

void main()
{
    // Exercici 1: tot en SCO
    vec4 vertexSCO = view * TG * vec4 (vertex, 1.0);

    // matriu per passar les normals a SCO
    mat3 NormalMatrix = inverse (transpose (mat3 (view * TG)));
    vec3 normalSCO = normalize (NormalMatrix * normal);

    // el focus ens el donen en SCA -> el passem a SCO amb la view
    vec3 focusSCO = (view * vec4 (posFocus, 1.0)).xyz;
    vec3 Lvec = normalize (focusSCO - vertexSCO.xyz);

    fcolor = Ambient () + Difus (normalSCO, Lvec, colorFocus);
    gl_Position = proj * vertexSCO;
}
