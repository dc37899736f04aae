// The Phong lobe that spreads rough reflection and transmission (Phong 1975; sampled as in
// Lafortune & Willems 1994); src/sampling/lobe.rs is the CPU twin and documents the model:
// density (n + 1)/(2 pi) cos^n(alpha) around the perfect direction, n = 2/r^2 - 2 for roughness r.
#ifndef LUCH_LOBES_GLSL
#define LUCH_LOBES_GLSL

// t1, t2 complete unit n to a right-handed orthonormal basis (Duff et al. 2017).
void orthonormal_basis(vec3 n, out vec3 t1, out vec3 t2) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float b = n.x * n.y * a;
    t1 = vec3(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
    t2 = vec3(b, s + n.y * n.y * a, -n.y);
}

// A direction of the Phong lobe of roughness r in (0, 1] around unit `perfect`, from two uniform
// numbers, folded into the half-space `side` points to (a direction that would cross the surface
// is mirrored back, keeping the lobe's whole weight).
vec3 rough_direction(vec3 perfect, float r, vec3 side, vec2 u) {
    float n = 2.0 / (r * r) - 2.0;
    float cos_a = pow(u.x, 1.0 / (n + 1.0));
    float sin_a = sqrt(max(1.0 - cos_a * cos_a, 0.0));
    float phi = 6.28318531 * u.y;
    vec3 t1;
    vec3 t2;
    orthonormal_basis(perfect, t1, t2);
    vec3 dir = (sin_a * cos(phi)) * t1 + (sin_a * sin(phi)) * t2 + cos_a * perfect;
    float d = dot(dir, side);
    if (d < 0.0) {
        dir -= 2.0 * d * side;
    }
    return normalize(dir);
}

#endif
