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

// Ex 5: posicio i color del focus com a uniforms; la llum ambient la deixo fixa
// (l'enunciat diu que "podem", no que calgui)
uniform vec3 posFocus, colorFocus;
vec3 llumAmbient = vec3(0.2, 0.2, 0.2);

out vec3 fcolor;

vec3 Ambient() { return llumAmbient * matamb; }

vec3 Difus(vec3 NormSCO, vec3 L) {
    float c = dot(L, NormSCO);
    if (c > 0) return colorFocus * matdiff * c;
    else return vec3(0);
}

vec3 Especular(vec3 NormSCO, vec3 L, vec3 vertSCO) {
    if (dot(NormSCO, L) < 0 || matshin == 0) return vec3(0);
    vec3 R = reflect(-L, NormSCO);
    vec3 V = normalize(-vertSCO);
    float c = dot(R, V);
    if (c < 0) return vec3(0);
    return matspec * colorFocus * pow(c, matshin);
}

void main() {
    vec3 vertSCO = vec3(view * TG * vec4(vertex, 1.0));
    vec3 NormSCO = normalize(transpose(inverse(mat3(view * TG))) * normal);
    vec3 L = normalize(vec3(view * vec4(posFocus, 1.0)) - vertSCO);
    fcolor = Ambient() + Difus(NormSCO, L) + Especular(NormSCO, L, vertSCO);
    gl_Position = proj * view * TG * vec4(vertex, 1.0);
}
