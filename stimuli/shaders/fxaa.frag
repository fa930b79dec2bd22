#version 330 core
// FXAA in its short form (after Timothy Lottes): blend along the local edge direction
// where the luma contrast is high; flat areas keep their colour.
in vec2 uv;
uniform sampler2D frame;
uniform vec2 texel;
out vec4 frag_color;

const vec3 LUMA = vec3(0.299, 0.587, 0.114);
const float REDUCE_MIN = 1.0 / 128.0;
const float REDUCE_MUL = 1.0 / 8.0;
const float SPAN_MAX = 8.0;

void main()
{
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec3 m = texelFetch(frame, p, 0).rgb;
    float nw = dot(texelFetch(frame, p + ivec2(-1, -1), 0).rgb, LUMA);
    float ne = dot(texelFetch(frame, p + ivec2(1, -1), 0).rgb, LUMA);
    float sw = dot(texelFetch(frame, p + ivec2(-1, 1), 0).rgb, LUMA);
    float se = dot(texelFetch(frame, p + ivec2(1, 1), 0).rgb, LUMA);
    float lm = dot(m, LUMA);
    float lo = min(lm, min(min(nw, ne), min(sw, se)));
    float hi = max(lm, max(max(nw, ne), max(sw, se)));
    if (hi - lo < 0.04) {
        frag_color = vec4(m, 1.0);
        return;
    }
    vec2 dir = vec2(-((nw + ne) - (sw + se)), (nw + sw) - (ne + se));
    float reduce = max((nw + ne + sw + se) * 0.25 * REDUCE_MUL, REDUCE_MIN);
    float scale = 1.0 / (min(abs(dir.x), abs(dir.y)) + reduce);
    dir = clamp(dir * scale, vec2(-SPAN_MAX), vec2(SPAN_MAX)) * texel;
    vec3 a = 0.5 * (texture(frame, uv + dir * (1.0 / 3.0 - 0.5)).rgb + texture(frame, uv + dir * (2.0 / 3.0 - 0.5)).rgb);
    vec3 b = 0.5 * a + 0.25 * (texture(frame, uv - dir * 0.5).rgb + texture(frame, uv + dir * 0.5).rgb);
    float lb = dot(b, LUMA);
    frag_color = vec4((lb < lo || lb > hi) ? a : b, 1.0);
}
