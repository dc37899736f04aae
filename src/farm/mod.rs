//! Rendering one frame in pieces for a farm: `--tile I/N` renders band I of N of the image
//! ([`crate::render::tiles::band`]) into a tile file, and `luch merge` puts the tiles back
//! together. The fixed-point film and the counter-based random numbers make each band's
//! pixels the same bits as in a render of the whole image, so the merged image is too.
//!
//! A tile file ([`tile_file`]) records what the render was (a hash of the scene and settings,
//! and the settings by name), so that tiles of different renders are refused by name.

pub mod tile_file;

use std::collections::BTreeMap;
use std::fmt::Write as _;

use sha2::{Digest, Sha256};

use crate::aov::Aov;
use crate::error::{Error, Result};
use crate::render::{FilmAtomics, OutputEncoding, RenderOptions, Tile};
use crate::scene::Scene;

pub use tile_file::{merge, read_header, write_tile, Merged, TileHeader};

/// Tile `index` of `count` (`--tile I/N`, 0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileSpec {
    pub index: u32,
    pub count: u32,
}

impl TileSpec {
    /// Parses `I/N` with 0 <= I < N.
    pub fn parse(text: &str) -> std::result::Result<TileSpec, String> {
        let malformed = || format!("{text:?}: expected I/N, tile I (from 0) of N, e.g. 0/8");
        let (i, n) = text.split_once('/').ok_or_else(malformed)?;
        let (index, count) = match (i.trim().parse::<u32>(), n.trim().parse::<u32>()) {
            (Ok(i), Ok(n)) => (i, n),
            _ => return Err(malformed()),
        };
        if count == 0 {
            return Err(format!("{text:?}: N must be at least 1"));
        }
        if index >= count {
            return Err(format!(
                "{text:?}: tile {index} of {count} does not exist; tiles are numbered 0 to {}",
                count - 1
            ));
        }
        Ok(TileSpec { index, count })
    }

    /// The window of a `width`×`height` image this tile covers: its band.
    pub fn window(&self, width: u32, height: u32) -> Result<Tile> {
        crate::render::tiles::band(width, height, self.index, self.count).ok_or_else(|| {
            Error::InvalidArgument {
                what: "--tile",
                msg: format!(
                    "{}/{}: an image {height} pixels high has at most {height} tiles (bands of \
                     whole rows)",
                    self.index, self.count
                ),
            }
        })
    }
}

/// What a render is, for telling whether tiles belong together: the settings that change its
/// pixels, by name, and a hash of those and of the whole scene as loaded (every object, mesh
/// triangle, material and light, after the command line's overrides).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RenderKey {
    /// Hex SHA-256.
    pub hash: String,
    pub settings: BTreeMap<String, String>,
}

/// Feeds formatted text into a hash without building the string.
struct HashWriter(Sha256);

impl std::fmt::Write for HashWriter {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        self.0.update(s.as_bytes());
        Ok(())
    }
}

