//! A frame in pieces, end to end through the `luch` binary: `render --tile I/N` and `merge`
//! give the one-process image byte for byte (PNG, EXR and AOVs), a tile rendered again is the
//! same file, `merge` refuses tiles that do not make one image, `--log-format json` prints one
//! event per line, and `--devices` shares a frame among two devices (the one lavapipe device
//! listed twice to the Vulkan loader) with the single device's bits.

mod cli_support;

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use cli_support::{
    assert_error_containing, entries, in_ci, luch, luch_with_env, require_device, Run, TempDir,
};

/// The scene and settings of every test: jittered samples through a Mitchell filter (its
/// two-pixel margin crosses the bands' edges), reflections and refractions.
const SCENE: &str = "scenes/whitted.toml";
const SETTINGS: &[&str] = &[
    "--width",
    "96",
    "--height",
    "54",
    "--max-depth",
    "3",
    "--samples",
    "2",
    "--sampler",
    "jittered",
    "--filter",
    "mitchell",
    "--validate",
    "--quiet",
];

fn scene() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENE)
}

/// `luch render SCENE SETTINGS extra... -o output`, which must succeed.
fn render(output: &Path, extra: &[&str]) -> Run {
    let mut args: Vec<OsString> = vec!["render".into(), scene().into()];
    args.extend(SETTINGS.iter().chain(extra).map(OsString::from));
    args.extend(["-o".into(), output.into()]);
    let run = luch(&args);
    run.assert_ok();
    run
}

/// Tiles 0..n of the render with `extra`, as dir/tile_I.exr.
fn render_tiles(dir: &Path, n: u32, extra: &[&str]) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let path = dir.join(format!("tile_{i}.exr"));
            let tile = format!("{i}/{n}");
            let mut args = vec!["--tile", tile.as_str()];
            args.extend(extra);
            render(&path, &args);
            path
        })
        .collect()
}

