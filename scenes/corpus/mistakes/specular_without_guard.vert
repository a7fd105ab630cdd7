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
const vec3 lightColour = vec3(0.8);
const vec3 lightPos = vec3(1.0, 1.0, 1.0);   // SCA

out vec3 fcolor;

vec3 diffuseTerm(vec3 N, vec3 L) {
    return lightColour * matdiff * max(0.0, dot(N, L));
}

vec3 specularTerm(vec3 N, vec3 L, vec3 V) {
    if (matshin == 0.0)
        return vec3(0.0);
    vec3 R = reflect(-L, N);
    float c = dot(R, V);
    if (c < 0.0)
        return vec3(0.0);
    return lightColour * matspec * pow(c, matshin);
}

void main() {
    vec4 eye = view * TG * vec4(vertex, 1.0);
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize((view * vec4(lightPos, 1.0)).xyz - eye.xyz);
    vec3 V = normalize(-eye.xyz);
    fcolor = ambientLight * matamb + diffuseTerm(N, L) + specularTerm(N, L, V);
    gl_Position = proj * eye;
}
