// What one surface crossing does to the light of a shadow ray.
#ifndef LUCH_FILTERS_GLSL
#define LUCH_FILTERS_GLSL

#include "bindings.glsl"

// Filter of one surface crossing: 0 for opaque surfaces (or opaque shadows), else kt·Ot.
vec3 crossing_filter(uint material) {
    GpuMaterial m = material_at(material);
    float kt = m.shininess_kr_kt_ior.z;
    if (frame.shadow_mode == SHADOWS_OPAQUE || kt <= 0.0) {
        return vec3(0.0);
    }
    return kt * m.transmission_color_specular.rgb;
}

// f to the power n, for the n crossings of one surface (n <= 4).
vec3 filter_power(vec3 f, uint n) {
    vec3 f2 = f * f;
    return n == 1u ? f : (n == 2u ? f2 : (n == 3u ? f2 * f : f2 * f2));
}

bool blocked(vec3 transmit) {
    return max(transmit.r, max(transmit.g, transmit.b)) <= 0.0;
}

#endif
