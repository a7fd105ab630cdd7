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

vec3 llumAmbient = vec3(0.2);
vec3 colorFocus = vec3(0.8);
vec3 posFocus = vec3(1.0);   // SCA

out vec3 fcolor;

void main() {
    vec4 vSCO = view * TG * vec4(vertex, 1.0);
    mat4 NormalMatrix = inverse(transpose(view * TG));
    vec3 N = normalize(NormalMatrix * normal);
    vec3 L = normalize((view * vec4(posFocus, 1.0)).xyz - vSCO.xyz);
    fcolor = llumAmbient * matamb + colorFocus * matdiff * max(0.0, dot(N, L));
    gl_Position = proj * vSCO;
}
