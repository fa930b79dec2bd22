#version 330 core
// Matte clay shading: a soft key light from the front and above, a fill from the other
// side, a sky/ground ambient and a rim that separates an arm from the torso behind it.
// Far cheaper on llvmpipe than pyrender's PBR shader.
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
    if (dot(n, v) < 0.0) n = -n;
    float key = 0.5 + 0.5 * dot(n, key_dir);  // wrapped: no hard terminator
    key *= key;
    float fill = max(dot(n, fill_dir), 0.0);
    float sky = 0.5 + 0.5 * n.y;
    float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0);
    vec3 h = normalize(key_dir + v);
    float spec = pow(max(dot(n, h), 0.0), 24.0) * 0.05;
    vec3 lit = frag_albedo * (0.70 * key + 0.20 * fill + 0.12 + 0.16 * sky) + 0.10 * rim + spec;
    frag_color = vec4(pow(clamp(lit, 0.0, 1.0), vec3(1.0 / 1.6)), 1.0);
}
