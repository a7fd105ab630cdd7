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
vec3 posFocus = vec3(1, 1, 1);  // en SCA

out vec3 fcolor;

vec3 Ambient() {
    return llumAmbient * matamb;
}

vec3 Difus(vec3 N, vec3 L, vec3 colF) {
    if (dot(L, N) > 0.0)
        return colF * matdiff * dot(L, N);
    return vec3(0.0);
}

vec3 Especular(vec3 N, vec3 L, vec3 posSCO, vec3 colF) {
    if (dot(N, L) < 0.0 || matshin == 0.0)
        return vec3(0.0);
    // R = reflexió de L respecte N (sense fer servir reflect)
    vec3 R = 2.0 * dot(N, L) * N - L;
    vec3 V = normalize(vec3(0.0) - posSCO);   // l'observador és a l'origen en SCO
    float rv = dot(R, V);
    if (rv < 0.0)
        return vec3(0.0);
    return matspec * colF * pow(rv, matshin);
}

void main() {
    vec3 posSCO = (view * TG * vec4(vertex, 1.0)).xyz;
    mat3 normalMat = inverse(transpose(mat3(view * TG)));
    vec3 N = normalize(normalMat * normal);
    vec3 focSCO = vec3(view * vec4(posFocus, 1.0));
    vec3 L = normalize(focSCO - posSCO);

    vec3 color = Ambient();
    color += Difus(N, L, colorFocus);
    color += Especular(N, L, posSCO, colorFocus);
    fcolor = color;

    gl_Position = proj * vec4(posSCO, 1.0);
}
