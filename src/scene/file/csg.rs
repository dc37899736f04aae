//! Reading `type = "csg"` objects: the set operation, the children (read as objects are, and
//! required to be solids), and the limits of the kernels' CSG evaluation, which apply to each
//! top-level csg with every csg nested in it.

use std::path::Path;

use super::fields::{Cx, Fields};
use super::{object, ParsedShape};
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
    match csg.limits_error() {
        Some(msg) => Err(cx.error(at, format!("{path}: {msg}"))),
        None => Ok(()),
    }
}
