#version 330 core
// Matte clay shading: a soft key light from the front and above, a fill from the other
// side, a sky/ground ambient and a rim that separates an arm from the torso behind it.
// Far cheaper on llvmpipe than pyrender's PBR shader; no pow() but the rim's cube.
in vec3 frag_normal;
in vec3 frag_position;
in vec3 frag_albedo;

uniform vec3 cam_pos;
uniform vec3 key_dir;
uniform vec3 fill_dir;

out vec4 frag_color;

void main()
{
    vec3 n = normalize(frag_normal);
    vec3 v = normalize(cam_pos - frag_position);
    float facing = dot(n, v);
    if (facing < 0.0) { n = -n; facing = -facing; }
    float key = 0.5 + 0.5 * dot(n, key_dir);  // wrapped: no hard terminator
    key *= key;
    float fill = max(dot(n, fill_dir), 0.0);
    float sky = 0.5 + 0.5 * n.y;
    float rim = 1.0 - facing;
    rim *= rim * rim;
    vec3 lit = clamp(frag_albedo * (0.70 * key + 0.20 * fill + 0.12 + 0.16 * sky) + 0.10 * rim, 0.0, 1.0);
    frag_color = vec4(mix(lit, sqrt(lit), 0.75), 1.0);  // ~ lit^(1/1.6)
}
