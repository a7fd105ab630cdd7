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

const vec3 ambientLight = vec3(0.2);
const vec3 lightColour  = vec3(0.8);
const vec3 lightPosWorld = vec3(1.0, 1.0, 1.0);   // world space (SCA)

out vec3 fcolor;

// Lambert term only, N and L must be unit vectors
vec3 diffuse(vec3 N, vec3 L) {
    return lightColour * matdiff * max(0.0, dot(N, L));
}

// Phong specular term
vec3 specular(vec3 N, vec3 L, vec3 V) {
    if (dot(N, L) < 0.0 || matshin == 0.0)
        return vec3(0.0);
    vec3 R = reflect(-L, N);
    float cosAlpha = max(0.0, dot(R, V));
    return matspec * lightColour * pow(cosAlpha, matshin);
}

void main() {
    mat4 modelView = view * TG;
    vec4 P = modelView * vec4(vertex, 1.0);                 // eye space
    vec3 N = normalize(inverse(transpose(mat3(modelView))) * normal);
    vec3 L = normalize((view * vec4(lightPosWorld, 1.0)).xyz - P.xyz);
    vec3 V = normalize(-P.xyz);                              // camera at the origin

    fcolor = ambientLight * matamb + diffuse(N, L) + specular(N, L, V);
    gl_Position = proj * P;
}
