//! A frame is the same bits for any wave size, tile split and repeated render, for every
//! sampler and filter: sample positions and lens points are keyed by image pixel and sample
//! index, and accumulate_film gathers in a fixed order. Renders are whitted.toml at 48×27 with
//! 2×2 samples. Each renderer costs about 3 s of pipeline compilation on lavapipe (5 s with
//! validation), so the matrix pairs each sampler and filter with one split rather than all.

mod common;

use luch::render::{RenderOptions, Renderer};
use luch::sampling::{Filter, Sampler, Sampling};
use luch::scene::Scene;

use common::frames::assert_same_frame as assert_same;

fn whitted(sampling: Sampling) -> Scene {
    common::frames::whitted(48, 27, sampling)
}

/// Renders `sampling` with the default waves and one tile, twice with the same renderer, then
/// with each split of `splits` (wave size, tile size), and asserts every frame is the same bits.
fn check(sampler: Sampler, filter: Filter, splits: &[(Option<u32>, Option<u32>)]) {
    let Some(context) = common::context() else {
        return;
    };
    let sampling = Sampling {
        samples: 2,
        sampler,
        filter,
        seed: 7,
        ..Sampling::default()
    };
    let what = format!("{} / {}", sampler.name(), filter.name());
    let scene = whitted(sampling);
    let renderer = Renderer::new(&context, &scene, RenderOptions::default()).unwrap();
    assert_eq!(renderer.tiles().len(), 1);
    let reference = renderer.render().unwrap();
    assert_eq!(reference.passes, 4, "{what}: samples 2 is 2×2 passes");
    // The same renderer again, as `--frames 2` does.
    assert_same(
        &reference,
        &renderer.render().unwrap(),
        &format!("{what}, again"),
    );
    for &(wave_size, tile_size) in splits {
        let options = RenderOptions {
            wave_size,
            tile_size,
            ..RenderOptions::default()
        };
        let split = Renderer::new(&context, &scene, options).unwrap();
        let frame = split.render().unwrap();
        assert_same(
            &reference,
            &frame,
            &format!(
                "{what}: {} tiles of {tile_size:?} px, wave size {wave_size:?}",
                split.tiles().len()
            ),
        );
    }
    common::assert_no_validation_messages(&context);
}

#[test]
fn grid_box_is_the_same_bits_in_tiles_of_7_and_waves_of_37() {
    check(Sampler::Grid, Filter::Box, &[(Some(37), Some(7))]);
}

#[test]
fn jittered_mitchell_is_the_same_bits_in_tiles_of_7_and_waves_of_37() {
    // The widest default filter: a margin of 2 pixels around every tile.
    check(Sampler::Jittered, Filter::Mitchell, &[(Some(37), Some(7))]);
}

#[test]
fn random_gaussian_is_the_same_bits_in_tiles_of_16_and_waves_of_1000() {
    check(Sampler::Random, Filter::Gaussian, &[(Some(1000), Some(16))]);
}

#[test]
fn jittered_tent_is_the_same_bits_in_waves_of_37() {
    check(Sampler::Jittered, Filter::Tent, &[(Some(37), None)]);
}
