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

// llum (la passa el MyGLWidget)
uniform vec3 posLlum;   // SCA
uniform vec3 colLlum;
uniform vec3 ambLlum;

out vec3 fcolor;

void main() {
    vec4 P = view * TG * vec4(vertex, 1.0);
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize((view * vec4(posLlum, 1.0)).xyz - P.xyz);
    vec3 V = normalize(-P.xyz);

    vec3 amb = ambLlum * matamb;
    vec3 dif = colLlum * matdiff * max(0.0, dot(N, L));
    vec3 esp = vec3(0.0);
    if (dot(N, L) >= 0.0 && matshin > 0.0) {
        vec3 R = reflect(-L, N);
        esp = matspec * colLlum * pow(max(0.0, dot(R, V)), matshin);
    }
    fcolor = amb + dif + esp;
    gl_Position = proj * P;
}
