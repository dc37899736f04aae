//! The image in tiles: each tile is traced pass by pass into a sample film of its own, with a
//! margin as wide as the filter reaches, so that every pixel sees exactly the samples it would in
//! one tile and any split gives the same bits.
//!
//! Two splits use that: the tiles one renderer traces a window of the image in (squares,
//! [`tiles`]), and the bands a farm renders in separate processes (`--tile I/N`, [`band`]), each
//! band a window of its own.

use crate::sampling::Sampling;

/// A rectangle of the image, in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// Most pixels one tile holds unless asked otherwise: its accumulation (16 bytes a pixel) and
/// sample film stay far below any device's binding limits.
pub const DEFAULT_TILE_PIXELS: u64 = 1 << 22;

impl Tile {
    /// The whole `width`×`height` image.
    pub fn whole(width: u32, height: u32) -> Tile {
        Tile {
            x: 0,
            y: 0,
            width,
            height,
        }
    }

    pub fn pixels(&self) -> u32 {
        self.width * self.height
    }

    /// Sample slots of the tile's film: the tile and its margin of `apron` pixels each side.
    pub fn slots(&self, apron: u32) -> u32 {
        (self.width + 2 * apron) * (self.height + 2 * apron)
    }
}

/// The pixels on each side of a pixel whose samples its filter can reach: the samples of pixel
/// q lie within [q, q + 1), so q reaches p's centre when |q − p| < radius + 1/2.
pub fn apron(sampling: &Sampling) -> u32 {
    ((sampling.radius() + 0.5).ceil() as u32).saturating_sub(1)
}

/// Tiles covering `window` exactly once, row by row from its corner: squares of side
/// `tile_size` (the last row and column are cut to the window), or when `tile_size` is `None`
/// the whole window if it holds at most `max_pixels` pixels and `devices` is 1, else squares as
/// large as `max_pixels` allows and small enough to give each of `devices` renderers sharing
/// the window several ([`TILES_PER_DEVICE`]), but no smaller than [`MIN_SHARED_TILE`].
pub fn tiles(window: Tile, tile_size: Option<u32>, max_pixels: u64, devices: u32) -> Vec<Tile> {
    let pixels = window.pixels() as u64;
    let largest = ((max_pixels as f64).sqrt() as u32).max(1);
    let side = match tile_size {
        Some(side) => side.max(1),
        None if devices <= 1 && pixels <= max_pixels => return vec![window],
        None if devices <= 1 => largest,
        None => {
            let shared = (pixels as f64 / (TILES_PER_DEVICE * devices) as f64).sqrt() as u32;
            shared.max(MIN_SHARED_TILE).min(largest)
        }
    };
    let mut out = Vec::new();
    for y in (0..window.height).step_by(side as usize) {
        for x in (0..window.width).step_by(side as usize) {
            out.push(Tile {
                x: window.x + x,
                y: window.y + y,
                width: side.min(window.width - x),
                height: side.min(window.height - y),
            });
        }
    }
    out
}

/// Tiles each of several devices sharing a window gets, at least, by default: enough that a
/// fast device takes more of them than a slow one.
pub const TILES_PER_DEVICE: u32 = 8;

/// The smallest default side of a shared tile: below it a tile's fixed costs (its submissions
/// and read-backs) outweigh the balance more tiles give.
pub const MIN_SHARED_TILE: u32 = 64;

