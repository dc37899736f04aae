#version 460
// Stage: resolve the tile's accumulated film (Σ w·L / Σ w) to 8-bit RGBA, sRGB-encoded
// (IEC 61966-2-1) or linear.
#include "bindings.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

vec3 srgb_encode(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    vec3 lo = 12.92 * c;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, lessThanEqual(c, vec3(0.0031308)));
}

void main() {
    // Grid-stride loop: a tile may have more pixels than one dispatch has workgroups.
    uint stride = gl_NumWorkGroups.x * gl_WorkGroupSize.x;
    for (uint pixel = gl_GlobalInvocationID.x; pixel < pc.pixel_count; pixel += stride) {
        vec4 a = accum_in(pixel);
        vec3 c = a.w > 0.0 ? clamp(a.rgb / a.w, 0.0, 1.0) : vec3(0.0);
        if (frame.output_encoding == OUTPUT_SRGB) {
            c = srgb_encode(c);
        }
        pixels[pixel] = packUnorm4x8(vec4(c, 1.0));
    }
}
