//! What suite `grid` of `luch bench` measured, and its formatting: Markdown tables, and JSON
//! through [`schema::GridSuite`]; also what every suite's report shares.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::schema;
use crate::accel::AccelKind;

/// Median, minimum and maximum of repeated measurements.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

/// The line a report's table ends with when validation spoke: how many messages, and the first.
pub(super) fn validation_note(messages: &[String]) -> String {
    match messages.first() {
        Some(first) => format!(
            "\nwarning: {} validation message(s); first: {first}\n",
            messages.len()
        ),
        None => String::new(),
    }
}

impl Summary {
    /// The summary of `samples`; all zero when there are none.
    pub fn of(samples: &[f64]) -> Summary {
        let mut sorted = samples.to_vec();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        if n == 0 {
            return Summary::default();
        }
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        Summary {
            median,
            min: sorted[0],
            max: sorted[n - 1],
        }
    }
}

/// One kernel over one batch of rays.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RayTiming {
    pub rays: usize,
    /// Rays that hit something.
    pub hits: usize,
    /// Wall-clock seconds of `Renderer::intersect`, transfers included.
    pub seconds: Summary,
    /// Median seconds less the renderer's median transfer overhead (scaled to this batch);
    /// `None` when that is not positive (batches too small to tell).
    pub net_seconds: Option<f64>,
    /// GPU seconds of the intersection kernel alone (timestamp queries), when the device has
    /// timestamps.
    pub gpu_seconds: Option<Summary>,
}

impl RayTiming {
    /// Million rays per second of median wall-clock time.
    pub fn mrays_per_second(&self) -> f64 {
        self.rays as f64 / self.seconds.median.max(1e-12) * 1e-6
    }

    /// Percentage of the rays that hit something.
    pub fn hit_percent(&self) -> f64 {
        100.0 * self.hits as f64 / self.rays.max(1) as f64
    }

    /// Million rays per second of median time net of the transfer overhead.
    pub fn net_mrays_per_second(&self) -> Option<f64> {
        self.net_seconds.map(|s| self.rays as f64 / s * 1e-6)
    }

    /// Million rays per second of the kernel's median GPU time.
    pub fn gpu_mrays_per_second(&self) -> Option<f64> {
        self.gpu_seconds
            .map(|s| self.rays as f64 / s.median.max(1e-12) * 1e-6)
    }
}

/// Everything measured on one mesh in one setting.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshResult {
    pub name: String,
    pub triangles: usize,
    /// The grid's cells per axis; `None` for a tree.
    pub resolution: Option<[u32; 3]>,
    /// Grid cells or tree nodes.
    pub nodes: usize,
    /// Cells or leaves without references.
    pub empty: usize,
    pub references: usize,
    /// The deepest leaf's level (0 for a grid).
    pub depth: usize,
    /// Bytes of the mesh's structure (cells or nodes, and references).
    pub accel_bytes: usize,
    /// Bytes of all scene geometry uploaded: vertices, normals, triangles, grids, objects.
    pub geometry_bytes: usize,
    /// CPU build of the mesh's structure, seconds.
    pub build_seconds: Summary,
    pub primary_closest: RayTiming,
    pub primary_any: RayTiming,
    pub random_closest: RayTiming,
    pub random_any: RayTiming,
    /// Wall-clock seconds of a batch of `overhead_rays` rays that miss everything.
    pub overhead_seconds: Summary,
    pub overhead_rays: usize,
    /// Rays on which the closest-hit and any-hit kernels disagree about hitting anything.
    pub hit_disagreements: usize,
    /// The geometry arrays the kernels reached by device address because they exceed
    /// maxStorageBufferRange (empty: all descriptor-bound).
    pub addressed_arrays: Vec<&'static str>,
    /// The geometry and scene arrays the kernels read through texel buffers.
    pub texel_arrays: Vec<&'static str>,
}

impl MeshResult {
    /// References per triangle.
    pub fn references_per_triangle(&self) -> f64 {
        self.references as f64 / self.triangles.max(1) as f64
    }

    /// Bytes of the mesh's structure per triangle.
    pub fn accel_bytes_per_triangle(&self) -> f64 {
        self.accel_bytes as f64 / self.triangles.max(1) as f64
    }

    /// The structure's shape: a grid's resolution, a tree's nodes and depth.
    fn structure(&self) -> String {
        match self.resolution {
            Some([x, y, z]) => format!("{x}×{y}×{z}"),
            None => format!("{} nodes, depth {}", self.nodes, self.depth),
        }
    }

    /// Bytes of all uploaded geometry per triangle.
    pub fn geometry_bytes_per_triangle(&self) -> f64 {
        self.geometry_bytes as f64 / self.triangles.max(1) as f64
    }
}

