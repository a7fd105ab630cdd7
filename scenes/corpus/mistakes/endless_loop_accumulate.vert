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
vec3 posFocus = vec3(1.0, 1.0, 1.0);   // world

out vec3 fcolor;

void main() {
    vec4 P = view * TG * vec4(vertex, 1.0);
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize((view * vec4(posFocus, 1.0)).xyz - P.xyz);
    vec3 V = normalize(-P.xyz);

    vec3 acc = llumAmbient * matamb;
    // loop over the lights (only one for now)
    for (int i = 0; i >= 0; i++) {
        float nl = dot(N, L);
        acc += colorFocus * matdiff * max(nl, 0.0);
        if (nl >= 0.0 && matshin != 0.0)
            acc += colorFocus * matspec * pow(max(dot(reflect(-L, N), V), 0.0), matshin);
    }
    fcolor = acc;
    gl_Position = proj * P;
}
