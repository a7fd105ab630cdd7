#version 330 core
// Phong, but I do the lighting in world space (SCA): the light is given there
// already, so only the camera position has to be brought to SCA.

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
    vec4 worldPos = TG * vec4(vertex, 1.0);

    // normals to world space with the model matrix only
    mat3 normalToWorld = transpose(inverse(mat3(TG)));
    vec3 N = normalize(normalToWorld * normal);

    // the camera sits at the origin of SCO, i.e. at inverse(view) * (0,0,0,1) in SCA
    vec3 eyeWorld = inverse(view)[3].xyz;

    vec3 L = normalize(posFocus - worldPos.xyz);
    vec3 V = normalize(eyeWorld - worldPos.xyz);

    float NdotL = dot(N, L);
    vec3 diff = vec3(0.0);
    if (NdotL > 0.0)
        diff = colorFocus * matdiff * NdotL;

    vec3 spec = vec3(0.0);
    if (NdotL >= 0.0 && matshin != 0.0) {
        vec3 R = reflect(-L, N);
        float RdotV = dot(R, V);
        if (RdotV >= 0.0)
            spec = matspec * colorFocus * pow(RdotV, matshin);
    }

    fcolor = llumAmbient * matamb + diff + spec;
    gl_Position = proj * view * worldPos;
}
