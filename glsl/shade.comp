#version 460
// Stage: shade every ray of the bounce at its closest hit (Whitted 1980, Phong illumination).
//   I = Ia·ka·Od + Σ f_att·Ip·[kd·Od·(N·L) + ks·Os·(R·V)^n] + kr·I_r + kt·Ot·I_t
// A miss adds background × weight. The ambient term goes straight to the film; each light's
// term becomes a shadow ray carrying its unoccluded contribution (an area light: one per sample,
// each with its share of the light, Cook et al. 1984); I_r and I_t become rays of the next bounce
// carrying weight·kr and weight·kt·Ot, in the perfect direction or, on a rough surface, drawn
// from a Phong lobe around it — unless cut off by depth or contribution. Fog scales all of a
// ray's light by the transmittance T of its segment and adds weight·(1 − T)·fog colour.
//
// Statistics and queue slots take one global atomic per event, or, with WORKGROUP_TALLIES
// (tally.glsl), one per workgroup: each invocation first decides what it will push, the
// workgroup reserves its slots in the next ray queue and in the shadow queue with one atomic
// each, and then every invocation writes into its share.
//
// SIMD implementations run this kernel for a batch of rays at once, every branch under a mask,
// and lavapipe (Mesa 22) makes every buffer access and atomic a loop over the lanes: the
// kernel's cost is close to the length of its code (docs/BENCHMARKS.md, "Kernel ladder"). So
// the light loop reads the material's terms from `Shading`, loaded once, and the secondary rays
// are kept in two named variables, not an array indexed per ray (which becomes scratch memory
// read and written lane by lane).
#define TALLY_HITS 0
#define TALLY_MISSES 1
#define TALLY_SPAWNED 2
#define TALLY_CUT_DEPTH 3
#define TALLY_CUT_CONTRIBUTION 4
#define TALLY_RAYS 5
#define TALLY_SHADOW_RAYS 6
#define TALLY_RAY_BASE 7
#define TALLY_SHADOW_BASE 8
#define TALLY_COUNT 9

#include "film.glsl"
#include "fog.glsl"
#include "lights.glsl"
#include "surface.glsl"
#include "tally.glsl"

// Rungs of `luch bench --suite kernels` only, each removing one cost and keeping the rest:
// STATISTICS 0 drops the statistics atomics (the counts of dropped rays, which overflow
// handling reads, stay); FILM_ADDS 0 drops the film adds; QUEUE_ATOMICS 0 gives each ray fixed
// queue slots (its index times the most it can push) instead of taking them by atomics;
// LIGHT_LOOP 0 drops the lights and so the shadow rays; SPAWNS 0 the secondary rays. Their
// pictures are wrong; only their times count.
#ifndef STATISTICS
#define STATISTICS 1
#endif
#ifndef FILM_ADDS
#define FILM_ADDS 1
#endif
#ifndef QUEUE_ATOMICS
#define QUEUE_ATOMICS 1
#endif
#ifndef LIGHT_LOOP
#define LIGHT_LOOP 1
#endif
#ifndef SPAWNS
#define SPAWNS 1
#endif
#define SHADE_FILM_ADD(pixel, radiance) if (FILM_ADDS != 0) film_add(pixel, radiance)

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

float max3(vec3 v) { return max(v.r, max(v.g, v.b)); }

