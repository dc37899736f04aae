//! The tile file: an OpenEXR image whose data window is the tile's band of the image and whose
//! display window is the whole image, so that any EXR viewer shows it in place.
//!
//! Channels (one scanline layer, ZIP-compressed):
//! - `R`, `G`, `B`: the linear film, 32-bit float, as `-o out.exr` writes it;
//! - `luch.rgba8`: the 8-bit pixels the renderer resolved (sRGB or linear as asked), packed
//!   little-endian R, G, B, A in a 32-bit unsigned sample, so that a merged PNG is the same
//!   bits as a one-process render's;
//! - with AOVs, `luch.aov.NAME`: each word of the pixels' [`AovPixel`], its bits in a 32-bit
//!   unsigned sample.
//!
//! One header attribute, `luch` (text), holds the [`TileHeader`] as JSON: what `merge` checks.
//! The file holds nothing that changes between two runs of the same tile on the same device
//! (no times, no host names), so a tile rendered again is the same file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Image, IntegerBounds, Layer,
    LayerAttributes, ReadChannels, ReadLayers, SmallVec, Text, Vec2, WritableImage,
};
use serde::{Deserialize, Serialize};

use super::{RenderKey, TileSpec};
use crate::aov::Aov;
use crate::error::{Error, Result};
use crate::gpu::AovPixel;
use crate::render::{Frame, FrameStats, Tile};

/// [`TileHeader::format`].
pub const TILE_FORMAT: &str = "luch-tile";
/// [`TileHeader::version`]: changes when a field or channel changes meaning.
pub const TILE_VERSION: u32 = 1;
/// The header attribute holding the [`TileHeader`].
pub const HEADER_ATTRIBUTE: &str = "luch";
/// The channel of the 8-bit pixels.
pub const RGBA8_CHANNEL: &str = "luch.rgba8";

/// The words of an [`AovPixel`] a tile keeps, by channel name (the padding is left out).
const AOV_WORDS: [(&str, usize); 13] = [
    ("luch.aov.cells", 0),
    ("luch.aov.tests", 1),
    ("luch.aov.rays", 2),
    ("luch.aov.shadow_rays", 3),
    ("luch.aov.intervals", 4),
    ("luch.aov.normal.x", 8),
    ("luch.aov.normal.y", 9),
    ("luch.aov.normal.z", 10),
    ("luch.aov.depth", 11),
    ("luch.aov.albedo.r", 12),
    ("luch.aov.albedo.g", 13),
    ("luch.aov.albedo.b", 14),
    ("luch.aov.albedo.hit", 15),
];

/// What a tile file says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TileHeader {
    /// Always [`TILE_FORMAT`].
    pub format: String,
    /// [`TILE_VERSION`] of the writer.
    pub version: u32,
    /// The scene file as given on the command line (for messages; not compared).
    pub scene: String,
    /// [`RenderKey::hash`]: of the scene as loaded and of the settings.
    pub scene_hash: String,
    /// [`RenderKey::settings`].
    pub settings: BTreeMap<String, String>,
    /// The whole image's size.
    pub image_width: u32,
    pub image_height: u32,
    /// This is tile `tile` of `tiles` ([`TileSpec`]).
    pub tile: u32,
    pub tiles: u32,
    /// Its window of the image: x, y, width, height.
    pub window: [u32; 4],
    /// Passes accumulated, and how many the settings ask for.
    pub passes: u32,
    pub passes_planned: u32,
    pub adaptive: bool,
    /// AOVs asked for, by name, in order ([`Aov::name`]); their words are in the file.
    pub aovs: Vec<String>,
    /// The device that rendered it (for messages; not compared).
    pub device: String,
}

