#version 330 core
layout(location = 0) in vec3 position;
layout(location = NORMAL_LOC) in vec3 normal;
#ifdef COLOR_0_LOC
layout(location = COLOR_0_LOC) in vec4 color_0;
#endif
layout(location = INST_M_LOC) in mat4 inst_m;

uniform mat4 M;
uniform mat4 V;
uniform mat4 P;
uniform vec4 base_color;

out vec3 frag_normal;
out vec3 frag_position;
out vec3 frag_albedo;

void main()
{
    vec4 world = M * inst_m * vec4(position, 1.0);
    gl_Position = P * V * world;
    frag_position = world.xyz;
    frag_normal = mat3(M * inst_m) * normal;
#ifdef COLOR_0_LOC
    frag_albedo = color_0.rgb;
#else
    frag_albedo = base_color.rgb;
#endif
}
