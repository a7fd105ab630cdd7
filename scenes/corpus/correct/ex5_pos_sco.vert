#version 330 core
// Ex 5: com diu l'enunciat, la posició del focus ja la passo en SCO des del MyGLWidget
// (posFocusSCO = View * vec4(pos, 1)), així aquí no cal multiplicar per la view.

in vec3 vertex;
in vec3 normal;

in vec3 matamb;
in vec3 matdiff;
in vec3 matspec;
in float matshin;

uniform mat4 proj;
uniform mat4 view;
uniform mat4 TG;

uniform vec3 posFocus;     // JA EN SCO
uniform vec3 colorFocus;
uniform vec3 llumAmbient;

out vec3 fcolor;

vec3 Ambient() {
    return llumAmbient * matamb;
}

vec3 Difus(vec3 N, vec3 L, vec3 colF) {
    vec3 res = vec3(0);
    if (dot(L, N) > 0)
        res = colF * matdiff * dot(L, N);
    return res;
}

vec3 Especular(vec3 N, vec3 L, vec3 vSCO, vec3 colF) {
    if (dot(N, L) < 0 || matshin == 0)
        return vec3(0);
    vec3 R = reflect(-L, N);
    vec3 V = normalize(-vSCO);
    if (dot(R, V) < 0)
        return vec3(0);
    return matspec * colF * pow(dot(R, V), matshin);
}

void main() {
    vec3 vSCO = (view * TG * vec4(vertex, 1.0)).xyz;
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize(posFocus - vSCO);

    fcolor = Ambient() + Difus(N, L, colorFocus) + Especular(N, L, vSCO, colorFocus);
    gl_Position = proj * vec4(vSCO, 1.0);
}
