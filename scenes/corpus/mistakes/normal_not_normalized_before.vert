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

const vec3 ambient = vec3(0.2);
const vec3 lightCol = vec3(0.8);
const vec3 lightWorld = vec3(1.0, 1.0, 1.0);

out vec3 fcolor;

vec3 spec(vec3 N, vec3 L, vec3 V) {
    if (dot(N, L) < 0.0 || matshin == 0.0) return vec3(0.0);
    vec3 R = reflect(-L, N);
    float rv = dot(R, V);
    if (rv < 0.0) return vec3(0.0);
    return matspec * lightCol * pow(rv, matshin);
}

void main() {
    mat4 MV = view * TG;
    vec4 p = MV * vec4(vertex, 1.0);
    mat3 NM = inverse(transpose(mat3(MV)));
    // normalize first, then transform
    vec3 N = NM * normalize(normal);
    vec3 L = normalize((view * vec4(lightWorld, 1.0)).xyz - p.xyz);
    vec3 V = normalize(-p.xyz);
    vec3 diff = lightCol * matdiff * max(0.0, dot(N, L));
    fcolor = ambient * matamb + diff + spec(N, L, V);
    gl_Position = proj * p;
}
