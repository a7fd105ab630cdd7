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

uniform vec3 lightPos;      // world space
uniform vec3 lightColor;
uniform vec3 llumAmbient;

out vec3 fcolor;

vec3 shade(vec3 P, vec3 N) {
    vec3 L = normalize(vec3(view * vec4(lightPos, 1.0)) - P);
    vec3 result = llumAmbient * matamb;
    float ndl = dot(N, L);
    if (ndl > 0.0)
        result += lightColor * matdiff * ndl;
    if (ndl >= 0.0 && matshin != 0.0) {
        vec3 R = reflect(-L, N);
        float rdv = dot(R, normalize(-P));
        if (rdv >= 0.0)
            result += lightColor * matspec * pow(rdv, matshin);
    }
    return result;
}

void main() {
    mat4 modelView = view * TG;
    vec4 eyePos = modelView * vec4(vertex, 1.0);
    mat3 normalMatrix = inverse(transpose(mat3(modelView)));
    fcolor = shade(eyePos.xyz, normalize(normalMatrix * normal));
    gl_Position = proj * eyePos;
}
