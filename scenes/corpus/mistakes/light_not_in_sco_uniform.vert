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

uniform vec3 posFocus;
uniform vec3 colorFocus;
uniform vec3 llumAmbient;

out vec3 fcolor;

vec3 phong(vec3 P, vec3 N, vec3 L) {
    vec3 col = llumAmbient * matamb;
    float d = dot(N, L);
    if (d > 0.0) col += colorFocus * matdiff * d;
    if (d < 0.0 || matshin == 0.0) return col;
    vec3 R = reflect(-L, N);
    float s = dot(R, normalize(-P));
    if (s > 0.0) col += colorFocus * matspec * pow(s, matshin);
    return col;
}

void main() {
    vec4 P = view * TG * vec4(vertex, 1.0);
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize(posFocus - P.xyz);
    fcolor = phong(P.xyz, N, L);
    gl_Position = proj * P;
}