impl TileHeader {
    /// The header of `frame`, tile `spec` of the render `key`.
    pub fn new(
        scene: &Path,
        key: &RenderKey,
        spec: TileSpec,
        frame: &Frame,
        aovs: &[Aov],
        device: &str,
    ) -> TileHeader {
        let w = frame.window;
        TileHeader {
            format: TILE_FORMAT.to_string(),
            version: TILE_VERSION,
            scene: scene.display().to_string(),
            scene_hash: key.hash.clone(),
            settings: key.settings.clone(),
            image_width: frame.image_width,
            image_height: frame.image_height,
            tile: spec.index,
            tiles: spec.count,
            window: [w.x, w.y, w.width, w.height],
            passes: frame.passes,
            passes_planned: frame.passes_planned,
            adaptive: frame.adaptive,
            aovs: aovs.iter().map(|a| a.name().to_string()).collect(),
            device: device.to_string(),
        }
    }

    fn key(&self) -> RenderKey {
        RenderKey {
            hash: self.scene_hash.clone(),
            settings: self.settings.clone(),
        }
    }

    fn window_tile(&self) -> Tile {
        let [x, y, width, height] = self.window;
        Tile {
            x,
            y,
            width,
            height,
        }
    }
}

/// JSON with every character beyond ASCII escaped: EXR text is bytes, and a reader should not
/// have to guess their encoding.
fn ascii_json(header: &TileHeader) -> Result<String> {
    let json = serde_json::to_string(header).map_err(|e| Error::InvalidArgument {
        what: "tile header",
        msg: e.to_string(),
    })?;
    let mut out = String::with_capacity(json.len());
    for c in json.chars() {
        if c.is_ascii() {
            out.push(c);
        } else {
            let mut units = [0u16; 2];
            for u in c.encode_utf16(&mut units) {
                out.push_str(&format!("\\u{u:04x}"));
            }
        }
    }
    Ok(out)
}

