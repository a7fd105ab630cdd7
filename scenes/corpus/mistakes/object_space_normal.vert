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

const vec3 Ia = vec3(0.2, 0.2, 0.2);
const vec3 If = vec3(0.8, 0.8, 0.8);
const vec3 focus = vec3(1.0, 1.0, 1.0);   // SCA

out vec3 fcolor;

vec3 difusa(vec3 N, vec3 L) {
    return If * matdiff * max(0.0, dot(L, N));
}

vec3 especular(vec3 N, vec3 L, vec3 V) {
    if (dot(N, L) < 0.0 || matshin == 0.0)
        return vec3(0.0);
    vec3 R = reflect(-L, N);
    float rv = max(0.0, dot(R, V));
    return If * matspec * pow(rv, matshin);
}

void main() {
    vec4 vSCO = view * TG * vec4(vertex, 1.0);
    vec3 N = normalize(normal);
    vec3 L = normalize((view * vec4(focus, 1.0)).xyz - vSCO.xyz);
    vec3 V = normalize(-vSCO.xyz);
    fcolor = Ia * matamb + difusa(N, L) + especular(N, L, V);
    gl_Position = proj * vSCO;
}
