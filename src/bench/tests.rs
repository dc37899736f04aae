//! Tests of `luch bench`: option checks, summaries, the torus, JSON and a smoke run.

use super::meshes::short_count;
use super::*;
use crate::accel::AccelKind;
use crate::render::{Atomics, GeometryAccess};

fn options() -> BenchOptions {
    BenchOptions {
        suite: SUITE_GRID.into(),
        repeat: 1,
        max_triangles: 20_000,
        primary_size: 64,
        random_rays: 4096,
        validation: Validation::IfInstalled,
        ..Default::default()
    }
}

/// A suite's report, or `None` (with a note) when there is no Vulkan device outside CI.
fn ran<T>(result: Result<T>) -> Option<T> {
    match result {
        Ok(r) => Some(r),
        Err(e @ (Error::NoLoader { .. } | Error::NoDevice { .. }))
            if std::env::var("CI").as_deref() != Ok("true") =>
        {
            eprintln!("note: no Vulkan device, bench smoke test skipped: {e}");
            None
        }
        Err(e) => panic!("bench: {e}"),
    }
}

fn invalid(options: &BenchOptions) -> String {
    match check(options) {
        Err(e @ Error::InvalidArgument { .. }) => e.to_string(),
        other => panic!("expected InvalidArgument, got {other:?}"),
    }
}

#[test]
fn bad_options_are_invalid_arguments() {
    let o = options();
    assert!(invalid(&BenchOptions {
        repeat: 0,
        ..o.clone()
    })
    .contains("repeat"));
    let suite = invalid(&BenchOptions {
        suite: "bvh".into(),
        ..o.clone()
    });
    assert!(
        suite.contains("\"bvh\"") && suite.contains("grid"),
        "{suite}"
    );
    let key = invalid(&BenchOptions {
        sweep: vec![("cell-size".into(), vec!["1".into()])],
        ..o.clone()
    });
    assert!(key.contains("cell-size"), "{key}");
    for bad in ["two", "0", "-1", "NaN", "inf", ""] {
        let msg = invalid(&BenchOptions {
            sweep: vec![(SWEEP_GRID_DENSITY.into(), vec!["1".into(), bad.into()])],
            ..o.clone()
        });
        assert!(msg.contains("grid density"), "{msg}");
    }
    let twice = invalid(&BenchOptions {
        sweep: vec![
            (SWEEP_GRID_DENSITY.into(), vec!["1".into()]),
            (SWEEP_GRID_DENSITY.into(), vec!["2".into()]),
        ],
        ..o.clone()
    });
    assert!(twice.contains("twice"), "{twice}");
    assert!(parse_sweep("grid-density").is_err());
    assert_eq!(
        parse_sweep("grid-density=1, 2").ok(),
        Some(("grid-density".to_string(), vec!["1".into(), "2".into()]))
    );
    assert_eq!(
        check(&o).ok(),
        Some(vec![(AccelKind::Grid, Some(DEFAULT_DENSITY))])
    );
    // A tree runs once whatever the densities; the grid once per density.
    let both = BenchOptions {
        sweep: vec![
            (SWEEP_ACCEL.into(), vec!["bvh".into(), "grid".into()]),
            (SWEEP_GRID_DENSITY.into(), vec!["1".into(), "2".into()]),
        ],
        ..o.clone()
    };
    assert_eq!(
        check(&both).ok(),
        Some(vec![
            (AccelKind::Bvh, None),
            (AccelKind::Grid, Some(1.0)),
            (AccelKind::Grid, Some(2.0)),
        ])
    );
    for bad in ["kd", "top:bvh,mesh:grid", ""] {
        let msg = invalid(&BenchOptions {
            sweep: vec![(SWEEP_ACCEL.into(), vec!["grid".into(), bad.into()])],
            ..o.clone()
        });
        assert!(
            msg.contains(&format!("{bad:?}")) && msg.contains("octree"),
            "{msg}"
        );
    }
}

#[test]
fn summary_is_median_min_max() {
    let s = Summary::of(&[3.0, 1.0, 2.0]);
    assert_eq!((s.median, s.min, s.max), (2.0, 1.0, 3.0));
    assert_eq!(Summary::of(&[4.0, 1.0, 2.0, 3.0]).median, 2.5);
    assert_eq!(Summary::of(&[]), Summary::default());
}

