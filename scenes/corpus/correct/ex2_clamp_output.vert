#version 330 core
// Phong; I clamp the final colour to [0,1] since the framebuffer can't show more anyway.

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
vec3 posFocus = vec3(1, 1, 1);  // SCA

out vec3 fcolor;

vec3 lambert(vec3 N, vec3 L) {
    return colorFocus * matdiff * max(dot(L, N), 0.0);
}

vec3 phongSpec(vec3 N, vec3 L, vec3 P) {
    if (dot(N, L) < 0.0 || matshin == 0.0)
        return vec3(0.0);
    vec3 R = reflect(-L, N);
    vec3 V = normalize(-P);
    float k = dot(R, V);
    return k < 0.0 ? vec3(0.0) : matspec * colorFocus * pow(k, matshin);
}

void main() {
    vec3 P = vec3(view * TG * vec4(vertex, 1.0));
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize(vec3(view * vec4(posFocus, 1.0)) - P);
    vec3 col = llumAmbient * matamb + lambert(N, L) + phongSpec(N, L, P);
    fcolor = clamp(col, 0.0, 1.0);
    gl_Position = proj * view * TG * vec4(vertex, 1.0);
}
