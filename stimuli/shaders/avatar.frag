#version 330 core
// The colour is lit per vertex (avatar.vert) and only interpolated here.
in vec3 frag_color_rgb;

out vec4 frag_color;

void main()
{
    frag_color = vec4(frag_color_rgb, 1.0);
}