// Counts one event of statistic k (a TALLY_* index): into the workgroup's tally, or straight
// into the wave's statistics.
void count_event(uint k) {
    if (STATISTICS == 0) {
        return;
    }
    if (WORKGROUP_TALLIES) {
        tally_add(k, 1u);
        return;
    }
    uint s = stats_index(pc.bounce);
    switch (k) {
    case TALLY_HITS: atomicAdd(stats[s].hits, 1u); break;
    case TALLY_MISSES: atomicAdd(stats[s].misses, 1u); break;
    case TALLY_SPAWNED: atomicAdd(stats[s].spawned, 1u); break;
    case TALLY_CUT_DEPTH: atomicAdd(stats[s].cut_depth, 1u); break;
    case TALLY_CUT_CONTRIBUTION: atomicAdd(stats[s].cut_contribution, 1u); break;
    }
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

// What the shading of one hit needs to make its shadow rays.
struct Shading {
    vec3 p;
    vec3 n;      // shading normal on the side the ray came from
    vec3 v;      // towards the viewer
    vec3 above;  // p offset along the geometric normal towards the ray's side
    vec3 od;
    vec3 weight;  // the ray's weight, times its fog transmittance
    uint material;
    uint pixel;   // the ray's sample slot and depth: the key of its random numbers
    uint depth;
    // The material's terms of the light loop, loaded once.
    vec4 specular_diffuse;  // Os, kd
    float ks;
    float shininess;
};

// The unoccluded Phong term at the hit of light l's shadow sample k, which lies at `target`:
// false when it adds nothing. With workgroup tallies both passes of main call it for the same
// hit; the writing pass fills exactly the slots the deciding pass reserved, whatever a compiler
// makes of the two inlined copies.
bool light_contribution(Shading sh, uint l, uint k, out vec3 contribution, out vec3 target) {
    contribution = vec3(0.0);
    GpuLight light = light_at(l);
    target = light_sample_point(light, l, k, sh.p, sh.pixel, sh.depth);
    vec3 to_light = target - sh.p;
    float dist = length(to_light);
    vec3 L = to_light / dist;
    float n_dot_l = dot(sh.n, L);
    if (n_dot_l <= 0.0) {
        return false;
    }
    float kd = sh.specular_diffuse.w;
    float ks = sh.ks;
    vec3 att = light.attenuation.xyz;
    float f_att = min(1.0, 1.0 / (att.x + att.y * dist + att.z * dist * dist));
    vec3 r = reflect(-L, sh.n);
    float r_dot_v = max(dot(r, sh.v), 0.0);
    vec3 phong = kd * sh.od * n_dot_l;
    if (ks > 0.0 && r_dot_v > 0.0) {
        phong += ks * sh.specular_diffuse.rgb * pow(r_dot_v, sh.shininess);
    }
    contribution = sh.weight * f_att * light.intensity.rgb * phong;
    return max3(contribution) > 0.0;
}

void write_shadow_ray(uint slot, Shading sh, uint pixel, vec3 target, vec3 contribution) {
    ShadowRay shadow;
    shadow.origin = sh.above;
    shadow.pixel = pixel;
    shadow.to_light = target - sh.above;
    shadow.pad0 = 0.0;
    shadow.contribution = contribution;
    shadow.pad1 = 0.0;
    shadow_rays[slot] = shadow;
}

// A secondary ray the shading asks for.
struct Spawn {
    vec3 origin;
    vec3 direction;
    vec3 weight;
};

void write_ray(uint slot, RayItem parent, Spawn s) {
    RayItem ray;
    ray.origin = s.origin;
    ray.pixel = parent.pixel;
    ray.direction = s.direction;
    ray.depth = parent.depth + 1u;
    ray.weight = s.weight;
    ray.tmax = T_INFINITY;
    rays_out[slot] = ray;
}

// Whether a secondary ray of this weight from a ray at `depth` is traced, counting why not.
bool keep_spawn(uint depth, vec3 weight) {
    count_event(TALLY_SPAWNED);
    if (depth + 1u > frame.max_depth) {
        count_event(TALLY_CUT_DEPTH);
        return false;
    }
    if (max3(weight) < frame.min_contribution) {
        count_event(TALLY_CUT_CONTRIBUTION);
        return false;
    }
    return true;
}

// Pushes a shadow ray into the shadow queue now (one atomic), or counts it as dropped.
// `fixed_slot` is its slot without queue atomics (QUEUE_ATOMICS 0).
void push_shadow_ray(Shading sh, uint pixel, vec3 target, vec3 contribution, uint fixed_slot) {
    uint slot = QUEUE_ATOMICS != 0 ? atomicAdd(counters.shadow_count, 1u) : fixed_slot;
    if (slot >= frame.shadow_capacity) {
        atomicAdd(stats[stats_index(pc.bounce)].shadow_dropped, 1u);
        return;
    }
    write_shadow_ray(slot, sh, pixel, target, contribution);
}

// Pushes a secondary ray into the next bounce's queue now (one atomic), or counts it as dropped.
// `fixed_slot` is its slot without queue atomics (QUEUE_ATOMICS 0).
void push_ray(RayItem parent, Spawn s, uint fixed_slot) {
    uint slot = QUEUE_ATOMICS != 0 ? atomicAdd(counters.ray_count[(pc.bounce & 1u) ^ 1u], 1u) : fixed_slot;
    if (slot >= frame.ray_capacity) {
        atomicAdd(stats[stats_index(pc.bounce)].dropped, 1u);
        return;
    }
    write_ray(slot, parent, s);
}

void main() {
    tally_begin();
    uint i = gl_GlobalInvocationID.x;
    uint current = pc.bounce & 1u;
    bool queued = i < counters.ray_count[current];

    RayItem ray;
    Shading sh;
    // With workgroup tallies, what this invocation will push once its slots are reserved: its
    // shadow rays, and its reflected and transmitted rays, in that order.
    uint shadow_count = 0u;
    Spawn reflection;
    Spawn transmission;
    bool reflects = false;
    bool transmits = false;
    if (queued) {
        ray = ray_in(i);
        HitItem hit = hit_in(i);
        bool fog = frame_uses(SCENE_KINDS_FOG) && (frame.effects.x & EFFECT_FOG) != 0u;
        if (hit.t < 0.0) {
            count_event(TALLY_MISSES);
            if (fog) {
                // A miss is a segment of infinite length: uniform fog hides the background
                // entirely, as POV-Ray's does; ground fog lets some through upwards.
                float T = fog_transmittance(ray.origin, ray.direction, T_INFINITY);
                SHADE_FILM_ADD(ray.pixel, ray.weight * mix(frame.fog.rgb, frame.background.rgb, T));
            } else {
                SHADE_FILM_ADD(ray.pixel, ray.weight * frame.background.rgb);
            }
        } else {
            count_event(TALLY_HITS);
            vec3 d = ray.direction;
            sh.p = ray.origin + hit.t * d;
            sh.v = -d;
            sh.weight = ray.weight;
            sh.pixel = ray.pixel;
            sh.depth = ray.depth;
            if (fog) {
                float T = fog_transmittance(ray.origin, d, hit.t);
                SHADE_FILM_ADD(ray.pixel, ray.weight * (1.0 - T) * frame.fog.rgb);
                sh.weight *= T;
            }
            ray_time = query_time(ray.pixel);
            Surface surface = surface_at(hit, sh.p);
            sh.material = surface.material;
            GpuMaterial m = material_at(surface.material);
            sh.specular_diffuse = m.specular_color_diffuse;
            sh.ks = m.transmission_color_specular.w;
            sh.shininess = m.shininess_kr_kt_ior.x;
            float ka = m.color_ambient.w;
            float kr = m.shininess_kr_kt_ior.y;
            float kt = m.shininess_kr_kt_ior.z;
            float ior = m.shininess_kr_kt_ior.w;

            // Entering or leaving is decided by the geometric normal; shading uses the side
            // facing the ray.
            bool entering = dot(d, surface.geometric_normal) < 0.0;
            sh.n = entering ? surface.shading_normal : -surface.shading_normal;
            vec3 outward = surface.geometric_normal;
            vec3 ng = entering ? outward : -outward;
            float eps = frame.camera_origin.w;
            // Offsets follow the geometric normal: the shading normal may point slightly into
            // the surface.
            sh.above = sh.p + eps * ng;
            vec3 below = sh.p - eps * ng;
            sh.od = diffuse_color(m, sh.p, outward);
#if AOV
            if (ray.depth == 0u && ray.pixel < uint(aov.length())) {
                // Camera rays are one per pixel: plain stores, no atomics needed.
                aov[ray.pixel].normal_depth = vec4(sh.n, hit.t);
                aov[ray.pixel].albedo = vec4(sh.od, 1.0);
            }
#endif
            SHADE_FILM_ADD(ray.pixel, sh.weight * frame.ambient.rgb * ka * sh.od);

            // The ray's shadow samples so far: frame.effects.y of them per hit.
            uint sample_index = 0u;
            // Both light loops test at their end (do-whiles): llvmpipe leaves a loop at the end
            // of a pass once no lane is left in it, so a test at the top costs one more pass,
            // a light's whole contribution, with every lane masked off, for each loop.
            if (LIGHT_LOOP != 0 && frame_uses(SCENE_KINDS_LIGHTS) && frame.light_count > 0u) {
                uint l = 0u;
                do {
                    uint samples = light_at(l).samples;
                    if (samples > 0u) {
                        uint k = 0u;
                        do {
                            vec3 c;
                            vec3 target;
                            if (light_contribution(sh, l, k, c, target)) {
                                if (WORKGROUP_TALLIES) {
                                    ++shadow_count;
                                } else {
                                    push_shadow_ray(sh, ray.pixel, target, c, i * frame.effects.y + sample_index);
                                }
                            }
                            ++sample_index;
                        } while (++k < samples);
                    }
                } while (++l < frame.light_count);
            }

            // Rough surfaces draw their secondary rays from a lobe around the perfect direction,
            // kept on the side of the surface the ray belongs to.
            bool rough = frame_uses(SCENE_KINDS_ROUGH) && (frame.effects.x & EFFECT_ROUGH) != 0u;
            float reflection_roughness = rough ? m.roughness.x : 0.0;
            float transmission_roughness = rough ? m.roughness.y : 0.0;
            if (SPAWNS != 0 && frame_uses(SCENE_KINDS_REFLECTIONS) && kr > 0.0) {
                vec3 weight = sh.weight * kr;
                if (keep_spawn(ray.depth, weight)) {
                    vec3 r = reflect(d, sh.n);
                    if (reflection_roughness > 0.0) {
                        vec2 u = sample_random4(ray.pixel, ray.depth, DIM_REFLECTION).xy;
                        r = rough_direction(r, reflection_roughness, ng, u);
                    }
                    reflection = Spawn(sh.above, r, weight);
                    reflects = true;
                }
            }
            if (SPAWNS != 0 && frame_uses(SCENE_KINDS_TRANSMISSIONS) && kt > 0.0) {
                vec3 weight = sh.weight * kt * m.transmission_color_specular.rgb;
                // Planes and lone triangles are thin sheets: transmitted light passes straight
                // through.
                Spawn s = Spawn(below, d, weight);
                bool reflected = false;
                if (surface.closed) {
                    // Snell's law across the surface; the outside is vacuum.
                    float eta = entering ? 1.0 / ior : ior;
                    vec3 t = refract(d, sh.n, eta);
                    // Total internal reflection: the transmitted share is reflected instead.
                    reflected = t == vec3(0.0);
                    s = reflected ? Spawn(sh.above, reflect(d, sh.n), weight)
                                  : Spawn(below, normalize(t), weight);
                }
                if (keep_spawn(ray.depth, weight)) {
                    if (transmission_roughness > 0.0) {
                        vec2 u = sample_random4(ray.pixel, ray.depth, DIM_TRANSMISSION).xy;
                        s.direction = rough_direction(s.direction, transmission_roughness,
                                                      reflected ? ng : -ng, u);
                    }
                    transmission = s;
                    transmits = true;
                }
            }
            if (!WORKGROUP_TALLIES) {
                if (reflects) {
                    push_ray(ray, reflection, 2u * i);
                }
                if (transmits) {
                    push_ray(ray, transmission, 2u * i + 1u);
                }
            }
        }
    }
    if (!WORKGROUP_TALLIES) {
        return;
    }

    // Workgroup tallies: reserve the workgroup's slots, flush its statistics, then write.
    uint spawn_count = uint(reflects) + uint(transmits);
    uint ray_slot = tally_add(TALLY_RAYS, spawn_count);
    uint shadow_slot = tally_add(TALLY_SHADOW_RAYS, shadow_count);
    tally_end();
    if (gl_LocalInvocationIndex == 0u) {
        uint rays = tally[TALLY_RAYS];
        uint shadows = tally[TALLY_SHADOW_RAYS];
        uint ray_base = rays == 0u ? 0u : atomicAdd(counters.ray_count[current ^ 1u], rays);
        uint shadow_base = shadows == 0u ? 0u : atomicAdd(counters.shadow_count, shadows);
        tally[TALLY_RAY_BASE] = ray_base;
        tally[TALLY_SHADOW_BASE] = shadow_base;
        // Slots at or past a queue's capacity are dropped: count them here, once.
        uint ray_room = frame.ray_capacity - min(ray_base, frame.ray_capacity);
        uint shadow_room = frame.shadow_capacity - min(shadow_base, frame.shadow_capacity);
        uint s = stats_index(pc.bounce);
        if (rays > ray_room) atomicAdd(stats[s].dropped, rays - ray_room);
        if (shadows > shadow_room) atomicAdd(stats[s].shadow_dropped, shadows - shadow_room);
        if (STATISTICS != 0) {
            if (tally[TALLY_HITS] != 0u) atomicAdd(stats[s].hits, tally[TALLY_HITS]);
            if (tally[TALLY_MISSES] != 0u) atomicAdd(stats[s].misses, tally[TALLY_MISSES]);
            if (tally[TALLY_SPAWNED] != 0u) atomicAdd(stats[s].spawned, tally[TALLY_SPAWNED]);
            if (tally[TALLY_CUT_DEPTH] != 0u) atomicAdd(stats[s].cut_depth, tally[TALLY_CUT_DEPTH]);
            if (tally[TALLY_CUT_CONTRIBUTION] != 0u) atomicAdd(stats[s].cut_contribution, tally[TALLY_CUT_CONTRIBUTION]);
        }
    }
    barrier();

    uint ray_base = tally[TALLY_RAY_BASE] + ray_slot;
    if (reflects && ray_base < frame.ray_capacity) {
        write_ray(ray_base, ray, reflection);
    }
    uint transmission_slot = ray_base + uint(reflects);
    if (transmits && transmission_slot < frame.ray_capacity) {
        write_ray(transmission_slot, ray, transmission);
    }
    uint shadow_base = tally[TALLY_SHADOW_BASE] + shadow_slot;
    uint written = 0u;
    // Shadow samples not yet visited, this one included.
    uint remaining = frame.effects.y;
    // The light loops test at their end, as in the first pass.
    if (frame_uses(SCENE_KINDS_LIGHTS) && frame.light_count > 0u && written < shadow_count) {
        uint l = 0u;
        do {
            uint samples = light_at(l).samples;
            if (samples > 0u) {
                uint k = 0u;
                do {
                    vec3 c;
                    vec3 target;
                    bool lit = light_contribution(sh, l, k, c, target);
                    // Should the two passes ever disagree, the last reserved slots get rays that
                    // carry nothing, so the queue never holds a slot nobody wrote.
                    if (lit || remaining <= shadow_count - written) {
                        uint slot = shadow_base + written++;
                        if (slot < frame.shadow_capacity) {
                            write_shadow_ray(slot, sh, ray.pixel, target, lit ? c : vec3(0.0));
                        }
                    }
                    --remaining;
                } while (++k < samples && written < shadow_count);
            }
        } while (++l < frame.light_count && written < shadow_count);
    }
}
