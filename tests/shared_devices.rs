//! One frame on two devices: two logical devices (each in its own Vulkan instance) on the one
//! physical device take the tiles of each pass from one queue ([`render_shared`]), and the
//! frame is the one device's, bit for bit, for every sampler, stopped early or not.

mod common;

use std::sync::Arc;

use luch::render::{render_shared, Flow, Frame, RenderOptions, Renderer};
use luch::scene::{Filter, Sampler, Scene};
use luch::vk::{Context, ContextDesc, DeviceSelector, Validation};

fn whitted(sampler: Sampler, filter: Filter, samples: u32) -> Scene {
    let mut scene = common::frames::whitted(72, 40, Default::default());
    scene.render.max_depth = 3;
    let s = &mut scene.render.sampling;
    (s.sampler, s.filter, s.samples, s.aa_depth) = (sampler, filter, samples, 2);
    scene
}

/// Renders until `passes` passes are done.
fn passes(passes: u32) -> impl FnMut(&luch::render::Progress) -> Flow {
    move |p| match p.passes_done < passes {
        true => Flow::Continue,
        false => Flow::Stop,
    }
}

fn assert_same_frame(one: &Frame, shared: &Frame, what: &str) {
    common::frames::assert_same_frame(one, shared, what);
    assert_eq!(one.aov, shared.aov, "{what}: the AOVs differ");
    assert_eq!(one.stats.rays(), shared.stats.rays(), "{what}: rays");
    assert_eq!(one.stats.shadow_rays(), shared.stats.shadow_rays());
}

#[test]
fn two_logical_devices_render_the_one_devices_frame() {
    let Some(first) = common::context() else {
        return;
    };
    let second = Arc::new(
        Context::new(&ContextDesc {
            device: DeviceSelector::Index(first.info.index),
            validation: if first.validation {
                Validation::Required
            } else {
                Validation::Off
            },
        })
        .expect("a second logical device on the same physical device"),
    );
    for (sampler, filter, samples, aov, stop_after) in [
        (Sampler::Grid, Filter::Box, 1, true, None),
        (Sampler::Random, Filter::Gaussian, 2, true, None),
        (Sampler::Jittered, Filter::Mitchell, 3, false, Some(4)),
        (Sampler::Adaptive, Filter::Box, 1, false, None),
    ] {
        let what = format!("{sampler:?} {filter:?} {samples} aov {aov} stop {stop_after:?}");
        let scene = whitted(sampler, filter, samples);
        let options = RenderOptions {
            tile_size: Some(16),
            aov,
            ..Default::default()
        };
        let stop = stop_after.unwrap_or(u32::MAX);
        let one = Renderer::new(&first, &scene, options)
            .expect("renderer")
            .render_with(&mut passes(stop))
            .expect("render");
        let shared_options = RenderOptions {
            devices: 2,
            ..options
        };
        let renderers =
            [&first, &second].map(|c| Renderer::new(c, &scene, shared_options).expect("renderer"));
        let shared = render_shared(&renderers, &mut passes(stop)).expect("shared render");
        assert_same_frame(&one, &shared, &what);
        if let Some(n) = stop_after {
            assert_eq!(shared.passes, n, "{what}");
        }
        // 5 × 3 tiles a pass: both devices took some.
        let on = |d| {
            shared
                .stats
                .dispatch_log
                .iter()
                .filter(|r| r.device == d)
                .count()
        };
        assert!(
            on(0) > 0 && on(1) > 0,
            "{what}: {} and {} dispatches",
            on(0),
            on(1)
        );
        assert_eq!(
            shared.stats.dispatch_log.len(),
            one.stats.dispatch_log.len(),
            "{what}: the same work, split"
        );
    }
    // Renderers set up for different frames are refused.
    let a = Renderer::new(
        &first,
        &whitted(Sampler::Grid, Filter::Box, 1),
        Default::default(),
    )
    .expect("renderer");
    let b = Renderer::new(
        &second,
        &whitted(Sampler::Grid, Filter::Box, 2),
        Default::default(),
    )
    .expect("renderer");
    let err = render_shared(&[a, b], &mut |_| Flow::Continue)
        .expect_err("refused")
        .to_string();
    assert!(err.contains("set up for different frames"), "{err}");
    common::assert_no_validation_messages(&first);
    common::assert_no_validation_messages(&second);
}
