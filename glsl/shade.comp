#version 460
// Stage: shade every ray of the bounce at its closest hit (Whitted 1980, Phong illumination).
//   I = Ia·ka·Od + Σ f_att·Ip·[kd·Od·(N·L) + ks·Os·(R·V)^n] + kr·I_r + kt·Ot·I_t
// A miss adds background × weight. The ambient term goes straight to the film; each light's
// term becomes a shadow ray carrying its unoccluded contribution; I_r and I_t become rays of the
// next bounce carrying weight·kr and weight·kt·Ot — unless cut off by depth or contribution.
#include "film.glsl"
#include "surface.glsl"

// Rungs of `luch bench --suite kernels` only, each removing one cost and keeping the rest:
// STATISTICS 0 drops the statistics atomics (the counts of dropped rays, which overflow
// handling reads, stay); FILM_ADDS 0 drops the film adds.
#ifndef STATISTICS
#define STATISTICS 1
#endif
#ifndef FILM_ADDS
#define FILM_ADDS 1
#endif
#define COUNT(counter) if (STATISTICS != 0) atomicAdd(stats[s].counter, 1u)
#define SHADE_FILM_ADD(pixel, radiance) if (FILM_ADDS != 0) film_add(pixel, radiance)

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

float max3(vec3 v) { return max(v.r, max(v.g, v.b)); }

// Pushes a secondary ray into the next bounce's queue, or counts why it was not traced.
void spawn(RayItem parent, vec3 origin, vec3 direction, vec3 weight) {
    uint s = stats_index(pc.bounce);
    COUNT(spawned);
    if (parent.depth + 1u > frame.max_depth) {
        COUNT(cut_depth);
        return;
    }
    if (max3(weight) < frame.min_contribution) {
        COUNT(cut_contribution);
        return;
    }
    uint next = (pc.bounce & 1u) ^ 1u;
    uint slot = atomicAdd(counters.ray_count[next], 1u);
    if (slot >= frame.ray_capacity) {
        atomicAdd(stats[s].dropped, 1u);
        return;
    }
    RayItem ray;
    ray.origin = origin;
    ray.pixel = parent.pixel;
    ray.direction = direction;
    ray.depth = parent.depth + 1u;
    ray.weight = weight;
    ray.tmax = T_INFINITY;
    rays_out[slot] = ray;
}

// Diffuse colour Od at p: the material colour or its solid checker. The checker is sampled half
// a cell beneath the surface so a surface lying on a cell boundary (a floor at y = 0) does not
// flicker between the two colours.
vec3 diffuse_color(GpuMaterial m, vec3 p, vec3 outward_normal) {
    float size = m.checker_color_size.w;
    if (size <= 0.0) {
        return m.color_ambient.rgb;
    }
    ivec3 cell = ivec3(floor((p - 0.5 * size * outward_normal) / size));
    return ((cell.x + cell.y + cell.z) & 1) == 0 ? m.color_ambient.rgb : m.checker_color_size.rgb;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    uint current = pc.bounce & 1u;
    if (i >= counters.ray_count[current]) {
        return;
    }
    RayItem ray = rays_in[i];
    HitItem hit = hits[i];
    uint s = stats_index(pc.bounce);
    if (hit.t < 0.0) {
        COUNT(misses);
        SHADE_FILM_ADD(ray.pixel, ray.weight * frame.background.rgb);
        return;
    }
    COUNT(hits);

    vec3 d = ray.direction;
    vec3 p = ray.origin + hit.t * d;
    Surface surface = surface_at(hit, p);
    GpuMaterial m = materials[surface.material];
    float ka = m.color_ambient.w;
    float kd = m.specular_color_diffuse.w;
    float ks = m.transmission_color_specular.w;
    float shininess = m.shininess_kr_kt_ior.x;
    float kr = m.shininess_kr_kt_ior.y;
    float kt = m.shininess_kr_kt_ior.z;
    float ior = m.shininess_kr_kt_ior.w;

    // Entering or leaving is decided by the geometric normal; shading uses the side facing the ray.
    bool entering = dot(d, surface.geometric_normal) < 0.0;
    vec3 n = entering ? surface.shading_normal : -surface.shading_normal;
    vec3 outward = surface.geometric_normal;
    vec3 ng = entering ? outward : -outward;
    vec3 v = -d;
    float eps = frame.camera_origin.w;
    // Offsets follow the geometric normal: the shading normal may point slightly into the surface.
    vec3 above = p + eps * ng;
    vec3 below = p - eps * ng;

    vec3 od = diffuse_color(m, p, outward);
#if AOV
    if (ray.depth == 0u && ray.pixel < frame.pixel_count) {
        // Camera rays are one per pixel: plain stores, no atomics needed.
        aov[ray.pixel].normal_depth = vec4(n, hit.t);
        aov[ray.pixel].albedo = vec4(od, 1.0);
    }
#endif
    SHADE_FILM_ADD(ray.pixel, ray.weight * frame.ambient.rgb * ka * od);

    for (uint l = 0u; l < frame.light_count; ++l) {
        GpuLight light = lights[l];
        vec3 to_light = light.position.xyz - p;
        float dist = length(to_light);
        vec3 L = to_light / dist;
        float n_dot_l = dot(n, L);
        if (n_dot_l <= 0.0) {
            continue;
        }
        vec3 att = light.attenuation.xyz;
        float f_att = min(1.0, 1.0 / (att.x + att.y * dist + att.z * dist * dist));
        vec3 r = reflect(-L, n);
        float r_dot_v = max(dot(r, v), 0.0);
        vec3 phong = kd * od * n_dot_l;
        if (ks > 0.0 && r_dot_v > 0.0) {
            phong += ks * m.specular_color_diffuse.rgb * pow(r_dot_v, shininess);
        }
        vec3 contribution = ray.weight * f_att * light.intensity.rgb * phong;
        if (max3(contribution) <= 0.0) {
            continue;
        }
        uint slot = atomicAdd(counters.shadow_count, 1u);
        if (slot >= frame.shadow_capacity) {
            atomicAdd(stats[s].shadow_dropped, 1u);
            continue;
        }
        ShadowRay shadow;
        shadow.origin = above;
        shadow.pixel = ray.pixel;
        shadow.to_light = light.position.xyz - above;
        shadow.pad0 = 0.0;
        shadow.contribution = contribution;
        shadow.pad1 = 0.0;
        shadow_rays[slot] = shadow;
    }

    if (kr > 0.0) {
        spawn(ray, above, reflect(d, n), ray.weight * kr);
    }
    if (kt > 0.0) {
        vec3 weight = ray.weight * kt * m.transmission_color_specular.rgb;
        if (surface.closed) {
            // Snell's law across the surface; the outside is vacuum.
            float eta = entering ? 1.0 / ior : ior;
            vec3 t = refract(d, n, eta);
            if (t == vec3(0.0)) {
                // Total internal reflection: the transmitted share is reflected instead.
                spawn(ray, above, reflect(d, n), weight);
            } else {
                spawn(ray, below, normalize(t), weight);
            }
        } else {
            // Planes and lone triangles are thin sheets: transmitted light passes straight through.
            spawn(ray, below, d, weight);
        }
    }
}
