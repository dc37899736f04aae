//! Which acceleration structure each level of the scene's two-level structure uses: the
//! top level over the scene's bounded objects, and the one structure per mesh that its
//! instances share. The kernels compile only the walks a renderer uses
//! (`SPEC_ACCELS`, glsl/common/accel.glsl).

use std::fmt;

use crate::gpu;

/// One kind of acceleration structure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum AccelKind {
    /// The uniform grid walked by 3D-DDA ([`super::Grid`]).
    Grid,
    /// The binned-SAH bounding volume hierarchy ([`super::Bvh`]); the top level's default,
    /// chosen by measurement on the render suite and the rooms (docs/BENCHMARKS.md).
    #[default]
    Bvh,
    /// The SAH kd-tree ([`super::kdtree::KdTree`]).
    KdTree,
    /// The adaptive octree ([`super::octree::Octree`]).
    Octree,
    /// The 4-wide BVH with compressed child boxes ([`super::wide::Bvh4`]), collapsed from the
    /// binary one; the meshes' default, chosen by measurement (docs/BENCHMARKS.md).
    Bvh4,
    /// The same at width 8 ([`super::wide::Bvh8`]).
    Bvh8,
}

impl AccelKind {
    /// Every kind, in the order the CLI lists them.
    pub const ALL: [AccelKind; 6] = [
        AccelKind::Grid,
        AccelKind::Bvh,
        AccelKind::Bvh4,
        AccelKind::Bvh8,
        AccelKind::KdTree,
        AccelKind::Octree,
    ];

    /// The name of the kind on the command line, in scene files and in profiles.
    pub fn name(self) -> &'static str {
        match self {
            AccelKind::Grid => "grid",
            AccelKind::Bvh => "bvh",
            AccelKind::KdTree => "kdtree",
            AccelKind::Octree => "octree",
            AccelKind::Bvh4 => "bvh4",
            AccelKind::Bvh8 => "bvh8",
        }
    }

    /// The kind's `ACCEL_*` code in the kernels.
    pub fn code(self) -> u32 {
        match self {
            AccelKind::Grid => gpu::ACCEL_GRID,
            AccelKind::Bvh => gpu::ACCEL_BVH,
            AccelKind::KdTree => gpu::ACCEL_KDTREE,
            AccelKind::Octree => gpu::ACCEL_OCTREE,
            AccelKind::Bvh4 => gpu::ACCEL_BVH4,
            AccelKind::Bvh8 => gpu::ACCEL_BVH8,
        }
    }

    /// Whether the kind references every primitive from one leaf only (the BVHs), so that its
    /// references are a permutation of the primitives. A mesh's vertex triplets are then stored
    /// in reference order and its walk needs no reference fetch (`mesh_triplet` in
    /// glsl/common/queries.glsl, which tests the same kinds).
    pub fn references_once(self) -> bool {
        matches!(self, AccelKind::Bvh | AccelKind::Bvh4 | AccelKind::Bvh8)
    }

    /// Parses [`AccelKind::name`].
    pub fn parse(text: &str) -> Option<AccelKind> {
        Self::ALL.into_iter().find(|k| k.name() == text)
    }

    /// The names of every kind, joined for an error message: `grid, bvh, bvh4, bvh8, kdtree, octree`.
    pub fn names() -> String {
        Self::ALL.map(AccelKind::name).join(", ")
    }
}

/// The kinds of the two levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AccelChoice {
    /// The structure over the scene's bounded objects (analytic objects and mesh instances).
    pub top: AccelKind,
    /// The structure of each mesh's triangles, in its object space.
    pub mesh: AccelKind,
}

/// The binary BVH over the scene's objects and the 4-wide BVH in each mesh: the fastest pair
/// on the render suite and the rooms (docs/BENCHMARKS.md, "The 4-wide BVH").
impl Default for AccelChoice {
    fn default() -> Self {
        AccelChoice {
            top: AccelKind::Bvh,
            mesh: AccelKind::Bvh4,
        }
    }
}

impl AccelChoice {
    /// Both levels of one kind.
    pub fn both(kind: AccelKind) -> AccelChoice {
        AccelChoice {
            top: kind,
            mesh: kind,
        }
    }

