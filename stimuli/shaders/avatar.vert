#version 330 core
// Matte clay shading, lit per vertex (the meshes are fine enough that the picture does not change,
// and on llvmpipe the per-pixel version cost a third of the frame): a soft key light from the front
// and above, a fill from the other side, a sky/ground ambient and a rim that separates an arm from
// the torso behind it. No pow() but the rim's cube.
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
uniform vec3 cam_pos;
uniform vec3 key_dir;
uniform vec3 fill_dir;

out vec3 frag_color_rgb;

void main()
{
    vec4 world = M * inst_m * vec4(position, 1.0);
    gl_Position = P * V * world;
    vec3 n = normalize(mat3(M * inst_m) * normal);
    vec3 view = normalize(cam_pos - world.xyz);
    float facing = dot(n, view);
    // Past the silhouette (a vertex normal turned away, where the surface curves out of sight) the
    // normal is laid onto the silhouette, not flipped: flipped, it lit outline pixels dark.
    if (facing < 0.0) { n = normalize(n - (facing - 0.001) * view); facing = 0.0; }
#ifdef COLOR_0_LOC
    vec3 albedo = color_0.rgb;
#else
    vec3 albedo = base_color.rgb;
#endif
    float key = 0.5 + 0.5 * dot(n, key_dir);  // wrapped: no hard terminator
    key *= key;
    float fill = max(dot(n, fill_dir), 0.0);
    float sky = 0.5 + 0.5 * n.y;
    float rim = 1.0 - facing;
    rim *= rim * rim;
    vec3 lit = clamp(albedo * (0.70 * key + 0.20 * fill + 0.12 + 0.16 * sky) + 0.10 * rim, 0.0, 1.0);
    frag_color_rgb = mix(lit, sqrt(lit), 0.75);  // ~ lit^(1/1.6)
}
