#version 330 core
// Matte clay shading: a key light from the front and above, a weaker fill,
// and a sky/ground ambient. Far cheaper on llvmpipe than pyrender's PBR shader.
in vec3 frag_normal;
in vec3 frag_position;

uniform vec3 cam_pos;
uniform vec4 base_color;
uniform vec3 key_dir;
uniform vec3 fill_dir;

out vec4 frag_color;

void main()
{
    vec3 n = normalize(frag_normal);
    vec3 v = normalize(cam_pos - frag_position);
    if (dot(n, v) < 0.0) n = -n;
    float key = max(dot(n, key_dir), 0.0);
    float fill = max(dot(n, fill_dir), 0.0);
    float sky = 0.5 + 0.5 * n.y;
    vec3 h = normalize(key_dir + v);
    float spec = pow(max(dot(n, h), 0.0), 24.0) * 0.08;
    vec3 lit = base_color.rgb * (0.62 * key + 0.22 * fill + 0.16 + 0.14 * sky) + spec;
    frag_color = vec4(pow(clamp(lit, 0.0, 1.0), vec3(1.0 / 1.6)), 1.0);
}