/// Band `index` of `count` of a `width`×`height` image: the rows from ⌊index·height/count⌋ up
/// to ⌊(index + 1)·height/count⌋, full width, so that the bands cover the image exactly once and
/// differ in height by at most one row. `None` unless `index < count <= height`.
pub fn band(width: u32, height: u32, index: u32, count: u32) -> Option<Tile> {
    if index >= count || count > height {
        return None;
    }
    let row = |i: u32| (i as u64 * height as u64 / count as u64) as u32;
    Some(Tile {
        x: 0,
        y: row(index),
        width,
        height: row(index + 1) - row(index),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Filter;

    #[test]
    fn tiles_cover_the_image_exactly_once() {
        for (w, h, side) in [
            (7, 5, Some(3)),
            (16, 16, Some(16)),
            (1, 9, Some(4)),
            (5, 5, None),
        ] {
            let mut covered = vec![0u32; (w * h) as usize];
            for t in tiles(Tile::whole(w, h), side, 1 << 20, 1) {
                for y in t.y..t.y + t.height {
                    for x in t.x..t.x + t.width {
                        covered[(y * w + x) as usize] += 1;
                    }
                }
            }
            assert!(covered.iter().all(|&c| c == 1), "{w}x{h} by {side:?}");
        }
        assert_eq!(
            tiles(Tile::whole(4096, 4096), None, DEFAULT_TILE_PIXELS, 1).len(),
            4
        );
        assert_eq!(
            tiles(Tile::whole(1920, 1080), None, DEFAULT_TILE_PIXELS, 1).len(),
            1
        );
    }

    #[test]
    fn a_window_is_tiled_from_its_corner_and_stays_inside() {
        let window = Tile {
            x: 5,
            y: 7,
            width: 10,
            height: 6,
        };
        let t = tiles(window, Some(4), 1 << 20, 1);
        assert_eq!(t.len(), 6);
        assert_eq!((t[0].x, t[0].y), (5, 7));
        assert_eq!((t[2].x, t[2].width, t[5].y, t[5].height), (13, 2, 11, 2));
        assert_eq!(t.iter().map(Tile::pixels).sum::<u32>(), 60);
    }

    #[test]
    fn shared_windows_give_each_device_several_tiles() {
        let hd = Tile::whole(1920, 1080);
        for devices in [2, 3, 4] {
            let n = tiles(hd, None, DEFAULT_TILE_PIXELS, devices).len() as u32;
            assert!(
                n >= TILES_PER_DEVICE * devices,
                "{devices} devices: {n} tiles"
            );
        }
        // Small images stop at the smallest shared side.
        assert_eq!(
            tiles(Tile::whole(64, 64), None, DEFAULT_TILE_PIXELS, 4).len(),
            1
        );
        // An explicit side wins.
        assert_eq!(tiles(hd, Some(1920), DEFAULT_TILE_PIXELS, 4).len(), 1);
    }

    #[test]
    fn bands_cover_the_image_exactly_once_and_differ_by_at_most_a_row() {
        for (w, h, n) in [
            (7, 5, 5),
            (16, 16, 3),
            (1, 9, 1),
            (640, 480, 7),
            (3, 1000, 999),
        ] {
            let bands: Vec<Tile> = (0..n).map(|i| band(w, h, i, n).unwrap()).collect();
            assert_eq!(bands[0].y, 0);
            for pair in bands.windows(2) {
                assert_eq!(pair[0].y + pair[0].height, pair[1].y, "{w}x{h} in {n}");
            }
            let last = bands[n as usize - 1];
            assert_eq!(last.y + last.height, h);
            let heights: Vec<u32> = bands.iter().map(|b| b.height).collect();
            let (lo, hi) = (heights.iter().min().unwrap(), heights.iter().max().unwrap());
            assert!(*lo >= 1 && hi - lo <= 1, "{w}x{h} in {n}: {heights:?}");
            assert!(bands.iter().all(|b| b.x == 0 && b.width == w));
        }
        assert_eq!(band(10, 4, 4, 4), None);
        assert_eq!(band(10, 4, 0, 5), None);
        assert_eq!(band(10, 4, 0, 0), None);
    }

    #[test]
    fn the_apron_reaches_every_sample_within_the_radius() {
        let apron_of = |filter, radius| {
            apron(&Sampling {
                filter,
                filter_radius: radius,
                ..Sampling::default()
            })
        };
        assert_eq!(apron_of(Filter::Box, None), 0);
        assert_eq!(apron_of(Filter::Tent, None), 1);
        assert_eq!(apron_of(Filter::Gaussian, None), 1);
        assert_eq!(apron_of(Filter::Mitchell, None), 2);
        assert_eq!(apron_of(Filter::Box, Some(0.6)), 1);
        assert_eq!(apron_of(Filter::Tent, Some(2.5)), 2);
    }
}