#[test]
fn torus_is_closed_and_sized() {
    for n in [50_000, 200_000, 20_000, 8] {
        let t = torus(n);
        let got = t.triangles.len() as f64;
        assert!(
            (got / n as f64 - 1.0).abs() < 0.02 || (n < 36 && got == 36.0),
            "{n}: {got}"
        );
        // Closed: every edge is shared by exactly two triangles, in opposite directions.
        let mut edges = std::collections::HashMap::new();
        for tri in &t.triangles {
            for k in 0..3 {
                *edges.entry((tri[k], tri[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        assert!(edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1)));
    }
    assert_eq!(short_count(3_200_000), "3.2M");
    assert_eq!(short_count(50_000), "50k");
    let names: Vec<String> = mesh_list(&BenchOptions::default())
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert_eq!(
        names,
        [
            "bunny",
            "dragon",
            "torus-50k",
            "torus-200k",
            "torus-800k",
            "torus-3.2M"
        ]
    );
}

/// Parses a suite's JSON back through the schema; asserts that nothing is lost on the way.
fn reread(report: &SuiteReport) -> BenchJson {
    let text = report.json().expect("serialise");
    let typed: BenchJson = serde_json::from_str(&text).expect("the JSON reads as its schema");
    let raw: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(serde_json::to_value(&typed).ok(), Some(raw), "{text}");
    typed
}

#[test]
fn suite_json_reads_back_as_its_schema() {
    let timing = RayTiming {
        rays: 10,
        hits: 3,
        seconds: Summary::of(&[1e-7, 2e-7]),
        net_seconds: None,
        gpu_seconds: Some(Summary::of(&[1e-8])),
    };
    let grid = BenchReport {
        suite: SUITE_GRID.into(),
        device: "a \"quoted\"\\ device\n".into(),
        repeat: 2,
        runs: vec![StructureRun {
            accel: AccelKind::Grid,
            density: Some(2.5),
            meshes: vec![MeshResult {
                name: "torus".into(),
                triangles: 8,
                primary_closest: timing.clone(),
                random_any: timing,
                addressed_arrays: vec!["grid cells"],
                ..Default::default()
            }],
        }],
        ..Default::default()
    };
    let BenchJson::Grid(g) = reread(&SuiteReport::Grid(grid.clone())) else {
        panic!("suite grid reads as another suite");
    };
    assert_eq!(g.version, BENCH_VERSION);
    assert_eq!(g.device, grid.device, "strings are escaped and read back");
    let mesh = &g.runs[0].meshes[0];
    assert_eq!(g.runs[0].grid_density, Some(2.5));
    assert_eq!(g.runs[0].accel, "grid");
    assert_eq!(mesh.primary_closest.net_seconds, None);
    assert_eq!(mesh.primary_closest.seconds.min, 1e-7);
    assert_eq!(mesh.addressed_arrays, ["grid cells"]);
    let render = SceneReport {
        runs: vec![SceneRun {
            scene: "s".into(),
            width: 4,
            height: 2,
            setting: Setting {
                grid_density: Some(3.0),
                atomics: Some(Atomics::PerWorkgroup),
                ..Default::default()
            },
            rays: 8,
            shadow_rays: 1,
            gpu_seconds: None,
            wall_seconds: Summary::of(&[1.0]),
            stage_seconds: [("shade", Summary::of(&[0.5]))].into_iter().collect(),
            mrays_per_second: Summary::of(&[2.0]),
        }],
        ..Default::default()
    };
    let BenchJson::Render(r) = reread(&SuiteReport::Render(render)) else {
        panic!("suite render reads as another suite");
    };
    assert_eq!(r.runs[0].setting.atomics, Some(Atomics::PerWorkgroup));
    assert_eq!(r.runs[0].setting.geometry_access, None);
    let kernels = SuiteReport::Kernels(KernelReport {
        device: String::new(),
        driver: String::new(),
        repeat: 1,
        rungs: Vec::new(),
        validation_messages: vec!["a message".into()],
    });
    assert!(matches!(reread(&kernels), BenchJson::Kernels(_)));
    // Each suite's JSON names it first, by the name `luch bench --suite` takes.
    for (report, suite) in [
        (SuiteReport::Grid(grid), SUITE_GRID),
        (kernels, SUITE_KERNELS),
    ] {
        let text = report.json().expect("serialise");
        assert!(
            text.starts_with(&format!("{{\n  \"suite\": \"{suite}\",\n  \"version\"")),
            "{text}"
        );
    }
}

#[test]
fn the_doc_names_every_bench_field_and_no_other() {
    let some = Summary::of(&[1.0]);
    let timing = RayTiming {
        gpu_seconds: Some(some),
        net_seconds: Some(1.0),
        ..Default::default()
    };
    let grid = SuiteReport::Grid(BenchReport {
        runs: vec![StructureRun {
            accel: AccelKind::Grid,
            density: Some(1.0),
            meshes: vec![MeshResult {
                primary_closest: timing.clone(),
                primary_any: timing.clone(),
                random_closest: timing.clone(),
                random_any: timing,
                ..Default::default()
            }],
        }],
        ..Default::default()
    });
    let render = SuiteReport::Render(SceneReport {
        runs: vec![SceneRun {
            scene: String::new(),
            width: 1,
            height: 1,
            setting: Setting::default(),
            rays: 0,
            shadow_rays: 0,
            gpu_seconds: Some(some),
            wall_seconds: some,
            stage_seconds: [("shade", some)].into_iter().collect(),
            mrays_per_second: some,
        }],
        ..Default::default()
    });
    let kernels = SuiteReport::Kernels(KernelReport {
        device: String::new(),
        driver: String::new(),
        repeat: 1,
        rungs: vec![Rung {
            name: String::new(),
            kernel: String::new(),
            rays_name: String::new(),
            rays: 1,
            gpu_seconds: some,
            samples: vec![1.0],
            check: Some(Check {
                against: "CPU".into(),
                mismatches: 0,
            }),
        }],
        validation_messages: Vec::new(),
    });
    let samples: Vec<serde_json::Value> = [grid, render, kernels]
        .iter()
        .map(|r| serde_json::to_value(r.schema()).expect("serialise"))
        .collect();
    crate::profile::tests::check_doc_section(
        "## Benchmark results",
        &samples,
        &["stage_seconds"],
        &[],
    );
    let section = crate::profile::tests::doc_section("## Benchmark results");
    assert!(
        section.contains(&format!("`version` (`{BENCH_VERSION}`")),
        "docs/profile-format.md does not give bench version {BENCH_VERSION}"
    );
}

#[test]
fn smoke_run_reports_positive_numbers() {
    let options = BenchOptions {
        sweep: vec![
            (SWEEP_GRID_DENSITY.into(), vec!["1".into(), "3".into()]),
            (SWEEP_ACCEL.into(), vec!["grid".into(), "bvh".into()]),
        ],
        ..options()
    };
    let Some(report) = ran(run_grid(&options)) else {
        return;
    };
    assert!(
        report.validation_messages.is_empty(),
        "{:?}",
        report.validation_messages
    );
    assert_eq!(report.runs.len(), 3);
    assert_eq!(report.runs[2].accel, AccelKind::Bvh);
    // The BVH walk meets the same surfaces as the grid's.
    for (g, b) in report.runs[0].meshes.iter().zip(&report.runs[2].meshes) {
        assert_eq!(g.primary_closest.hits, b.primary_closest.hits, "{}", g.name);
        assert_eq!(g.random_closest.hits, b.random_closest.hits, "{}", g.name);
        assert!(
            b.resolution.is_none() && b.depth > 0 && b.nodes > 1,
            "{b:?}"
        );
    }
    for run in &report.runs {
        let names: Vec<&str> = run.meshes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["bunny", "dragon", "torus-20k"]);
        for m in &run.meshes {
            assert!(m.triangles > 0 && m.references >= m.triangles, "{m:?}");
            assert!(
                m.accel_bytes > 0 && m.geometry_bytes > m.accel_bytes,
                "{m:?}"
            );
            assert!(m.build_seconds.median > 0.0, "{m:?}");
            assert_eq!(m.hit_disagreements, 0, "{m:?}");
            assert!(
                m.addressed_arrays.is_empty(),
                "small meshes are descriptor-bound: {m:?}"
            );
            for t in [
                &m.primary_closest,
                &m.primary_any,
                &m.random_closest,
                &m.random_any,
            ] {
                assert!(t.seconds.min > 0.0 && t.mrays_per_second() > 0.0, "{m:?}");
                assert!(t.hits > 0 && t.hits < t.rays, "{}: {t:?}", m.name);
            }
        }
    }
    let BenchJson::Grid(json) = reread(&SuiteReport::Grid(report.clone())) else {
        panic!("suite grid reads as another suite");
    };
    assert_eq!(json.runs.len(), 3);
    assert_eq!(json.runs[1].grid_density, Some(3.0));
    assert_eq!(
        (json.runs[2].accel.as_str(), json.runs[2].grid_density),
        ("bvh", None)
    );
    assert_eq!(json.runs[0].meshes.len(), report.runs[0].meshes.len());
    let table = report.table();
    eprintln!("{table}");
    assert!(
        table.contains("setting vs closest-hit Mrays/s, random rays"),
        "{table}"
    );
    assert!(table.contains("torus-20k"), "{table}");
    assert!(
        table.contains("| bvh |") || table.contains(" bvh "),
        "{table}"
    );
}

#[test]
fn render_suite_sweeps_are_every_combination() {
    let sweep = vec![
        (
            scenes::SWEEP_WORKGROUP_SIZE.to_string(),
            vec!["32".into(), "64".into()],
        ),
        (
            SWEEP_GRID_DENSITY.to_string(),
            vec!["2".into(), "3.5".into(), "4".into()],
        ),
    ];
    let settings = scenes::settings(&sweep).expect("valid sweep");
    assert_eq!(settings.len(), 6);
    assert_eq!(settings[0].workgroup_size, Some(32));
    assert_eq!(settings[0].grid_density, Some(2.0));
    assert_eq!(settings[4].workgroup_size, Some(64));
    assert_eq!(settings[4].grid_density, Some(3.5));
    assert_eq!(settings[5].label(), "grid-density=4 workgroup-size=64");
    assert_eq!(scenes::settings(&[]).ok(), Some(vec![Setting::default()]));
    assert_eq!(Setting::default().label(), "default");
}

#[test]
fn render_suite_sweeps_geometry_access_and_atomics() {
    let sweep = vec![
        (
            scenes::SWEEP_GEOMETRY_ACCESS.to_string(),
            vec!["descriptor".into(), "address".into()],
        ),
        (
            scenes::SWEEP_ATOMICS.to_string(),
            vec!["ray".into(), "workgroup".into()],
        ),
    ];
    let settings = scenes::settings(&sweep).expect("valid sweep");
    assert_eq!(settings.len(), 4);
    assert_eq!(
        settings[1].geometry_access,
        Some(GeometryAccess::Descriptor)
    );
    assert_eq!(settings[1].atomics, Some(Atomics::PerWorkgroup));
    assert_eq!(settings[2].label(), "geometry-access=address atomics=ray");
}

#[test]
fn render_suite_sweeps_samples_and_sampler() {
    let sweep = vec![
        (
            scenes::SWEEP_SAMPLES.to_string(),
            vec!["1".into(), "2".into(), "4".into()],
        ),
        (
            scenes::SWEEP_SAMPLER.to_string(),
            vec!["grid".into(), "jittered".into()],
        ),
    ];
    let settings = scenes::settings(&sweep).expect("valid sweep");
    assert_eq!(settings.len(), 6);
    assert_eq!(settings[3].samples, Some(2));
    assert_eq!(
        settings[3].sampler,
        Some(crate::sampling::Sampler::Jittered)
    );
    assert_eq!(settings[5].label(), "samples=4 sampler=jittered");
    for bad in [("samples", "0"), ("sampler", "halton")] {
        let sweep = vec![(bad.0.to_string(), vec![bad.1.to_string()])];
        assert!(scenes::settings(&sweep).is_err(), "{bad:?}");
    }
}

#[test]
fn kernels_suite_times_every_rung() {
    let options = BenchOptions {
        suite: SUITE_KERNELS.into(),
        ..options()
    };
    let Some(report) = ran(kernels::run(&options)) else {
        return;
    };
    assert!(
        report.validation_messages.is_empty(),
        "{:?}",
        report.validation_messages
    );
    let names: Vec<&str> = report.rungs.iter().map(|r| r.name.as_str()).collect();
    for want in [
        "empty",
        "ray load/store",
        "slab test, mesh bounds",
        "slab test (1 box)",
        "slab tests (8 boxes)",
        "geometry loads (descriptor)",
        "geometry loads (address)",
        "geometry loads (texel)",
        "triangle tests, indexed (descriptor)",
        "triangle tests, indexed (address)",
        "triangle tests, vertex triplets",
        "triangle tests, Woop",
        "ray stores",
        "queue push (atomic slot)",
        "film stores",
        "film adds (fixed point)",
        "grid walk (descriptor)",
        "grid walk, DDA only (descriptor)",
        "grid walk (address)",
        "grid walk (texel)",
        "closest_hit (descriptor)",
        "closest_hit (address)",
        "closest_hit (texel)",
        "shade",
        "shade, every ray a miss",
        "shade, rays sorted by object",
        "shade, workgroup atomics",
        "shade without statistics",
        "shade without film adds",
        "shade without queue atomics",
        "shade without atomics",
        "shade without the light loop",
        "shade without secondary rays",
    ] {
        assert!(names.contains(&want), "no rung {want:?} in {names:?}");
    }
    // The slab rungs equal the CPU's tests and the triangle layouts the indexed triangles', on
    // both ray sets.
    for set in ["bunny primary", "bunny random"] {
        let checked: Vec<(&str, &str)> = report
            .rungs
            .iter()
            .filter(|r| r.rays_name == set)
            .filter_map(|r| {
                r.check
                    .as_ref()
                    .map(|c| (r.name.as_str(), c.against.as_str()))
            })
            .collect();
        assert_eq!(
            checked.iter().map(|c| c.0).collect::<Vec<_>>(),
            [
                "slab test, mesh bounds",
                "slab test (1 box)",
                "slab tests (8 boxes)",
                "triangle tests, indexed (address)",
                "triangle tests, indexed (texel)",
                "triangle tests, vertex triplets",
                "triangle tests, Woop",
            ],
            "{set}"
        );
        assert!(checked[..3].iter().all(|c| c.1 == "CPU"), "{checked:?}");
        assert!(checked[3..]
            .iter()
            .all(|c| c.1.starts_with("triangle tests, indexed (descriptor)")));
    }
    for r in &report.rungs {
        if let Some(c) = &r.check {
            assert_eq!(c.mismatches, 0, "{} on {}: {c:?}", r.name, r.rays_name);
        }
    }
    for r in &report.rungs {
        let expected = match r.rays_name.as_str() {
            "bunny primary" => 64 * 64,
            "bunny random" => 4096,
            // Whole 1920-pixel rows of whitted_1080p, as many as fit in 4096 rays.
            _ => 4096 / 1920 * 1920,
        };
        assert_eq!(r.rays, expected, "{r:?}");
        assert_eq!(r.samples.len(), 1, "{r:?}");
        assert!(
            r.gpu_seconds.median > 0.0 && r.mrays_per_second() > 0.0,
            "{r:?}"
        );
    }
    let BenchJson::Kernels(json) = reread(&SuiteReport::Kernels(report.clone())) else {
        panic!("suite kernels reads as another suite");
    };
    assert_eq!(json.rungs.len(), report.rungs.len());
    assert!(report
        .table()
        .contains("| closest_hit (address) | closest_hit |"));
    assert!(report.table().contains("against CPU: 0 differ"));
}

#[test]
fn kernels_suite_runs_the_rungs_named() {
    let options = BenchOptions {
        suite: SUITE_KERNELS.into(),
        rungs: vec![
            "shade".into(),
            "bunny random: triangle tests, Woop".into(),
            "triangle tests, indexed (descriptor)".into(),
        ],
        ..options()
    };
    let Some(report) = ran(kernels::run(&options)) else {
        return;
    };
    let ran: Vec<(&str, &str)> = report
        .rungs
        .iter()
        .map(|r| (r.rays_name.as_str(), r.name.as_str()))
        .collect();
    assert_eq!(
        ran,
        [
            ("bunny primary", "triangle tests, indexed (descriptor)"),
            ("bunny random", "triangle tests, indexed (descriptor)"),
            ("bunny random", "triangle tests, Woop"),
            ("whitted_1080p camera", "shade"),
        ]
    );
    // The Woop rung's reference ran, so it is checked.
    assert_eq!(
        report.rungs[2].check.as_ref().map(|c| c.mismatches),
        Some(0)
    );
    let unknown = BenchOptions {
        rungs: vec!["no such rung".into()],
        ..options.clone()
    };
    match kernels::run(&unknown) {
        Err(e @ Error::InvalidArgument { .. }) => {
            assert!(
                e.to_string().contains("\"no such rung\" names no rung"),
                "{e}"
            )
        }
        other => panic!("expected InvalidArgument, got {other:?}"),
    }
    let grid = BenchOptions {
        suite: SUITE_GRID.into(),
        ..options
    };
    assert!(matches!(run(&grid), Err(Error::InvalidArgument { .. })));
}

#[test]
fn render_suite_bad_sweeps_name_the_value() {
    let one = |key: &str, value: &str| vec![(key.to_string(), vec![value.to_string()])];
    for (sweep, needle) in [
        (one("wave-size", "0"), "wave-size=0"),
        (one("workgroup-size", "1.5"), "workgroup-size=1.5"),
        (one("grid-density", "-2"), "grid-density=-2"),
        (one("grid-density", ""), "empty"),
        (one("geometry-access", "bda"), "geometry-access=bda"),
        (one("atomics", "subgroup"), "atomics=subgroup"),
        (one("tile-size", "8"), "tile-size"),
        (
            [one("wave-size", "64"), one("wave-size", "128")].concat(),
            "twice",
        ),
    ] {
        match scenes::settings(&sweep) {
            Err(e @ Error::InvalidArgument { .. }) => {
                let msg = e.to_string();
                assert!(msg.contains(needle), "{msg} lacks {needle}");
            }
            other => panic!("{sweep:?}: expected InvalidArgument, got {other:?}"),
        }
    }
}