fn merge(tiles: &[PathBuf], output: &Path) -> Run {
    let mut args: Vec<OsString> = vec!["merge".into()];
    args.extend(tiles.iter().map(OsString::from));
    args.extend(["-o".into(), output.into()]);
    luch(&args)
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

fn assert_same_file(a: &Path, b: &Path) {
    assert!(
        read(a) == read(b),
        "{} and {} differ",
        a.display(),
        b.display()
    );
}

#[test]
fn merged_tiles_are_the_one_process_image_byte_for_byte() {
    require_device!();
    let dir = TempDir::new("merged_tiles");
    let whole = dir.sub("whole");
    let aovs = ["--aov", "depth,cells"];
    render(&whole.join("image.png"), &aovs);
    render(&whole.join("image.exr"), &[]);
    // Five bands of 54 rows: heights 10 and 11.
    let tiles = render_tiles(&dir.sub("tiles"), 5, &aovs);
    let merged = dir.sub("merged");
    // In any order.
    let mut shuffled = tiles.clone();
    shuffled.reverse();
    shuffled.swap(0, 2);
    merge(&shuffled, &merged.join("image.png")).assert_ok();
    merge(&tiles, &merged.join("image.exr")).assert_ok();
    for name in [
        "image.png",
        "image.exr",
        "image.depth.png",
        "image.depth.exr",
        "image.cells.png",
        "image.cells.exr",
    ] {
        assert_same_file(&whole.join(name), &merged.join(name));
    }
    // Nothing but the images: the tiles wrote no AOV files of their own.
    assert_eq!(entries(&merged), entries(&whole));
    assert_eq!(entries(&dir.join("tiles")).len(), 5);
    // A tile rendered again is the same file.
    let again = dir.join("again.exr");
    render(&again, &["--tile", "2/5", "--aov", "depth,cells"]);
    assert_same_file(&again, &tiles[2]);
    // A band is a different picture from its neighbour's, and merging a tile in its place fails:
    // the comparison above can fail.
    assert!(read(&tiles[1]) != read(&tiles[2]));
}

/// Runs `luch merge` on `tiles`, which must fail with one line holding every fragment and
/// write nothing.
fn assert_merge_refused(tiles: &[PathBuf], fragments: &[&str]) {
    let out = TempDir::new("refused_merge");
    let output = out.join("merged.png");
    let run = merge(tiles, &output);
    assert_error_containing(&run, fragments);
    assert!(entries(out.path()).is_empty(), "merge wrote {output:?}");
}

#[test]
fn merge_refuses_tiles_that_do_not_make_one_image() {
    require_device!();
    let dir = TempDir::new("merge_refuses");
    let tiles = render_tiles(&dir.sub("three"), 3, &[]);
    let path = |p: &Path| p.display().to_string();
    assert_merge_refused(&tiles[..2], &["missing tile 2 of 3 (given 2 files)"]);
    assert_merge_refused(&[tiles[0].clone()], &["missing tiles 1, 2 of 3"]);
    assert_merge_refused(
        &[
            tiles[0].clone(),
            tiles[1].clone(),
            tiles[1].clone(),
            tiles[2].clone(),
        ],
        &[&format!(
            "tile 1 of 3 is given twice: {} and {}",
            path(&tiles[1]),
            path(&tiles[1])
        )],
    );
    // Other settings: named.
    let seeded = dir.join("seeded.exr");
    render(&seeded, &["--tile", "1/3", "--seed", "7"]);
    assert_merge_refused(
        &[tiles[0].clone(), seeded.clone(), tiles[2].clone()],
        &[&path(&seeded), "from another render than", "seed 7 vs 0"],
    );
    // Another scene with the same settings: a light a little dimmer.
    let text = std::fs::read_to_string(scene()).unwrap();
    let dimmer = text.replacen("intensity = 0.75\n", "intensity = 0.7499\n", 1);
    assert_ne!(dimmer, text);
    let other_scene = dir.write("other.toml", dimmer);
    let other = dir.join("other.exr");
    let mut args: Vec<OsString> = vec!["render".into(), other_scene.into()];
    args.extend(SETTINGS.iter().map(OsString::from));
    args.extend([
        "--tile".into(),
        "2/3".into(),
        "-o".into(),
        other.clone().into(),
    ]);
    luch(&args).assert_ok();
    assert_merge_refused(
        &[tiles[0].clone(), tiles[1].clone(), other.clone()],
        &[&path(&other), "another scene (hash"],
    );
    // A tile of another split.
    let quarter = dir.join("quarter.exr");
    render(&quarter, &["--tile", "2/4"]);
    assert_merge_refused(
        &[tiles[0].clone(), tiles[1].clone(), quarter.clone()],
        &[&path(&quarter), "tile 2 of 4 of a 96x54 image"],
    );
    // A tile stopped early holds fewer passes.
    let early = dir.join("early.exr");
    render(&early, &["--tile", "1/3", "--time-limit", "0.000001"]);
    assert_merge_refused(
        &[tiles[0].clone(), early.clone(), tiles[2].clone()],
        &[
            &path(&early),
            "holds 1 of 4 passes",
            "render the tile again",
        ],
    );
    // An image that is not a tile.
    let plain = dir.join("plain.exr");
    render(&plain, &[]);
    assert_merge_refused(
        &[tiles[0].clone(), plain.clone()],
        &[&path(&plain), "not a luch tile"],
    );
    // The output may not be one of the tiles.
    let run = merge(&tiles, &tiles[0]);
    assert_error_containing(&run, &["is one of the tiles"]);
}

/// The JSON object of each non-empty line of `text`.
fn json_lines(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect()
}

#[test]
fn json_log_has_one_event_per_line() {
    require_device!();
    let dir = TempDir::new("json_log");
    let tile = dir.join("tile.exr");
    let run = render(&tile, &["--tile", "1/3", "--log-format", "json"]);
    assert!(run.stderr.trim().is_empty(), "stderr: {}", run.stderr);
    let events = json_lines(&run.stdout);
    let kinds: Vec<&str> = events
        .iter()
        .map(|e| e["event"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds,
        ["start", "progress", "progress", "progress", "progress", "done"]
    );
    let mut last_elapsed = 0.0;
    for e in &events {
        assert_eq!(e["tile"], "1/3", "{e}");
        assert!(e["time"].as_f64().unwrap() > 1.7e9, "{e}");
        let elapsed = e["elapsed_s"].as_f64().unwrap();
        assert!(elapsed >= last_elapsed, "{e}");
        last_elapsed = elapsed;
    }
    assert_eq!(events[0]["window"], serde_json::json!([0, 18, 96, 18]));
    assert_eq!(events[0]["passes"], 4);
    for (i, e) in events[1..5].iter().enumerate() {
        assert_eq!(e["pass"], i + 1);
        assert_eq!(e["passes"], 4);
    }
    let done = &events[5];
    assert_eq!(done["passes"], 4);
    assert_eq!(done["stopped"], serde_json::Value::Null);
    assert!(done["rays"].as_u64().unwrap() >= 4 * 96 * 18);
    assert_eq!(done["rays"], events[4]["rays"]);
    // An error is an event too, and still one line on stderr.
    let bad = dir.write("bad.toml", "[camera]\nfov = = 1\n");
    let run = luch([
        OsString::from("render"),
        bad.into(),
        "--tile".into(),
        "0/2".into(),
        "--log-format".into(),
        "json".into(),
        "-o".into(),
        dir.join("bad.exr").into(),
    ]);
    let line = assert_error_containing(&run, &["bad.toml:2:"]);
    let events = json_lines(&run.stdout);
    assert_eq!(events.len(), 1, "{}", run.stdout);
    assert_eq!(events[0]["event"], "error");
    assert_eq!(events[0]["tile"], "0/2");
    assert_eq!(
        format!("error: {}", events[0]["message"].as_str().unwrap()),
        line
    );
    // merge logs too.
    let tiles = render_tiles(&dir.sub("tiles"), 2, &[]);
    let mut args: Vec<OsString> = vec!["merge".into(), "--log-format".into(), "json".into()];
    args.extend(tiles.iter().map(OsString::from));
    args.extend(["-o".into(), dir.join("merged.png").into()]);
    let run = luch(&args);
    run.assert_ok();
    let events = json_lines(&run.stdout);
    assert_eq!(events.len(), 2, "{}", run.stdout);
    assert_eq!(
        (&events[0]["event"], &events[1]["event"]),
        (&"start".into(), &"done".into())
    );
    assert_eq!(events[1]["tiles"], 2);
}

/// A Vulkan loader manifest list naming lavapipe's ICD twice, so that the one CPU device is
/// listed as two; `None` (outside CI) where lavapipe's manifest is not installed.
fn lavapipe_twice(dir: &TempDir) -> Option<OsString> {
    let icd_dir = Path::new("/usr/share/vulkan/icd.d");
    let manifest = std::fs::read_dir(icd_dir).ok().and_then(|entries| {
        entries.filter_map(|e| e.ok().map(|e| e.path())).find(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            name.starts_with("lvp_icd") && name.ends_with(".json")
        })
    });
    let Some(manifest) = manifest else {
        assert!(
            !in_ci(),
            "CI=true needs lavapipe's ICD manifest in {icd_dir:?}"
        );
        eprintln!("note: no lavapipe manifest in {icd_dir:?}; two-device test skipped");
        return None;
    };
    let copy = dir.write("lvp_again.json", read(&manifest));
    let mut list = OsString::from(manifest);
    list.push(":");
    list.push(copy);
    Some(list)
}

fn luch_with_icds(icds: &OsString, args: &[OsString]) -> Run {
    luch_with_env(args, &[("VK_ICD_FILENAMES", icds.as_os_str())])
}

#[test]
fn two_devices_share_a_frame_with_one_devices_bits() {
    require_device!();
    let dir = TempDir::new("two_devices");
    let Some(icds) = lavapipe_twice(&dir) else {
        return;
    };
    let listing = luch_with_icds(&icds, &["devices".into()]);
    listing.assert_ok();
    let listed = listing
        .stdout_lines()
        .iter()
        .filter(|l| l.contains("llvmpipe") && !l.starts_with("      "))
        .count();
    assert_eq!(listed, 2, "{}", listing.stdout);
    let one = dir.join("one.png");
    render(&one, &["--aov", "normal"]);
    for devices in ["all", "1,0"] {
        let out = dir.sub(&format!("shared_{}", devices.replace(',', "_")));
        let image = out.join("one.png");
        let profile = out.join("profile.json");
        let trace = out.join("trace.json");
        let mut args: Vec<OsString> = vec!["render".into(), scene().into()];
        args.extend(SETTINGS.iter().map(OsString::from));
        args.extend(
            [
                "--devices",
                devices,
                "--aov",
                "normal",
                "--tile-size",
                "16",
                "--profile",
            ]
            .map(OsString::from),
        );
        args.extend([
            profile.clone().into(),
            "--trace-events".into(),
            trace.clone().into(),
            "-o".into(),
            image.clone().into(),
        ]);
        let run = luch_with_icds(&icds, &args);
        run.assert_ok();
        assert_same_file(&one, &image);
        assert_same_file(&dir.join("one.normal.exr"), &out.join("one.normal.exr"));
        let profile: serde_json::Value = serde_json::from_slice(&read(&profile)).unwrap();
        assert_eq!(profile["devices"].as_array().unwrap().len(), 2);
        let frame = &profile["frames"][0];
        let on = |d: u64| {
            frame["dispatches"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|x| x["device"] == d)
                .count()
        };
        // 24 tiles of up to 16×16 over 4 passes: each device takes some.
        assert!(on(0) > 0 && on(1) > 0, "dispatches {} and {}", on(0), on(1));
        let waves: u64 = frame["wave_log"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|w| w["retraced"] == false)
            .map(|w| w["pixels"].as_u64().unwrap())
            .sum();
        // Every slot of every tile and pass once: tiles of 16 columns (6 of them) by 16, 16,
        // 16 and 6 rows, each with the filter's margin of 2 pixels on every side, 4 passes.
        assert_eq!(waves, 6 * 20 * (20 + 20 + 20 + 10) * 4);
        let trace = String::from_utf8(read(&trace)).unwrap();
        assert!(
            trace.contains("GPU queue of device 1 (llvmpipe"),
            "{trace:.400}"
        );
    }
}
