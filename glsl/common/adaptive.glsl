// Adaptive supersampling (after POV-Ray's +AM2): a pixel starts from its four corners and its
// centre; a square whose five samples differ by more than the threshold in any channel (linear
// RGB) is split into four, which take the midpoints of its edges as new corners and their own
// centres, down to depth D. Level k of the recursion is pass k.
//
// Every sample lies on the pixel's lattice of step 2^-D: its sample slots in the tile's film
// (random.glsl: lattice_*). A level-k square has side h = 2^(D-k) lattice steps; at level D
// squares have no centre sample. A leaf square's value is (mean of its corners + centre) / 2,
// at level D the mean of its corners, and the pixel's value is the area-weighted sum of its
// leaves.
#ifndef LUCH_ADAPTIVE_GLSL
#define LUCH_ADAPTIVE_GLSL

#include "film.glsl"
#include "random.glsl"

uint adaptive_depth() { return frame.sampling.y; }

// The slot holding lattice point `at` of tile pixel `local`. A pixel's corners are shared: each
// is kept once, as the top-left corner of the pixel it begins, when that pixel is in the tile.
uint lattice_slot(uint local, uvec2 at) {
    uint m = lattice_steps();
    if ((at.x == 0u || at.x == m) && (at.y == 0u || at.y == m)) {
        uint x = local % pc.tile_width;
        uint y = local / pc.tile_width;
        if (at.x == m && x + 1u < pc.tile_width) {
            local += 1u;
            at.x = 0u;
        }
        if (at.y == m && y + 1u < pc.tile_height) {
            local += pc.tile_width;
            at.y = 0u;
        }
    }
    return local * lattice_points() + at.y * lattice_side() + at.x;
}

// Whether tile pixel `local` traces its corner `at` (the corners another pixel of the tile
// keeps are traced there).
bool owns_corner(uint local, uvec2 at) {
    return lattice_slot(local, at) == local * lattice_points() + at.y * lattice_side() + at.x;
}

vec3 lattice_value(uint local, uvec2 at) {
    return film_read(lattice_slot(local, at));
}

// Side in lattice steps of a square of level k.
uint square_side(uint k) { return lattice_steps() >> k; }

// Whether the square of level k at lattice corner `at` has samples that differ by more than
// the threshold (its corners and centre must have been traced).
bool square_differs(uint local, uint k, uvec2 at) {
    uint h = square_side(k);
    vec3 c = lattice_value(local, at + uvec2(h / 2u));
    vec3 lo = c;
    vec3 hi = c;
    for (uint j = 0u; j < 4u; ++j) {
        vec3 v = lattice_value(local, at + h * uvec2(j & 1u, j >> 1u));
        lo = min(lo, v);
        hi = max(hi, v);
    }
    vec3 spread = hi - lo;
    return max(spread.r, max(spread.g, spread.b)) > frame.lens_filter.w;
}

// Which squares of a pixel are split once levels 0 to `traced` are traced: bit
// (4^k - 1) / 3 + (sy << k | sx) for the square (sx, sy) of level k. A square is split when it
// exists (its parent is split), lies above the deepest level and above `traced`, and its
// samples differ. The levels that can split (at most 0 to 2) have 21 squares in all.
uint split_bit(uint k, uint sx, uint sy) {
    return ((1u << (2u * k)) - 1u) / 3u + (sy << k) + sx;
}

bool is_split(uint masks, uint k, uint sx, uint sy) {
    return k < MAX_AA_DEPTH && (masks & (1u << split_bit(k, sx, sy))) != 0u;
}

// Squares as one word: level << 16 | sy << 8 | sx.
uint square_word(uint k, uint sx, uint sy) { return (k << 16u) | (sy << 8u) | sx; }

// The SIMD implementations run every branch of a kernel under a mask, so the walks below visit
// the squares that exist from a small stack rather than looping over every square of every
// level: a flat pixel costs one step.
#define ADAPTIVE_STACK 16u

