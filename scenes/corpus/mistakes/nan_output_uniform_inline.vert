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

void main() {
    mat4 MV = view * TG;
    vec4 p = MV * vec4(vertex, 1.0);
    vec3 N = normalize(inverse(transpose(mat3(MV))) * normal);
    vec3 L = normalize((view * vec4(posFocus, 1.0)).xyz - p.xyz);
    vec3 V = normalize(-p.xyz);
    vec3 R = reflect(-L, N);

    float kd = max(0.0, dot(N, L));
    float ks = 0.0;
    if (dot(N, L) >= 0.0 && matshin != 0.0)
        ks = pow(dot(R, V), matshin);

    fcolor = llumAmbient * matamb + colorFocus * (matdiff * kd + matspec * ks);
    gl_Position = proj * p;
}
