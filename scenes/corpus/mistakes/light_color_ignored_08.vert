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

uniform vec3 posFocus;    // SCA
uniform vec3 colorFocus;
uniform vec3 llumAmbient;

out vec3 fcolor;

vec3 Ambient() {
    return llumAmbient * matamb;
}

vec3 Difus(vec3 N, vec3 L, vec3 colF) {
    if (dot(L, N) > 0.0)
        return colF * matdiff * dot(L, N);
    return vec3(0.0);
}

vec3 Especular(vec3 N, vec3 L, vec3 P, vec3 colF) {
    if (dot(N, L) < 0.0 || matshin == 0.0)
        return vec3(0.0);
    vec3 R = reflect(-L, N);
    float rv = dot(R, normalize(-P));
    if (rv < 0.0)
        return vec3(0.0);
    return matspec * colF * pow(rv, matshin);
}

void main() {
    vec3 P = (view * TG * vec4(vertex, 1.0)).xyz;
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize((view * vec4(posFocus, 1.0)).xyz - P);
    vec3 colF = vec3(0.8, 0.8, 0.8);
    fcolor = Ambient() + Difus(N, L, colF) + Especular(N, L, P, colF);
    gl_Position = proj * vec4(P, 1.0);
}