    /// Parses `KIND` (both levels) or `top:KIND,mesh:KIND` (either part may be left out, and
    /// the level left out keeps its default: `bvh` on top, `bvh4` in meshes). The error says what is wrong, naming the
    /// kinds there are.
    pub fn parse(text: &str) -> Result<AccelChoice, String> {
        let kind = |k: &str| {
            AccelKind::parse(k.trim()).ok_or_else(|| {
                format!(
                    "unknown accelerator {:?} (expected one of {})",
                    k.trim(),
                    AccelKind::names()
                )
            })
        };
        if !text.contains(':') {
            return kind(text).map(AccelChoice::both);
        }
        let mut choice = AccelChoice::default();
        let mut seen = [false; 2];
        for part in text.split(',') {
            let Some((level, k)) = part.split_once(':') else {
                return Err(format!(
                    "{part:?}: expected LEVEL:KIND with LEVEL top or mesh"
                ));
            };
            let (slot, index) = match level.trim() {
                "top" => (&mut choice.top, 0),
                "mesh" => (&mut choice.mesh, 1),
                other => return Err(format!("unknown level {other:?} (expected top or mesh)")),
            };
            if std::mem::replace(&mut seen[index], true) {
                return Err(format!("level {} given twice", level.trim()));
            }
            *slot = kind(k)?;
        }
        Ok(choice)
    }

    /// The `SPEC_ACCELS` value: the top level's `ACCEL_*` code in the low four bits, the
    /// meshes' in the next four.
    pub fn spec_bits(self) -> u32 {
        self.top.code() | (self.mesh.code() << gpu::ACCEL_MESH_SHIFT)
    }
}

/// `bvh` when both levels agree, else `top:bvh,mesh:grid`: what [`AccelChoice::parse`] reads.
impl fmt::Display for AccelChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.top == self.mesh {
            f.write_str(self.top.name())
        } else {
            write!(f, "top:{},mesh:{}", self.top.name(), self.mesh.name())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_both_levels_and_each_level() {
        assert_eq!(
            AccelChoice::parse("bvh"),
            Ok(AccelChoice::both(AccelKind::Bvh))
        );
        let mixed = AccelChoice {
            top: AccelKind::Bvh,
            mesh: AccelKind::Grid,
        };
        assert_eq!(AccelChoice::parse("top:bvh,mesh:grid"), Ok(mixed));
        assert_eq!(AccelChoice::parse(" mesh:grid , top: bvh"), Ok(mixed));
        // A level left out keeps its default.
        assert_eq!(AccelChoice::parse("mesh:grid"), Ok(mixed));
        assert_eq!(
            AccelChoice::parse("top:grid"),
            Ok(AccelChoice {
                top: AccelKind::Grid,
                mesh: AccelKind::Bvh4,
            })
        );
        assert_eq!(AccelChoice::default().to_string(), "top:bvh,mesh:bvh4");
        for choice in [
            mixed,
            AccelChoice::both(AccelKind::Bvh),
            AccelChoice::default(),
        ] {
            assert_eq!(AccelChoice::parse(&choice.to_string()), Ok(choice));
        }
    }

    #[test]
    fn refuses_what_it_cannot_read() {
        for (text, message) in [
            (
                "octopus",
                "unknown accelerator \"octopus\" (expected one of grid, bvh, bvh4, bvh8, kdtree, octree)",
            ),
            ("", "unknown accelerator \"\""),
            ("top:bvh,top:grid", "level top given twice"),
            ("side:bvh", "unknown level \"side\""),
            ("top:bvh,grid", "\"grid\": expected LEVEL:KIND"),
            ("mesh:kd", "unknown accelerator \"kd\""),
        ] {
            let error = AccelChoice::parse(text).unwrap_err();
            assert!(error.starts_with(message), "{text}: {error}");
        }
    }

    #[test]
    fn spec_bits_hold_each_level() {
        let mixed = AccelChoice {
            top: AccelKind::Bvh,
            mesh: AccelKind::Grid,
        };
        assert_eq!(mixed.spec_bits(), gpu::ACCEL_BVH);
        assert_eq!(
            AccelChoice::both(AccelKind::Bvh).spec_bits(),
            gpu::ACCEL_BVH | gpu::ACCEL_BVH << gpu::ACCEL_MESH_SHIFT
        );
    }
}
