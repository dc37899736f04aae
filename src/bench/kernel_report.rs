//! What suite `kernels` reports: one [`Rung`] per kernel and set of rays, as Markdown tables
//! and as its JSON schema.

use super::report::validation_note;
use super::schema;
use super::Summary;

/// One rung measured on one set of rays.
#[derive(Clone, Debug, PartialEq)]
pub struct Rung {
    /// What the rung runs, e.g. `grid walk (address)`.
    pub name: String,
    /// The SPIR-V kernel timed.
    pub kernel: String,
    /// The rays it ran on, e.g. `bunny primary`.
    pub rays_name: String,
    pub rays: usize,
    pub gpu_seconds: Summary,
    /// The GPU seconds of each timed run, in the order taken: run k of every rung was taken in
    /// round k, one rung after another, so that ratios of the same round cancel the machine's
    /// drift.
    pub samples: Vec<f64>,
    /// How its hit records were checked, for the rungs whose results can be.
    pub check: Option<Check>,
}

/// A rung's hit records compared with what they should be.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Check {
    /// `CPU` (the rung recomputed on the host) or the name of the rung of the same rays whose
    /// records it must equal.
    pub against: String,
    /// Rays whose records differ: in any bit, or, for the Woop test against the watertight one,
    /// beyond rounding (`kernel_data::woop_mismatches`).
    pub mismatches: usize,
}

impl Rung {
    /// Million rays per second of GPU time.
    pub fn mrays_per_second(&self) -> f64 {
        if self.gpu_seconds.median > 0.0 {
            self.rays as f64 / self.gpu_seconds.median * 1e-6
        } else {
            0.0
        }
    }
}

/// What the kernels suite measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KernelReport {
    pub device: String,
    pub driver: String,
    pub repeat: usize,
    pub rungs: Vec<Rung>,
    pub validation_messages: Vec<String>,
}

impl KernelReport {
    /// One Markdown table per ray set.
    pub fn table(&self) -> String {
        let mut out = format!(
            "Suite kernels on {} ({}), GPU time of one dispatch, median (min–max) of {}\n",
            self.device, self.driver, self.repeat
        );
        let mut sets: Vec<&str> = Vec::new();
        for r in &self.rungs {
            if !sets.contains(&r.rays_name.as_str()) {
                sets.push(&r.rays_name);
            }
        }
        for set in sets {
            let rungs: Vec<&Rung> = self.rungs.iter().filter(|r| r.rays_name == set).collect();
            out += &format!(
                "\n### {set} ({} rays)\n\n| rung | kernel | GPU ms | Mrays/s | checked |\n\
                 |---|---|---:|---:|---|\n",
                rungs.first().map_or(0, |r| r.rays)
            );
            for r in rungs {
                let s = &r.gpu_seconds;
                let check = r.check.as_ref().map_or("—".to_string(), |c| {
                    format!("against {}: {} differ", c.against, c.mismatches)
                });
                out += &format!(
                    "| {} | {} | {:.2} ({:.2}–{:.2}) | {:.2} | {check} |\n",
                    r.name,
                    r.kernel,
                    s.median * 1e3,
                    s.min * 1e3,
                    s.max * 1e3,
                    r.mrays_per_second()
                );
            }
        }
        out += &validation_note(&self.validation_messages);
        out
    }

    /// The report as it is written as JSON (times in seconds, rates in million rays per
    /// second).
    pub fn schema(&self) -> schema::KernelSuite {
        schema::KernelSuite {
            version: schema::BENCH_VERSION,
            device: self.device.clone(),
            driver: self.driver.clone(),
            repeat: self.repeat,
            timing: "GPU seconds of one dispatch from timestamp queries".to_string(),
            rungs: self
                .rungs
                .iter()
                .map(|r| schema::KernelRung {
                    name: r.name.clone(),
                    kernel: r.kernel.clone(),
                    rays_name: r.rays_name.clone(),
                    rays: r.rays,
                    gpu_seconds: r.gpu_seconds,
                    samples: r.samples.clone(),
                    mrays_per_second: r.mrays_per_second(),
                    checked_against: r.check.as_ref().map(|c| c.against.clone()),
                    mismatches: r.check.as_ref().map(|c| c.mismatches),
                })
                .collect(),
            validation_messages: self.validation_messages.clone(),
        }
    }
}
