// What the AOV kernel variants count per invocation: the traversal's cells and primitive tests,
// and the leaf crossings of CSG sweeps.
#ifndef LUCH_COSTS_GLSL
#define LUCH_COSTS_GLSL

#include "bindings.glsl"

// Traversal cost of the invocation's queries, counted only in the AOV variants: every cell a
// walk visits (top-level and mesh grids) and every primitive intersection test (analytic
// objects and mesh triangles). src/reference/mirror.rs counts the same on the CPU.
// Tests are also counted by kind (mesh triangles under OBJECT_MESH), for the profile.
#if AOV
#if OBJECT_KIND_COUNT != 12
#error cost_kind_tests below has one zero per kind
#endif
uint cost_cells = 0u;
uint cost_tests = 0u;
uint cost_kind_tests[OBJECT_KIND_COUNT] = uint[](0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u);
#define COUNT_CELL() (++cost_cells)
#define COUNT_TEST(kind) (++cost_tests, ++cost_kind_tests[kind])
// Leaf crossings a CSG sweep takes in t order (each merges one interval end). The mirror has
// no CSGs; tests/aov.rs counts these from the f64 reference instead.
uint cost_intervals = 0u;
#define COUNT_INTERVAL() (++cost_intervals)

// Adds the invocation's tests by kind to the bounce's statistics.
void flush_kind_tests() {
    uint s = stats_index(pc.bounce);
    for (uint k = 0u; k < OBJECT_KIND_COUNT; ++k) {
        if (cost_kind_tests[k] != 0u) {
            atomicAdd(stats[s].kind_tests[k], cost_kind_tests[k]);
        }
    }
}
#else
#define COUNT_CELL()
#define COUNT_TEST(kind)
#define COUNT_INTERVAL()
#endif

#endif