uint split_masks(uint local, uint traced) {
    uint masks = 0u;
    uint top = min(adaptive_depth(), traced);
    if (top == 0u) {
        return 0u;
    }
    uint stack[ADAPTIVE_STACK];
    uint n = 0u;
    stack[n++] = square_word(0u, 0u, 0u);
    while (n > 0u) {
        uint w = stack[--n];
        uint k = w >> 16u;
        uint sx = w & 0xffu;
        uint sy = (w >> 8u) & 0xffu;
        if (!square_differs(local, k, uvec2(sx, sy) * square_side(k))) {
            continue;
        }
        masks |= 1u << split_bit(k, sx, sy);
        if (k + 1u < top) {
            for (uint c = 0u; c < 4u; ++c) {
                stack[n++] = square_word(k + 1u, 2u * sx + (c & 1u), 2u * sy + (c >> 1u));
            }
        }
    }
    return masks;
}

// The lattice points level k adds to tile pixel `local` whose split squares are `masks` (levels
// before k), packed as x | y << 8, in a fixed order; returns how many. Level 0 adds the corners
// the pixel keeps and the centre; level k > 0 adds, for each split square of level k - 1, its
// edge midpoints (the midpoint of an edge shared with a split neighbour once, by the square right
// of or below that edge) and, above the deepest level, its children's centres. At most 64.
// The list adaptive_points fills (a global: an array parameter would be copied out).
uint points[64];

uint adaptive_points(uint local, uint masks, uint k) {
    uint count = 0u;
    uint m = lattice_steps();
    if (k == 0u) {
        for (uint c = 0u; c < 4u; ++c) {
            uvec2 corner = m * uvec2(c & 1u, c >> 1u);
            if (owns_corner(local, corner)) {
                points[count++] = corner.x | (corner.y << 8u);
            }
        }
        points[count++] = (m / 2u) | ((m / 2u) << 8u);
        return count;
    }
    uint parent = k - 1u;
    uint h = square_side(parent);
    uint g = h / 2u;
    uint q = g / 2u;
    uint n = 1u << parent;
    for (uint sy = 0u; sy < n; ++sy) {
        for (uint sx = 0u; sx < n; ++sx) {
            if (!is_split(masks, parent, sx, sy)) {
                continue;
            }
            uint at = (sx * h) | ((sy * h) << 8u);
            if (sy == 0u || !is_split(masks, parent, sx, sy - 1u)) {
                points[count++] = at + g;
            }
            if (sx == 0u || !is_split(masks, parent, sx - 1u, sy)) {
                points[count++] = at + (g << 8u);
            }
            points[count++] = at + h + (g << 8u);
            points[count++] = at + g + (h << 8u);
            if (k < adaptive_depth()) {
                points[count++] = at + q + (q << 8u);
                points[count++] = at + g + q + (q << 8u);
                points[count++] = at + q + ((g + q) << 8u);
                points[count++] = at + g + q + ((g + q) << 8u);
            }
        }
    }
    return count;
}

// The value of tile pixel `local` once levels 0 to `traced` are traced.
vec3 adaptive_value(uint local, uint traced) {
    uint masks = split_masks(local, traced);
    vec3 sum = vec3(0.0);
    uint stack[ADAPTIVE_STACK];
    uint n = 0u;
    stack[n++] = square_word(0u, 0u, 0u);
    while (n > 0u) {
        uint w = stack[--n];
        uint k = w >> 16u;
        uint sx = w & 0xffu;
        uint sy = (w >> 8u) & 0xffu;
        if (is_split(masks, k, sx, sy)) {
            for (uint c = 0u; c < 4u; ++c) {
                stack[n++] = square_word(k + 1u, 2u * sx + (c & 1u), 2u * sy + (c >> 1u));
            }
            continue;
        }
        uint h = square_side(k);
        uvec2 at = uvec2(sx, sy) * h;
        vec3 corners = 0.25 * (lattice_value(local, at) + lattice_value(local, at + uvec2(h, 0u))
                               + lattice_value(local, at + uvec2(0u, h)) + lattice_value(local, at + uvec2(h)));
        vec3 leaf = k < adaptive_depth() ? 0.5 * (corners + lattice_value(local, at + uvec2(h / 2u))) : corners;
        sum += leaf / float(1u << (2u * k));
    }
    return sum;
}

#endif
