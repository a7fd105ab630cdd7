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
vec3 posFocus = vec3(1, 1, 1);

out vec3 fcolor;

void main() {
    mat4 MV = view * TG;
    vec3 p = (MV * vec4(vertex, 1.0)).xyz;
    vec3 n = normalize(inverse(transpose(mat3(MV))) * normal);
    vec3 l = normalize((view * vec4(posFocus, 1.0)).xyz - p);
    vec3 ambient = llumAmbient;               // ambient term
    vec3 diffuse = colorFocus * matdiff * max(0.0, dot(n, l));
    fcolor = ambient + diffuse;
    gl_Position = proj * vec4(p, 1.0);
}
