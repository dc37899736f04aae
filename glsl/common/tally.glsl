// Per-workgroup tallies of the statistics and of queue-slot reservations, used when the
// specialization constant WORKGROUP_TALLIES is on (`--atomics workgroup`): invocations add to
// counters in shared memory and one invocation adds each total to its global counter with a
// single atomic, instead of one global atomic per event on the same few addresses. Totals are
// exact either way; only the number of global atomics changes.
//
// Every invocation of the workgroup must reach tally_begin and tally_end (no early return
// before them): both hold a workgroup barrier. They sit under a specialization constant, so with
// tallies off the driver removes them. On lavapipe a kernel with barriers runs as coroutines that
// spill what is live at each barrier, which costs more than the atomics saved
// (docs/BENCHMARKS.md); on GPUs the trade is the other way round, and `luch bench --sweep
// atomics=ray,workgroup` measures it.
#ifndef LUCH_TALLY_GLSL
#define LUCH_TALLY_GLSL

#ifndef TALLY_COUNT
#error "define TALLY_COUNT (the number of tallies) before including tally.glsl"
#endif

layout(constant_id = SPEC_WORKGROUP_TALLIES) const bool WORKGROUP_TALLIES = false;

shared uint tally[TALLY_COUNT];

void tally_begin() {
    if (WORKGROUP_TALLIES) {
        for (uint k = gl_LocalInvocationIndex; k < TALLY_COUNT; k += gl_WorkGroupSize.x) {
            tally[k] = 0u;
        }
        barrier();
    }
}

// Adds n to tally k; returns the tally before the add (a workgroup-local slot for reservations).
uint tally_add(uint k, uint n) {
    return n == 0u ? 0u : atomicAdd(tally[k], n);
}

// Waits for every invocation's adds; afterwards tally[k] holds the workgroup's totals, and the
// first invocation (gl_LocalInvocationIndex == 0) flushes them.
void tally_end() {
    if (WORKGROUP_TALLIES) {
        barrier();
    }
}

#endif
