//! Reading `type = "csg"` objects: the set operation, the children (read as objects are, and
//! required to be solids), and the limits of the kernels' CSG evaluation, which apply to each
//! top-level csg with every csg nested in it.

use std::path::Path;

use super::fields::{Cx, Fields};
use super::{object, ParsedShape};
use crate::shape::csg::{MAX_LEAVES, MAX_OPS_PER_LEAF, MAX_STACK};
use crate::shape::{Csg, Kind, Operation, Shape};
use crate::Result;

/// A csg's `operation` and `children`.
pub(super) fn csg(t: &mut Fields<'_>, scene_dir: &Path) -> Result<ParsedShape> {
    let operation = t.require("operation")?.choice(
        "csg operation",
        &[
            ("union", Operation::Union),
            ("intersection", Operation::Intersection),
            ("difference", Operation::Difference),
        ],
    )?;
    let f = t.require("children")?;
    let (at, path) = (f.at, f.path.clone());
    let children = f.tables()?;
    if children.is_empty() {
        return Err(t
            .cx
            .error(at, format!("{path}: must hold at least one child object")));
    }
    let children = children
        .into_iter()
        .map(|child| object(child, scene_dir, true))
        .collect::<Result<Vec<_>>>()?;
    Ok(ParsedShape::Csg {
        operation,
        children,
    })
}

/// Fails, at the child `t`, for the kinds that can never be csg children.
pub(super) fn check_child_kind(t: &Fields<'_>, kind: Kind) -> Result<()> {
    let why = match kind {
        Kind::Mesh => Some("closed meshes are not supported as csg children".to_owned()),
        Kind::Triangle | Kind::Disk => Some(format!(
            "a {} is a thin sheet, not a solid; csg children must be solids",
            kind.name()
        )),
        Kind::Sphere
        | Kind::Plane
        | Kind::Box
        | Kind::Cylinder
        | Kind::Cone
        | Kind::Torus
        | Kind::Quadric
        | Kind::Csg
        | Kind::Blob => None,
    };
    match why {
        Some(why) => Err(t.cx.error(t.at, format!("{}: {why}", t.path))),
        None => Ok(()),
    }
}

/// Fails, at the child `t`, for a shape that is a thin sheet (an open cylinder or cone); a
/// plane is a half-space here.
pub(super) fn check_child_solid(t: &Fields<'_>, shape: &Shape) -> Result<()> {
    if shape.is_solid() || matches!(shape, Shape::Plane(_)) {
        return Ok(());
    }
    Err(t.cx.error(
        t.at,
        format!(
            "{}: an open {} is a thin sheet, not a solid; csg children must be solids \
             (leave out open = true)",
            t.path,
            shape.kind().name()
        ),
    ))
}

/// Fails, at the top-level csg at `at` with path `path`, when its flattened program does not
/// fit the kernels' limits or it is unbounded.
pub(super) fn check_limits(cx: &Cx<'_>, csg: &Csg, at: usize, path: &str) -> Result<()> {
    let leaves = csg.flatten();
    let fail = |msg: String| Err(cx.error(at, format!("{path}: {msg}")));
    if leaves.len() > MAX_LEAVES {
        return fail(format!(
            "csg has {} primitives after flattening (a bounded quadric counts 2); at most \
             {MAX_LEAVES}",
            leaves.len()
        ));
    }
    let depth = Csg::stack_depth(&leaves);
    if depth > MAX_STACK {
        return fail(format!(
            "csg needs an evaluation stack of {depth} entries; at most {MAX_STACK} \
             (nest fewer levels)"
        ));
    }
    let ops = leaves.iter().map(|l| l.ops.len()).max().unwrap_or(0);
    if ops > MAX_OPS_PER_LEAF {
        return fail(format!(
            "csg closes {ops} set operations at one primitive (csgs nested that deep end \
             together at their last child); at most {MAX_OPS_PER_LEAF}"
        ));
    }
    if csg.bounds().is_none() {
        return fail(
            "csg is unbounded (a union with a plane child, a difference of a plane, or an \
             intersection of planes only); bound it by intersecting with a solid"
                .to_owned(),
        );
    }
    Ok(())
}
