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
vec3 posFocus = vec3(1, 1, 1);  // SCA

out vec3 fcolor;

vec3 Lambert(vec3 N, vec3 L) {
    float NdotL = dot(N, L);
    if (NdotL > 0.0)
        return colorFocus * matdiff * NdotL;
    return vec3(0.0);
}

void main() {
    vec4 vSCO = view * TG * vec4(vertex, 1.0);
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize((view * vec4(posFocus, 1.0)).xyz - vSCO.xyz);
    // Lambert
    fcolor = Lambert(N, L);
    gl_Position = proj * vSCO;
}
