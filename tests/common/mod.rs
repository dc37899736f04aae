//! Shared test setup: a Vulkan context on lavapipe (or whatever device is present) with
//! validation on whenever the layer is installed. Under CI (`CI=true`) a missing device or a
//! missing validation layer fails the test instead of skipping it.
#![allow(dead_code)]

pub mod csg;
pub mod frames;
pub mod geometry;
pub mod optics;

use std::path::Path;
use std::sync::Arc;

use luch::render::{Frame, RenderOptions, Renderer};
use luch::scene::Scene;
use luch::vk::{Context, ContextDesc, DeviceSelector, Validation};

pub fn in_ci() -> bool {
    std::env::var("CI").map(|v| v == "true").unwrap_or(false)
}

/// A context, or `None` (with a note) when no device exists outside CI.
pub fn context() -> Option<Arc<Context>> {
    let desc = ContextDesc {
        device: DeviceSelector::Auto,
        validation: if in_ci() {
            Validation::Required
        } else {
            Validation::IfInstalled
        },
    };
    match Context::new(&desc) {
        Ok(c) => Some(Arc::new(c)),
        Err(e) if !in_ci() => {
            eprintln!("note: no Vulkan device, GPU test skipped: {e}");
            None
        }
        Err(e) => panic!("CI=true needs a Vulkan device with validation: {e}"),
    }
}

/// Fails the test on any validation message.
pub fn assert_no_validation_messages(context: &Context) {
    let messages = context.validation_messages();
    assert!(
        messages.is_empty(),
        "{} validation messages:\n{}",
        messages.len(),
        messages.join("\n")
    );
}

pub fn scene(text: &str) -> Scene {
    Scene::from_toml(text, Path::new("test.toml")).unwrap_or_else(|e| panic!("test scene: {e}"))
}

/// Renders and checks that validation stayed silent.
pub fn render(context: &Arc<Context>, scene: &Scene, options: RenderOptions) -> Frame {
    let renderer = Renderer::new(context, scene, options).expect("renderer");
    let frame = renderer.render().expect("render");
    assert_no_validation_messages(context);
    frame
}

/// Writes an image next to the test binary's target dir for inspection when a comparison fails.
pub fn save_debug_image(
    name: &str,
    width: u32,
    height: u32,
    rgb: impl Fn(u32, u32) -> [u8; 3],
) -> String {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(format!("{name}.png"));
    let img = image::RgbImage::from_fn(width, height, |x, y| image::Rgb(rgb(x, y)));
    let _ = img.save(&path);
    path.display().to_string()
}
