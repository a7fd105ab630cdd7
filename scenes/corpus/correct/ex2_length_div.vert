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
vec3 posFocus = vec3(1.0, 1.0, 1.0);  // SCA

out vec3 fcolor;

// normalitzar "a mà"
vec3 unitari(vec3 v) {
    return v / length(v);
}

vec3 Difus(vec3 N, vec3 L) {
    float d = dot(N, L);
    return (d > 0.0) ? colorFocus * matdiff * d : vec3(0.0);
}

vec3 Especular(vec3 N, vec3 L, vec3 V) {
    if (dot(N, L) < 0.0 || matshin == 0.0) return vec3(0.0);
    vec3 R = unitari(reflect(-L, N));
    float c = dot(R, V);
    if (c < 0.0) return vec3(0.0);
    return matspec * colorFocus * pow(c, matshin);
}

void main() {
    vec4 p = view * TG * vec4(vertex, 1.0);
    vec3 n = inverse(transpose(mat3(view * TG))) * normal;
    n = n / length(n);
    vec3 l = (view * vec4(posFocus, 1.0)).xyz - p.xyz;
    l = l / length(l);
    vec3 v = -p.xyz / length(p.xyz);

    fcolor = llumAmbient * matamb + Difus(n, l) + Especular(n, l, v);
    gl_Position = proj * p;
}
