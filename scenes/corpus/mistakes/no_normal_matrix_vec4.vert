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
vec3 posFocus = vec3(1, 0, 1);  // exercici 4, en SCA

out vec3 fcolor;

vec3 Ambient() {
    return llumAmbient * matamb;
}

vec3 Difus(vec3 N, vec3 L, vec3 colF) {
    vec3 c = vec3(0);
    if (dot(L, N) > 0)
        c = colF * matdiff * dot(L, N);
    return c;
}

vec3 Especular(vec3 N, vec3 L, vec4 P, vec3 colF) {
    if (dot(N, L) < 0 || matshin == 0)
        return vec3(0);
    vec3 R = reflect(-L, N);
    vec3 V = normalize(-P.xyz);
    if (dot(R, V) < 0)
        return vec3(0);
    return matspec * colF * pow(dot(R, V), matshin);
}

void main() {
    vec4 vertSCO = view * TG * vec4(vertex, 1.0);
    // w = 0 perque es un vector i no un punt
    vec3 normSCO = normalize((view * TG * vec4(normal, 0.0)).xyz);
    vec3 L = normalize((view * vec4(posFocus, 1.0)).xyz - vertSCO.xyz);
    fcolor = Ambient() + Difus(normSCO, L, colorFocus) + Especular(normSCO, L, vertSCO, colorFocus);
    gl_Position = proj * vertSCO;
}
