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

void main() {
    vec4 vertSCO = view * TG * vec4(vertex, 1.0);
    vec3 N = normalize(inverse(transpose(mat3(view * TG))) * normal);
    vec3 L = normalize((view * vec4(posFocus, 1.0)).xyz - vertSCO.xyz);

    vec3 color = llumAmbient * matamb;
    float cosPhi = dot(L, N);
    if (cosPhi > 0.0)
        color += colorFocus * matdiff * cosPhi;

    if (cosPhi >= 0.0 && matshin != 0.0) {
        vec3 R = reflect(-L, N);
        // vector towards the observer (the camera is at the origin in SCO)
        vec3 V = normalize(vertSCO.xyz);
        float cosAlpha = dot(R, V);
        if (cosAlpha >= 0.0)
            color += matspec * colorFocus * pow(cosAlpha, matshin);
    }
    fcolor = color;
    gl_Position = proj * vertSCO;
}
