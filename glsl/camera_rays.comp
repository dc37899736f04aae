#version 460
// Stage: generate camera rays. One pinhole ray through the centre of each pixel of the wave,
// into the bounce-0 ray queue (host sets its size to the wave's pixel count).
#include "bindings.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.pixel_count) {
        return;
    }
    uint pixel = pc.first_pixel + i;
    uint x = pixel % frame.width;
    uint y = pixel / frame.width;
    // Pixel (0, 0) is the top-left corner of the image.
    float sx = (2.0 * (float(x) + 0.5) / float(frame.width) - 1.0) * frame.camera_forward.w;
    float sy = (1.0 - 2.0 * (float(y) + 0.5) / float(frame.height)) * frame.camera_right.w;
    vec3 dir = normalize(frame.camera_forward.xyz + sx * frame.camera_right.xyz + sy * frame.camera_up.xyz);
    RayItem ray;
    ray.origin = frame.camera_origin.xyz;
    ray.pixel = pixel;
    ray.direction = dir;
    ray.depth = 0u;
    ray.weight = vec3(1.0);
    ray.tmax = T_INFINITY;
    rays_in[i] = ray;
}
