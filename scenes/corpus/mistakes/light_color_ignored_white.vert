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
    vec4 pos = MV * vec4(vertex, 1.0);
    vec3 n = normalize(inverse(transpose(mat3(MV))) * normal);
    vec3 l = normalize(vec3(view * vec4(posFocus, 1.0)) - pos.xyz);
    vec3 v = normalize(-pos.xyz);

    float diff = max(dot(n, l), 0.0);
    float spec = 0.0;
    if (dot(n, l) >= 0.0 && matshin > 0.0)
        spec = pow(max(dot(reflect(-l, n), v), 0.0), matshin);

    // white light
    fcolor = llumAmbient * matamb + matdiff * diff + matspec * spec;
    gl_Position = proj * pos;
}
