//! Frames compared to the bit, and the small Whitted scene the sampling tests render.

use std::path::Path;

use luch::render::Frame;
use luch::sampling::Sampling;
use luch::scene::Scene;

/// scenes/whitted.toml at `width`×`height` with `sampling`.
pub fn whitted(width: u32, height: u32, sampling: Sampling) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/whitted.toml");
    let mut scene = Scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    scene.camera.width = width;
    scene.camera.height = height;
    scene.render.sampling = sampling;
    scene
}

/// The bits of a frame's linear film.
pub fn film_bits(frame: &Frame) -> Vec<u32> {
    frame.film.iter().flatten().map(|v| v.to_bits()).collect()
}

/// Asserts two frames are the same bits, film and pixels, and hold the same passes, naming the
/// first pixel whose film differs.
pub fn assert_same_frame(a: &Frame, b: &Frame, what: &str) {
    if let Some(i) = film_bits(a)
        .iter()
        .zip(film_bits(b))
        .position(|(x, y)| *x != y)
    {
        let p = i / 3;
        panic!(
            "{what}: film differs first at pixel ({}, {}): {:?} vs {:?}",
            p as u32 % a.width,
            p as u32 / a.width,
            a.film[p],
            b.film[p]
        );
    }
    assert_eq!(a.rgba8, b.rgba8, "{what}: rgba8 differs");
    assert_eq!(
        (a.passes, a.passes_planned),
        (b.passes, b.passes_planned),
        "{what}: passes"
    );
}
