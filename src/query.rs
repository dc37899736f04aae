//! Batch ray queries (`luch trace`): rays from CSV, closest or any hits back to CSV.
//!
//! Input: one ray per line, `ox,oy,oz,dx,dy,dz[,tmax]`, with an optional header line. Output:
//! `t,object,primitive,u,v` per ray in input order — t in units of the given (unnormalised)
//! direction, the object's index in scene order, the triangle's index within its mesh (file
//! order after triangulation), barycentrics of the triangle's second and third vertices — or
//! `inf,-1,-1,0,0` for a miss; with any-hit, a `hit` header and one 0 or 1 per ray.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use crate::gpu::{HitItem, RayItem, T_INFINITY};

fn line_error(path: &Path, line: usize, msg: String) -> Error {
    Error::Scene {
        path: path.to_path_buf(),
        line,
        col: 1,
        msg,
    }
}

/// Parses the rays CSV; `path` names the file in errors.
pub fn parse_rays(text: &str, path: &Path) -> Result<Vec<RayItem>> {
    let mut rays = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let number = i + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed: Vec<Option<f32>> = fields.iter().map(|f| f.parse::<f32>().ok()).collect();
        if rays.is_empty() && i == 0 && parsed.iter().all(Option::is_none) {
            continue; // header
        }
        if fields.len() != 6 && fields.len() != 7 {
            return Err(line_error(
                path,
                number,
                format!(
                    "expected 6 or 7 comma-separated numbers (ox,oy,oz,dx,dy,dz[,tmax]), got {}",
                    fields.len()
                ),
            ));
        }
        let mut v = [0.0f32; 7];
        for (k, (field, value)) in fields.iter().zip(&parsed).enumerate() {
            match value {
                Some(x) if x.is_finite() || (k == 6 && *x == f32::INFINITY) => v[k] = *x,
                _ => {
                    return Err(line_error(
                        path,
                        number,
                        format!("column {}: {field:?} is not a finite number", k + 1),
                    ))
                }
            }
        }
        let direction = [v[3], v[4], v[5]];
        if direction == [0.0; 3] {
            return Err(line_error(path, number, "direction is zero".into()));
        }
        let tmax = if fields.len() == 7 { v[6] } else { T_INFINITY };
        if tmax.is_nan() || tmax <= 0.0 {
            return Err(line_error(
                path,
                number,
                format!("tmax must be > 0, got {tmax}"),
            ));
        }
        rays.push(RayItem {
            origin: [v[0], v[1], v[2]],
            direction,
            tmax: tmax.min(T_INFINITY),
            ..Default::default()
        });
    }
    Ok(rays)
}

/// The hits CSV for closest-hit results.
pub fn format_hits(hits: &[HitItem]) -> String {
    let mut out = String::with_capacity(16 + hits.len() * 32);
    out.push_str("t,object,primitive,u,v\n");
    for h in hits {
        if h.t < 0.0 {
            out.push_str("inf,-1,-1,0,0\n");
        } else {
            let _ = writeln!(out, "{},{},{},{},{}", h.t, h.object, h.primitive, h.u, h.v);
        }
    }
    out
}

/// The CSV for any-hit results: 1 where something lies on the ray before tmax.
pub fn format_any_hits(hits: &[HitItem]) -> String {
    let mut out = String::with_capacity(4 + hits.len() * 2);
    out.push_str("hit\n");
    for h in hits {
        out.push_str(if h.t >= 0.0 { "1\n" } else { "0\n" });
    }
    out
}

/// Writes `text` to a temporary file beside `path` and renames it into place.
pub fn write_atomically(path: &Path, text: &str) -> Result<()> {
    crate::output::write_atomically(path, |temp| {
        std::fs::write(temp, text).map_err(|e| e.to_string())
    })
}