impl RenderKey {
    /// The key of rendering `scene` with `options`, writing `aovs`.
    pub fn new(scene: &Scene, options: &RenderOptions, aovs: &[Aov]) -> RenderKey {
        let s = &scene.render.sampling;
        let optional = |v: Option<f32>| v.map(|v| v.to_string()).unwrap_or("default".into());
        let settings: BTreeMap<String, String> = [
            ("width", scene.camera.width.to_string()),
            ("height", scene.camera.height.to_string()),
            ("max_depth", scene.render.max_depth.to_string()),
            (
                "min_contribution",
                scene.render.min_contribution.to_string(),
            ),
            ("samples", s.samples.to_string()),
            ("sampler", s.sampler.name().to_string()),
            ("filter", s.filter.name().to_string()),
            ("filter_radius", optional(s.filter_radius)),
            ("seed", s.seed.to_string()),
            ("aa_threshold", s.aa_threshold.to_string()),
            ("aa_depth", s.aa_depth.to_string()),
            (
                "film",
                match options.film {
                    FilmAtomics::FixedPoint => "fixed",
                    FilmAtomics::Float => "float",
                }
                .to_string(),
            ),
            (
                "encoding",
                match options.encoding {
                    OutputEncoding::Srgb => "srgb",
                    OutputEncoding::Linear => "linear",
                }
                .to_string(),
            ),
            ("grid_density", optional(options.grid_density)),
            (
                "accel",
                options
                    .accel
                    .or(scene.render.accel)
                    .unwrap_or_default()
                    .to_string(),
            ),
            (
                "aov",
                aovs.iter().map(|a| a.name()).collect::<Vec<_>>().join(","),
            ),
            ("luch_version", env!("CARGO_PKG_VERSION").to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let mut hash = HashWriter(Sha256::new());
        // Debug output prints every field, floats to the last bit that tells them apart.
        let _ = write!(hash, "{scene:?}\n{settings:?}");
        let digest = hash.0.finalize();
        let hash = digest.iter().fold(String::new(), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        });
        RenderKey { hash, settings }
    }

    /// How `other` differs from this key, for an error message: the settings that differ, or
    /// the scene when only the hash does; `None` when they are the same render.
    pub fn difference(&self, other: &RenderKey) -> Option<String> {
        if self == other {
            return None;
        }
        let keys: std::collections::BTreeSet<&String> =
            self.settings.keys().chain(other.settings.keys()).collect();
        let differ: Vec<String> = keys
            .into_iter()
            .filter(|k| self.settings.get(*k) != other.settings.get(*k))
            .map(|k| {
                let get = |m: &BTreeMap<String, String>| {
                    m.get(k).cloned().unwrap_or_else(|| "none".into())
                };
                format!("{k} {} vs {}", get(&other.settings), get(&self.settings))
            })
            .collect();
        Some(match differ.is_empty() {
            true => format!(
                "another scene (hash {} vs {})",
                &other.hash[..other.hash.len().min(12)],
                &self.hash[..self.hash.len().min(12)]
            ),
            false => differ.join(", "),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tile_specs_parse_and_refuse_what_is_not_one() {
        assert_eq!(TileSpec::parse("0/8"), Ok(TileSpec { index: 0, count: 8 }));
        assert_eq!(TileSpec::parse("7/8"), Ok(TileSpec { index: 7, count: 8 }));
        for (bad, fragment) in [
            ("3/2", "tiles are numbered 0 to 1"),
            ("2/2", "tiles are numbered 0 to 1"),
            ("a/b", "expected I/N"),
            ("0/0", "N must be at least 1"),
            ("1", "expected I/N"),
            ("-1/4", "expected I/N"),
            ("1/4/2", "expected I/N"),
            ("", "expected I/N"),
        ] {
            let err = TileSpec::parse(bad).unwrap_err();
            assert!(err.contains(fragment), "{bad}: {err}");
        }
    }

    #[test]
    fn a_tile_is_a_band_and_there_are_no_more_bands_than_rows() {
        let spec = TileSpec { index: 1, count: 3 };
        assert_eq!(
            spec.window(10, 9).unwrap(),
            Tile {
                x: 0,
                y: 3,
                width: 10,
                height: 3
            }
        );
        let err = TileSpec {
            index: 0,
            count: 10,
        }
        .window(10, 9)
        .unwrap_err()
        .to_string();
        assert!(err.contains("at most 9 tiles"), "{err}");
    }

    #[test]
    fn keys_differ_by_the_settings_that_differ_and_by_the_scene() {
        let scene = Scene::from_toml(
            "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, 1]\nwidth = 8\nheight = 6\n[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 5]\nradius = 1\n",
            std::path::Path::new("key.toml"),
        )
        .unwrap();
        let options = RenderOptions::default();
        let key = RenderKey::new(&scene, &options, &[]);
        assert_eq!(key, RenderKey::new(&scene.clone(), &options, &[]));
        let mut more = scene.clone();
        more.render.sampling.samples = 3;
        let other = RenderKey::new(&more, &options, &[]);
        assert_eq!(key.difference(&other).unwrap(), "samples 3 vs 1");
        let mut moved = scene.clone();
        if let crate::scene::Shape::Sphere(sphere) = &mut moved.objects[0].shape {
            sphere.center.x += 1e-6;
        }
        let moved = RenderKey::new(&moved, &options, &[]);
        assert_ne!(key.hash, moved.hash);
        assert!(key.difference(&moved).unwrap().starts_with("another scene"));
        let linear = RenderOptions {
            encoding: OutputEncoding::Linear,
            ..options
        };
        assert_eq!(
            key.difference(&RenderKey::new(&scene, &linear, &[Aov::Depth]))
                .unwrap(),
            "aov depth vs , encoding linear vs srgb"
        );
    }
}
