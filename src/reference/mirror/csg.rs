//! glsl/common/csg.glsl: a CSG's boundary along a ray, swept in t order over its leaves'
//! crossings, with the postfix program evaluated over the leaves' inside bits. The CSG's
//! record: a = (first leaf record, leaf count) as bits; the leaves are consecutive records,
//! each with its `program`.

use super::blob::{blob_inside, blob_next};
use super::math::*;
use super::shapes::{object_crossings, object_line, quadric_inside_first};
use super::Cost;
use crate::gpu::{GpuObject, OBJECT_BLOB, OBJECT_PLANE, OBJECT_QUADRIC};
use crate::render::geometry::SceneGeometry;

const CSG_UNION: u32 = 1;
const CSG_INTERSECTION: u32 = 2;
/// A boundary crossing's primitive: leaf << CSG_LEAF_SHIFT | flip | the leaf's own part.
const CSG_LEAF_SHIFT: u32 = 8;
const CSG_FLIP: u32 = 128;

/// `csg_evaluate`: the CSG's inside state from its leaves' bits (bit i: inside leaf i).
fn csg_evaluate(programs: &[u32], inside: u32) -> bool {
    let mut stack = 0u32; // bit 0 is the top
    for (i, &program) in programs.iter().enumerate() {
        stack = (stack << 1) | ((inside >> i) & 1);
        let ops = program & 15;
        for k in 0..ops {
            let op = (program >> (4 + 2 * k)) & 3;
            let b = stack & 1;
            let a = (stack >> 1) & 1;
            let r = if op == CSG_UNION {
                a | b
            } else if op == CSG_INTERSECTION {
                a & b
            } else {
                a & (b ^ 1)
            };
            stack = ((stack >> 2) << 1) | r;
        }
    }
    stack & 1 != 0
}

/// `csg_leaf_inside_first`: whether the leaf holds the far negative end of the world-space
/// line (only planes and quadrics can).
fn csg_leaf_inside_first(geometry: &SceneGeometry, leaf: &GpuObject, o: V3, d: V3) -> bool {
    if leaf.kind != OBJECT_PLANE && leaf.kind != OBJECT_QUADRIC {
        return false;
    }
    let (lo, ld) = object_line(&geometry.instances, leaf, o, d);
    let a = leaf.a;
    if leaf.kind == OBJECT_PLANE {
        // The inside is the side opposite the normal.
        let along = dot(xyz(a), ld);
        return if along != 0.0 {
            along > 0.0
        } else {
            dot(xyz(a), lo) < a[3]
        };
    }
    quadric_inside_first(leaf, lo, ld)
}

/// What a sweep is for: the first boundary crossing, or the light through every boundary
/// crossing in [entry, exit) (multiplied into `transmit` by `filter` of the leaf's material).
pub(super) enum Sweep<'a> {
    First,
    Transmit {
        entry: f32,
        exit: f32,
        filter: &'a dyn Fn(u32) -> V3,
        transmit: &'a mut V3,
    },
}

/// `csg_sweep`: the CSG `index`'s boundary crossings along o + t·d with lo < t < hi, in
/// increasing t. For [`Sweep::First`], returns the first as (t, primitive); for
/// [`Sweep::Transmit`], stops where the light is blocked and returns `None`. Counts a test per
/// leaf (and per blob refill) and an interval per leaf crossing taken, as the kernel does.
#[allow(clippy::too_many_arguments)]
pub(super) fn csg_sweep(
    geometry: &SceneGeometry,
    index: u32,
    o: V3,
    d: V3,
    wr: &WatertightRay,
    lo: f32,
    hi: f32,
    mut sweep: Sweep<'_>,
    cost: &mut Cost,
) -> Option<(f32, u32)> {
    let record = &geometry.objects[index as usize];
    let first = record.a[0].to_bits();
    let count = record.a[1].to_bits() as usize;
    let leaves = &geometry.objects[first as usize..first as usize + count];
    let mut next_t = vec![[0.0f32; 4]; count];
    let mut next_part = vec![[0u32; 4]; count];
    let mut next_count = vec![0u32; count];
    let mut cursor = vec![0u32; count];
    let programs: Vec<u32> = leaves.iter().map(|l| l.program).collect();
    let mut inside = 0u32;
    for (i, leaf) in leaves.iter().enumerate() {
        cost.tests += 1;
        let in_leaf;
        if leaf.kind == OBJECT_BLOB {
            let (bo, bd) = object_line(&geometry.instances, leaf, o, d);
            let start = [bo[0] + lo * bd[0], bo[1] + lo * bd[1], bo[2] + lo * bd[2]];
            in_leaf = blob_inside(&geometry.objects, leaf, start);
            let t = blob_next(&geometry.objects, leaf, bo, bd, lo, hi, in_leaf);
            next_count[i] = t.is_some() as u32;
            next_t[i] = [t.unwrap_or(-1.0); 4];
            next_part[i] = [0; 4];
            cursor[i] = 0;
        } else {
            let c = object_crossings(&geometry.instances, leaf, o, d, wr);
            let mut state = csg_leaf_inside_first(geometry, leaf, o, d);
            let mut k = 0;
            while k < c.count && c.t[k as usize] <= lo {
                state = !state;
                k += 1;
            }
            in_leaf = state;
            next_t[i] = c.t;
            next_part[i] = c.part;
            next_count[i] = c.count;
            cursor[i] = k;
        }
        if in_leaf {
            inside |= 1 << i;
        }
    }
    let mut result = csg_evaluate(&programs, inside);
    loop {
        // The leaf crossed next.
        let mut t = hi;
        let mut next = None;
        for i in 0..count {
            if cursor[i] < next_count[i] {
                let ti = next_t[i][cursor[i] as usize];
                if ti < t {
                    t = ti;
                    next = Some(i);
                }
            }
        }
        let next = next?;
        cost.intervals += 1;
        let bit = 1u32 << next;
        let entering = inside & bit == 0;
        inside ^= bit;
        let part = next_part[next][cursor[next] as usize];
        let leaf = &leaves[next];
        if leaf.kind == OBJECT_BLOB {
            let (bo, bd) = object_line(&geometry.instances, leaf, o, d);
            cost.tests += 1;
            let tn = blob_next(&geometry.objects, leaf, bo, bd, t, hi, entering);
            next_count[next] = tn.is_some() as u32;
            next_t[next] = [tn.unwrap_or(-1.0); 4];
        } else {
            cursor[next] += 1;
        }
        let now = csg_evaluate(&programs, inside);
        if now == result {
            continue;
        }
        result = now;
        match &mut sweep {
            Sweep::First => {
                let flip = if entering != now { CSG_FLIP } else { 0 };
                return Some((t, ((next as u32) << CSG_LEAF_SHIFT) | flip | part));
            }
            Sweep::Transmit {
                entry,
                exit,
                filter,
                transmit,
            } => {
                if t >= *entry && t < *exit {
                    **transmit = mul3(**transmit, filter(leaf.material));
                    if blocked(**transmit) {
                        return None;
                    }
                }
            }
        }
    }
}
