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
vec3 posFocus = vec3(1.0, 1.0, 1.0);   // world space

out vec3 fcolor;

vec3 Diffuse(vec3 N, vec3 L) {
    // cos(phi) = dot(L, N)
    return colorFocus * matdiff * dot(L, N);
}

vec3 Specular(vec3 N, vec3 L, vec3 P) {
    if (dot(N, L) < 0.0 || matshin == 0.0)
        return vec3(0.0);
    vec3 R = reflect(-L, N);
    vec3 V = normalize(-P);
    float cosA = dot(R, V);
    if (cosA < 0.0)
        return vec3(0.0);
    return matspec * colorFocus * pow(cosA, matshin);
}

void main() {
    vec4 P = view * TG * vec4(vertex, 1.0);
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize(vec3(view * vec4(posFocus, 1.0)) - P.xyz);
    fcolor = llumAmbient * matamb + Diffuse(N, L) + Specular(N, L, P.xyz);
    gl_Position = proj * P;
}
