//! The image in tiles: each tile is traced pass by pass into a sample film of its own, with a
//! margin as wide as the filter reaches, so that every pixel sees exactly the samples it would in
//! one tile and any split gives the same bits.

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

/// Tiles covering a `width`×`height` image exactly once, row by row: squares of side
/// `tile_size` (the last row and column are cut to the image), or when `tile_size` is `None`
/// the whole image if it holds at most `max_pixels` pixels, else the largest squares that do.
pub fn tiles(width: u32, height: u32, tile_size: Option<u32>, max_pixels: u64) -> Vec<Tile> {
    let side = match tile_size {
        Some(side) => side.max(1),
        None if width as u64 * height as u64 <= max_pixels => {
            return vec![Tile {
                x: 0,
                y: 0,
                width,
                height,
            }]
        }
        None => ((max_pixels as f64).sqrt() as u32).max(1),
    };
    let mut out = Vec::new();
    for y in (0..height).step_by(side as usize) {
        for x in (0..width).step_by(side as usize) {
            out.push(Tile {
                x,
                y,
                width: side.min(width - x),
                height: side.min(height - y),
            });
        }
    }
    out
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
            for t in tiles(w, h, side, 1 << 20) {
                for y in t.y..t.y + t.height {
                    for x in t.x..t.x + t.width {
                        covered[(y * w + x) as usize] += 1;
                    }
                }
            }
            assert!(covered.iter().all(|&c| c == 1), "{w}x{h} by {side:?}");
        }
        assert_eq!(tiles(4096, 4096, None, DEFAULT_TILE_PIXELS).len(), 4);
        assert_eq!(tiles(1920, 1080, None, DEFAULT_TILE_PIXELS).len(), 1);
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
