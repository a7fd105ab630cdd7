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

vec3 ia = vec3(0.2, 0.2, 0.2);     // llum ambient
vec3 iF = vec3(0.8, 0.8, 0.8);     // color del focus
vec3 fSCA = vec3(1, 1, 1);         // posicio del focus (SCA)

out vec3 fcolor;

void main()
{
    mat4 mv = view * TG;
    vec4 pe = mv * vec4(vertex, 1.0);
    vec3 n = normalize(inverse(transpose(mat3(mv))) * normal);
    vec3 fe = (view * vec4(fSCA, 1.0)).xyz;
    vec3 l = normalize(fe - pe.xyz);
    vec3 v = normalize(-pe.xyz);
    vec3 r = reflect(-l, n);

    vec3 c = ia * matamb;
    float nl = dot(n, l);
    if (nl > 0.0)
        c += iF * matdiff * nl;
    float rv = dot(r, v);
    if (nl >= 0.0 && matshin != 0.0 && rv >= 0.0)
        c += iF * matspec * pow(rv, matshin);

    fcolor = c;
    gl_Position = proj * pe;
}