/// The suite in one setting: one structure, and a grid's density.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StructureRun {
    pub accel: AccelKind,
    /// The grid density λ; `None` for a tree.
    pub density: Option<f32>,
    pub meshes: Vec<MeshResult>,
}

impl StructureRun {
    /// `grid λ=2`, `bvh`.
    pub fn label(&self) -> String {
        match self.density {
            Some(d) => format!("{} λ={d}", self.accel.name()),
            None => self.accel.name().to_string(),
        }
    }
}

/// What [`run`](super::run) measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BenchReport {
    pub suite: String,
    pub device: String,
    pub driver: String,
    pub repeat: usize,
    pub primary_size: u32,
    pub random_rays: usize,
    /// One per setting: each swept structure in the order given, the grid at each swept
    /// density.
    pub runs: Vec<StructureRun>,
    /// Validation-layer messages (only with validation on); empty when all was well.
    pub validation_messages: Vec<String>,
}

impl BenchReport {
    /// Human-readable tables (Markdown): one per setting, then — for a sweep — the settings
    /// against each rate per mesh.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "suite {} on {} ({}); medians of {} runs; {}×{} primary and {} random rays per batch",
            self.suite,
            self.device,
            self.driver,
            self.repeat,
            self.primary_size,
            self.primary_size,
            self.random_rays
        );
        let _ = writeln!(
            out,
            "Mrays/s are wall-clock, uploads and readback included; in brackets, net of the \
             transfer overhead (the time of a batch that misses everything); after the dot, of \
             the kernel's GPU time (timestamp queries). hit % p/r: primary and random rays \
             that hit the mesh."
        );
        for run in &self.runs {
            let _ = match run.density {
                Some(d) => writeln!(out, "\n### {}, grid density λ = {d}\n", run.accel.name()),
                None => writeln!(out, "\n### {}\n", run.accel.name()),
            };
            let headers = [
                "mesh",
                "triangles",
                "structure",
                "refs/tri",
                "accel B/tri",
                "total B/tri",
                "build ms",
                "closest primary",
                "any primary",
                "closest random",
                "any random",
                "hit % p/r",
                "overhead ms",
                "by address",
            ];
            let rows: Vec<Vec<String>> = run
                .meshes
                .iter()
                .map(|m| {
                    vec![
                        m.name.clone(),
                        m.triangles.to_string(),
                        m.structure(),
                        format!("{:.2}", m.references_per_triangle()),
                        format!("{:.1}", m.accel_bytes_per_triangle()),
                        format!("{:.1}", m.geometry_bytes_per_triangle()),
                        format!("{:.1}", m.build_seconds.median * 1e3),
                        rate(&m.primary_closest),
                        rate(&m.primary_any),
                        rate(&m.random_closest),
                        rate(&m.random_any),
                        format!(
                            "{:.0}/{:.0}",
                            m.primary_closest.hit_percent(),
                            m.random_closest.hit_percent()
                        ),
                        format!("{:.1}", m.overhead_seconds.median * 1e3),
                        if m.addressed_arrays.is_empty() {
                            "—".to_string()
                        } else {
                            m.addressed_arrays.join(", ")
                        },
                    ]
                })
                .collect();
            out += &markdown_table(&headers, &rows);
            for m in &run.meshes {
                if m.hit_disagreements > 0 {
                    let _ = writeln!(
                        out,
                        "warning: {}: closest hit and any hit disagree on {} rays",
                        m.name, m.hit_disagreements
                    );
                }
            }
        }
        if self.runs.len() > 1 {
            type Metric = fn(&MeshResult) -> String;
            let metrics: [(&str, Metric); 6] = [
                ("closest-hit Mrays/s, random rays", |m| {
                    rate(&m.random_closest)
                }),
                ("any-hit Mrays/s, random rays", |m| rate(&m.random_any)),
                ("closest-hit Mrays/s, primary rays", |m| {
                    rate(&m.primary_closest)
                }),
                ("any-hit Mrays/s, primary rays", |m| rate(&m.primary_any)),
                ("build ms", |m| {
                    format!("{:.1}", m.build_seconds.median * 1e3)
                }),
                ("total bytes per triangle", |m| {
                    format!("{:.1}", m.geometry_bytes_per_triangle())
                }),
            ];
            for (title, metric) in metrics {
                let _ = writeln!(out, "\n### setting vs {title}\n");
                let mut headers = vec!["mesh".to_string()];
                headers.extend(self.runs.iter().map(StructureRun::label));
                let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
                let rows: Vec<Vec<String>> = (0..self.runs[0].meshes.len())
                    .map(|i| {
                        let mut row = vec![self.runs[0].meshes[i].name.clone()];
                        row.extend(
                            self.runs
                                .iter()
                                .map(|r| r.meshes.get(i).map(metric).unwrap_or_default()),
                        );
                        row
                    })
                    .collect();
                out += &markdown_table(&headers, &rows);
            }
        }
        out += &validation_note(&self.validation_messages);
        out
    }

    /// The report as it is written as JSON (times in seconds, rates in million rays per
    /// second).
    pub fn schema(&self) -> schema::GridSuite {
        schema::GridSuite {
            version: schema::BENCH_VERSION,
            device: self.device.clone(),
            driver: self.driver.clone(),
            repeat: self.repeat,
            primary_size: self.primary_size,
            random_rays: self.random_rays,
            timing: GRID_TIMING.to_string(),
            runs: self
                .runs
                .iter()
                .map(|run| schema::GridRun {
                    accel: run.accel.name().to_string(),
                    grid_density: run.density.map(f64::from),
                    meshes: run.meshes.iter().map(MeshResult::schema).collect(),
                })
                .collect(),
            validation_messages: self.validation_messages.clone(),
        }
    }
}