/// Writes `frame` (the render of `header`'s window) as a tile file at `path`, atomically.
pub fn write_tile(path: &Path, header: &TileHeader, frame: &Frame) -> Result<()> {
    let output = |msg: String| Error::Output {
        path: path.to_path_buf(),
        msg,
    };
    let window = header.window_tile();
    if (frame.width, frame.height) != (window.width, window.height) {
        return Err(output("the frame is not the tile's window".into()));
    }
    let json = ascii_json(header)?;
    let f32s = |c: usize| FlatSamples::F32(frame.film.iter().map(|p| p[c]).collect());
    let mut channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    channels.push(AnyChannel::new("R", f32s(0)));
    channels.push(AnyChannel::new("G", f32s(1)));
    channels.push(AnyChannel::new("B", f32s(2)));
    channels.push(AnyChannel::new(
        RGBA8_CHANNEL,
        FlatSamples::U32(
            frame
                .rgba8
                .chunks_exact(4)
                .map(|p| u32::from_le_bytes([p[0], p[1], p[2], p[3]]))
                .collect(),
        ),
    ));
    if let Some(aov) = &frame.aov {
        for (name, word) in AOV_WORDS {
            let words = aov
                .iter()
                .map(|p| bytemuck::cast::<AovPixel, [u32; 16]>(*p)[word])
                .collect();
            channels.push(AnyChannel::new(name, FlatSamples::U32(words)));
        }
    }
    let attributes = LayerAttributes {
        layer_position: Vec2(window.x as i32, window.y as i32),
        ..LayerAttributes::default()
    };
    let layer = Layer::new(
        Vec2(window.width as usize, window.height as usize),
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    let mut image = Image::from_layer(layer);
    image.attributes.display_window = IntegerBounds::new(
        Vec2(0, 0),
        Vec2(header.image_width as usize, header.image_height as usize),
    );
    // One attribute only: the library keeps attributes in a hash map, whose order would differ
    // from run to run with several.
    image.attributes.other.insert(
        Text::from(HEADER_ATTRIBUTE),
        AttributeValue::Text(Text::from(json.as_str())),
    );
    crate::output::write_atomically(path, |temp| {
        image.write().to_file(temp).map_err(|e| e.to_string())
    })
}

/// Where a tile file's problem is.
fn bad(path: &Path, msg: impl std::fmt::Display) -> Error {
    Error::InvalidArgument {
        what: "tile",
        msg: format!("{}: {msg}", path.display()),
    }
}

/// Reads only the [`TileHeader`] of the tile file at `path`.
pub fn read_header(path: &Path) -> Result<TileHeader> {
    let file = std::fs::File::open(path).map_err(|e| bad(path, e))?;
    let meta = exr::meta::MetaData::read_from_buffered(std::io::BufReader::new(file), false)
        .map_err(|e| bad(path, format!("not an OpenEXR file ({e})")))?;
    let text = meta
        .headers
        .iter()
        .find_map(|h| {
            // A single-layer file's attributes are read as the layer's.
            let name = Text::from(HEADER_ATTRIBUTE);
            match h
                .shared_attributes
                .other
                .get(&name)
                .or_else(|| h.own_attributes.other.get(&name))
            {
                Some(AttributeValue::Text(t)) => Some(t.to_string()),
                _ => None,
            }
        })
        .ok_or_else(|| {
            bad(
                path,
                "not a luch tile (no `luch` header attribute; render one with --tile I/N)",
            )
        })?;
    let header: TileHeader =
        serde_json::from_str(&text).map_err(|e| bad(path, format!("bad tile header ({e})")))?;
    if header.format != TILE_FORMAT || header.version != TILE_VERSION {
        return Err(bad(
            path,
            format!(
                "tile format {} version {}; this luch reads {TILE_FORMAT} version {TILE_VERSION}",
                header.format, header.version
            ),
        ));
    }
    Ok(header)
}

/// A tile's pixels as read back.
struct TilePixels {
    film: Vec<[f32; 3]>,
    rgba8: Vec<u8>,
    aov: Option<Vec<AovPixel>>,
}

/// Reads the pixels of the tile file at `path`, whose header is `header`.
fn read_pixels(path: &Path, header: &TileHeader) -> Result<TilePixels> {
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| bad(path, format!("cannot read its pixels ({e})")))?;
    let layer = &image.layer_data;
    let window = header.window_tile();
    if layer.size != Vec2(window.width as usize, window.height as usize)
        || layer.attributes.layer_position != Vec2(window.x as i32, window.y as i32)
    {
        return Err(bad(
            path,
            "its data window is not the window its header names",
        ));
    }
    let n = window.pixels() as usize;
    let channel = |name: &str| {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.bytes() == name.as_bytes())
            .map(|c| &c.sample_data)
            .filter(|s| s.len() == n)
            .ok_or_else(|| bad(path, format!("channel {name} is missing")))
    };
    let f32s = |name: &str| match channel(name)? {
        FlatSamples::F32(v) => Ok(v),
        _ => Err(bad(path, format!("channel {name} is not 32-bit float"))),
    };
    let u32s = |name: &str| match channel(name)? {
        FlatSamples::U32(v) => Ok(v),
        _ => Err(bad(path, format!("channel {name} is not 32-bit unsigned"))),
    };
    let (r, g, b) = (f32s("R")?, f32s("G")?, f32s("B")?);
    let film = (0..n).map(|i| [r[i], g[i], b[i]]).collect();
    let rgba8 = u32s(RGBA8_CHANNEL)?
        .iter()
        .flat_map(|p| p.to_le_bytes())
        .collect();
    let aov = match header.aovs.is_empty() {
        true => None,
        false => {
            let mut pixels = vec![[0u32; 16]; n];
            for (name, word) in AOV_WORDS {
                for (p, &v) in pixels.iter_mut().zip(u32s(name)?) {
                    p[word] = v;
                }
            }
            Some(pixels.into_iter().map(bytemuck::cast).collect())
        }
    };
    Ok(TilePixels { film, rgba8, aov })
}

/// The image put together from its tiles.
pub struct Merged {
    /// The whole image; its statistics are empty.
    pub frame: Frame,
    /// The AOVs the tiles hold, to write beside the image as the render would have.
    pub aovs: Vec<Aov>,
    /// The header of tile 0.
    pub header: TileHeader,
}

