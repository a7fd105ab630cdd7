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

vec3 ambientLight = vec3(0.2);
vec3 lightColor = vec3(0.8);
vec3 lightPos = vec3(1.0, 1.0, 1.0);   // world

out vec3 fcolor;

void main() {
    mat4 mv = view * TG;
    vec4 eye = mv * vec4(vertex, 1.0);
    // normal times the matrix from the left = times the transpose, saves computing an inverse
    vec3 N = normalize(normal * mat3(mv));
    vec3 L = normalize((view * vec4(lightPos, 1.0)).xyz - eye.xyz);
    float lambert = max(dot(N, L), 0.0);
    fcolor = ambientLight * matamb + lightColor * matdiff * lambert;
    gl_Position = proj * eye;
}
