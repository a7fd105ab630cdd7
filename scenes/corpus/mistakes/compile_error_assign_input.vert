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
vec3 posFocus = vec3(1, 1, 1);

out vec3 fcolor;

void main() {
    vec4 vertSCO = view * TG * vec4(vertex, 1.0);
    normal = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize((view * vec4(posFocus, 1.0)).xyz - vertSCO.xyz);
    vec3 col = llumAmbient * matamb;
    if (dot(normal, L) > 0.0)
        col += colorFocus * matdiff * dot(normal, L);
    if (dot(normal, L) >= 0.0 && matshin != 0.0) {
        float rv = dot(reflect(-L, normal), normalize(-vertSCO.xyz));
        if (rv >= 0.0)
            col += colorFocus * matspec * pow(rv, matshin);
    }
    fcolor = col;
    gl_Position = proj * vertSCO;
}
