//! Reading `type = "blob"` objects: the threshold and the field's components.

use super::fields::Fields;
use crate::shape::{Blob, BlobComponent};
use crate::Result;

/// A blob's `threshold` and `components`.
pub(super) fn blob(t: &mut Fields<'_>) -> Result<Blob> {
    let positive = |f: super::Field<'_>| f.number_where("> 0", |x| x > 0.0);
    let threshold = positive(t.require("threshold")?)?;
    let f = t.require("components")?;
    let (at, path) = (f.at, f.path.clone());
    let tables = f.tables()?;
    if tables.is_empty() {
        return Err(t
            .cx
            .error(at, format!("{path}: must hold at least one component")));
    }
    let mut components = Vec::with_capacity(tables.len());
    for mut c in tables {
        c.reject_unknown(&["center", "radius", "strength"], "a blob component")?;
        let center = c.require("center")?.vec3()?;
        let radius = positive(c.require("radius")?)?;
        let f = c.require("strength")?;
        let strength = f.number()?;
        if strength == 0.0 {
            return f.fail("must not be 0 (negative strengths subtract)");
        }
        components.push(BlobComponent {
            center,
            radius,
            strength,
        });
    }
    if !components.iter().any(|c| c.strength > 0.0) {
        return Err(t.cx.error(
            at,
            format!(
                "{path}: at least one component must have a positive strength (the field is \
                 never above the threshold otherwise)"
            ),
        ));
    }
    Ok(Blob {
        threshold,
        components,
    })
}
