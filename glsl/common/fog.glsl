// Fog as POV-Ray's: a ray segment keeps T = exp(-tau) of the light from its end and takes
// (1 - T) * colour from the fog. The density is exp(-h y) / distance at world height y (h = 0:
// uniform fog), integrated in closed form along the segment. Scene::Fog::transmittance
// (src/scene/mod.rs) is the CPU twin.
#ifndef LUCH_FOG_GLSL
#define LUCH_FOG_GLSL

#include "bindings.glsl"

// T over the segment origin + t dir (unit dir), t in [0, s].
float fog_transmittance(vec3 origin, vec3 dir, float s) {
    float h = frame.fog_height.x;
    float inv_distance = frame.fog.w;
    float x = h * dir.y * s;
    float base = exp(-h * origin.y);
    float tau;
    if (abs(x) < 1e-3) {
        tau = base * s * (1.0 - 0.5 * x) * inv_distance;
    } else {
        tau = (base - exp(-h * (origin.y + dir.y * s))) / (h * dir.y) * inv_distance;
    }
    return exp(-tau);
}

#endif
