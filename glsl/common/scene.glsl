// Closest-hit and shadow queries over the scene's objects (brute force over every object).
#ifndef LUCH_SCENE_GLSL
#define LUCH_SCENE_GLSL

#include "bindings.glsl"
#include "intersect.glsl"

// Nearest hit in (0, tmax): returns the object index or -1, with t and barycentrics.
int closest_hit(vec3 o, vec3 d, float tmax, out float t_hit, out vec2 uv_hit) {
    int best = -1;
    t_hit = tmax;
    uv_hit = vec2(0.0);
    for (uint i = 0u; i < frame.object_count; ++i) {
        vec2 uv;
        float t = intersect_object(objects[i], o, d, 0.0, t_hit, uv);
        if (t > 0.0) {
            t_hit = t;
            uv_hit = uv;
            best = int(i);
        }
    }
    return best;
}

// Light that passes from o to o + d (t in (0, 1)). Opaque shadows: any surface blocks. Filtered
// shadows: every surface crossing multiplies the light by its material's kt·Ot (as POV-Ray's
// filter does), so a glass sphere, crossed twice, casts a tinted, lighter shadow.
vec3 shadow_transmittance(vec3 o, vec3 d) {
    vec3 transmit = vec3(1.0);
    for (uint i = 0u; i < frame.object_count; ++i) {
        GpuObject obj = objects[i];
        GpuMaterial m = materials[obj.material];
        vec3 filter_color = m.transmission_color_specular.xyz * m.shininess_kr_kt_ior.z;
        bool opaque = frame.shadow_mode == SHADOWS_OPAQUE || m.shininess_kr_kt_ior.z <= 0.0;
        uint crossings = 0u;
        if (obj.kind == OBJECT_SPHERE) {
            float t0, t1;
            if (sphere_roots(o, d, obj.a, t0, t1)) {
                crossings = uint(t0 > 0.0 && t0 < 1.0) + uint(t1 > 0.0 && t1 < 1.0);
            }
        } else {
            vec2 uv;
            crossings = uint(intersect_object(obj, o, d, 0.0, 1.0, uv) > 0.0);
        }
        if (crossings == 0u) {
            continue;
        }
        if (opaque) {
            return vec3(0.0);
        }
        transmit *= filter_color;
        if (crossings == 2u) {
            transmit *= filter_color;
        }
        if (max(transmit.r, max(transmit.g, transmit.b)) <= 0.0) {
            return vec3(0.0);
        }
    }
    return transmit;
}

#endif
