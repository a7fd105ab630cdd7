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

// llum de l'escena
vec3 llumAmbient = vec3(0.2, 0.2, 0.2);
vec3 colorFocus  = vec3(0.8, 0.8, 0.8);
vec3 posFocus    = vec3(1, 1, 1);  // en SCA

out vec3 fcolor;

vec3 Ambient() {
    return llumAmbient * matamb;
}

vec3 Difus (vec3 NormSCO, vec3 L, vec3 colFocus) {
    vec3 colRes = vec3(0);
    float cosFi = dot (L, NormSCO);
    if (cosFi > 0)
        colRes = colFocus * matdiff * cosFi;
    return colRes;
}

vec3 Especular (vec3 NormSCO, vec3 L, vec4 vertSCO, vec3 colFocus) {
    vec3 colRes = vec3(0);
    // si la llum ve de darrera o el material és mate no fem res
    if ((dot (NormSCO, L) < 0) || (matshin == 0))
        return colRes;
    vec3 R = reflect (-L, NormSCO);
    vec3 V = normalize (-vertSCO.xyz);
    float cosAlfa = dot (R, V);
    if (cosAlfa < 0)
        return colRes;
    return matspec * colFocus * pow (cosAlfa, matshin);
}

void main() {
    vec4 vSCO = view * TG * vec4 (vertex, 1.0);
    // la inversa de la transposada és igual a la transposada de la inversa
    mat3 NM = transpose (inverse (mat3 (view * TG)));
    vec3 nSCO = normalize (NM * normal);
    vec4 fSCO = view * vec4 (posFocus, 1.0);
    vec3 L = normalize (fSCO.xyz - vSCO.xyz);

    fcolor = Ambient () + Difus (nSCO, L, colorFocus) + Especular (nSCO, L, vSCO, colorFocus);
    gl_Position = proj * view * TG * vec4 (vertex, 1.0);
}