/// Puts the tiles at `paths` together: every tile of one render, each once. Missing,
/// duplicate and mismatched tiles are errors that name them; the headers are all checked
/// before any pixels are read.
pub fn merge(paths: &[PathBuf]) -> Result<Merged> {
    let Some(first_path) = paths.first() else {
        return Err(Error::InvalidArgument {
            what: "merge",
            msg: "no tile files given".into(),
        });
    };
    let headers = paths
        .iter()
        .map(|p| read_header(p))
        .collect::<Result<Vec<_>>>()?;
    let first = &headers[0];
    let key = first.key();
    let count = first.tiles;
    let mut by_index: Vec<Option<usize>> = vec![None; count as usize];
    for (i, (path, h)) in paths.iter().zip(&headers).enumerate() {
        if let Some(diff) = key.difference(&h.key()) {
            return Err(bad(
                path,
                format!("from another render than {}: {diff}", first_path.display()),
            ));
        }
        if h.tiles != count
            || (h.image_width, h.image_height) != (first.image_width, first.image_height)
        {
            return Err(bad(
                path,
                format!(
                    "tile {} of {} of a {}x{} image, but {} is tile {} of {} of {}x{}",
                    h.tile,
                    h.tiles,
                    h.image_width,
                    h.image_height,
                    first_path.display(),
                    first.tile,
                    count,
                    first.image_width,
                    first.image_height
                ),
            ));
        }
        let expected = TileSpec {
            index: h.tile,
            count,
        }
        .window(h.image_width, h.image_height)
        .ok()
        .filter(|_| h.tile < count);
        if expected != Some(h.window_tile()) {
            return Err(bad(
                path,
                format!(
                    "its window {:?} is not tile {} of {count}",
                    h.window, h.tile
                ),
            ));
        }
        if (h.passes, h.passes_planned) != (first.passes, first.passes_planned) {
            return Err(bad(
                path,
                format!(
                    "holds {} of {} passes, but {} holds {} of {}: render the tile again",
                    h.passes,
                    h.passes_planned,
                    first_path.display(),
                    first.passes,
                    first.passes_planned
                ),
            ));
        }
        match by_index[h.tile as usize] {
            Some(j) => {
                return Err(Error::InvalidArgument {
                    what: "merge",
                    msg: format!(
                        "tile {} of {count} is given twice: {} and {}",
                        h.tile,
                        paths[j].display(),
                        path.display()
                    ),
                })
            }
            None => by_index[h.tile as usize] = Some(i),
        }
    }
    let missing: Vec<String> = (0..count)
        .filter(|&i| by_index[i as usize].is_none())
        .map(|i| i.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(Error::InvalidArgument {
            what: "merge",
            msg: format!(
                "missing tile{} {} of {count} (given {} file{})",
                if missing.len() == 1 { "" } else { "s" },
                missing.join(", "),
                paths.len(),
                if paths.len() == 1 { "" } else { "s" }
            ),
        });
    }
    let aovs = first
        .aovs
        .iter()
        .map(|name| {
            Aov::parse(name).ok_or_else(|| bad(first_path, format!("unknown AOV {name:?}")))
        })
        .collect::<Result<Vec<_>>>()?;
    let (width, height) = (first.image_width, first.image_height);
    let pixels = width as usize * height as usize;
    let mut frame = Frame {
        width,
        height,
        window: Tile::whole(width, height),
        image_width: width,
        image_height: height,
        rgba8: vec![0; 4 * pixels],
        film: vec![[0.0; 3]; pixels],
        passes: first.passes,
        passes_planned: first.passes_planned,
        adaptive: first.adaptive,
        aov: (!aovs.is_empty()).then(|| vec![AovPixel::default(); pixels]),
        stats: FrameStats::default(),
    };
    for (path, header) in paths.iter().zip(&headers) {
        let tile = read_pixels(path, header)?;
        let w = header.window_tile();
        // A band is whole rows: one contiguous range of the image.
        let at = w.y as usize * width as usize;
        let n = w.pixels() as usize;
        frame.film[at..at + n].copy_from_slice(&tile.film);
        frame.rgba8[4 * at..4 * (at + n)].copy_from_slice(&tile.rgba8);
        if let (Some(all), Some(part)) = (frame.aov.as_mut(), tile.aov.as_ref()) {
            all[at..at + n].copy_from_slice(part);
        }
    }
    Ok(Merged {
        frame,
        aovs,
        header: headers[by_index[0].unwrap_or(0)].clone(),
    })
}