/// What the grid suite's times are.
const GRID_TIMING: &str = "seconds: wall-clock of Renderer::intersect_timed, transfers \
                           included; gpu_seconds: the intersection kernel's timestamp span";

impl MeshResult {
    fn schema(&self) -> schema::GridMesh {
        schema::GridMesh {
            name: self.name.clone(),
            triangles: self.triangles,
            resolution: self.resolution,
            nodes: self.nodes,
            empty: self.empty,
            references: self.references,
            references_per_triangle: self.references_per_triangle(),
            depth: self.depth,
            accel_bytes: self.accel_bytes,
            accel_bytes_per_triangle: self.accel_bytes_per_triangle(),
            geometry_bytes: self.geometry_bytes,
            geometry_bytes_per_triangle: self.geometry_bytes_per_triangle(),
            build_seconds: self.build_seconds,
            primary_closest: self.primary_closest.schema(),
            primary_any: self.primary_any.schema(),
            random_closest: self.random_closest.schema(),
            random_any: self.random_any.schema(),
            overhead_rays: self.overhead_rays,
            overhead_seconds: self.overhead_seconds,
            hit_disagreements: self.hit_disagreements,
            addressed_arrays: self
                .addressed_arrays
                .iter()
                .map(|a| a.to_string())
                .collect(),
            texel_arrays: self.texel_arrays.iter().map(|a| a.to_string()).collect(),
        }
    }
}

impl RayTiming {
    fn schema(&self) -> schema::RayRate {
        schema::RayRate {
            rays: self.rays,
            hits: self.hits,
            seconds: self.seconds,
            mrays_per_second: self.mrays_per_second(),
            net_seconds: self.net_seconds,
            net_mrays_per_second: self.net_mrays_per_second(),
            gpu_seconds: self.gpu_seconds,
            gpu_mrays_per_second: self.gpu_mrays_per_second(),
        }
    }
}

/// `wall (net) · GPU` Mrays/s.
fn rate(t: &RayTiming) -> String {
    let net = t
        .net_mrays_per_second()
        .map_or("–".into(), |v| format!("{v:.2}"));
    let gpu = t
        .gpu_mrays_per_second()
        .map_or("–".into(), |v| format!("{v:.2}"));
    format!("{:.2} ({net}) · {gpu}", t.mrays_per_second())
}

/// A Markdown table with padded columns: the first left-aligned, the rest right-aligned.
pub(super) fn markdown_table(headers: &[&str], rows: &[Vec<String>]) -> String {
    let columns = headers.len();
    let width = |i: usize| {
        rows.iter()
            .filter_map(|r| r.get(i))
            .map(|c| c.chars().count())
            .chain([headers[i].chars().count(), 3])
            .max()
            .unwrap_or(3)
    };
    let widths: Vec<usize> = (0..columns).map(width).collect();
    let line = |cells: &mut dyn Iterator<Item = String>| {
        let mut s = String::from("|");
        for (i, cell) in cells.enumerate() {
            let pad = widths[i].saturating_sub(cell.chars().count());
            let fill = " ".repeat(pad);
            if i == 0 {
                let _ = write!(s, " {cell}{fill} |");
            } else {
                let _ = write!(s, " {fill}{cell} |");
            }
        }
        s.push('\n');
        s
    };
    let mut out = line(&mut headers.iter().map(|h| h.to_string()));
    out += &line(&mut widths.iter().enumerate().map(|(i, &w)| {
        if i == 0 {
            format!(":{}", "-".repeat(w - 1))
        } else {
            format!("{}:", "-".repeat(w - 1))
        }
    }));
    for row in rows {
        out += &line(&mut (0..columns).map(|i| row.get(i).cloned().unwrap_or_default()));
    }
    out
}
