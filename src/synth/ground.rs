//! The ground of synthetic frames: a solid color (the thesis's first set) or a procedural
//! texture (its second set: planks, tiles, concrete-like noise), as a color function of the
//! plane point. Everything is a pure function of the point and the parameters drawn from the
//! scene's RNG, so frames are reproducible.

use glam::DVec2;
use serde::Serialize;

use crate::base::SplitMix64;

/// One ground.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Ground {
    /// One color everywhere.
    Solid { color: [f64; 3] },
    /// Wooden planks `plank_width` wide, running at `angle_deg` from +x, with grain and joints.
    Wood { color: [f64; 3], plank_width: f64, angle_deg: f64, seed: u64 },
    /// Square tiles of side `tile` at `angle_deg`, grout lines between them.
    Tiles { color: [f64; 3], grout: [f64; 3], tile: f64, angle_deg: f64, seed: u64 },
    /// Concrete- or carpet-like value noise of feature size `scale` and relative `contrast`.
    Noise { color: [f64; 3], scale: f64, contrast: f64, seed: u64 },
}

impl Ground {
    /// A ground drawn from `rng`: solid for `texture` `None`, else texture number `texture`
    /// modulo 3 (wood, tiles, noise).
    pub fn random(texture: Option<usize>, rng: &mut SplitMix64) -> Ground {
        let color = muted_color(rng);
        let Some(texture) = texture else {
            return Ground::Solid { color };
        };
        let seed = rng.next_u64();
        match texture % 3 {
            0 => Ground::Wood {
                color: [rng.range(0.45, 0.7), rng.range(0.32, 0.5), rng.range(0.2, 0.32)],
                plank_width: rng.range(0.25, 0.6),
                angle_deg: rng.range(0.0, 180.0),
                seed,
            },
            1 => {
                let g = rng.range(0.2, 0.85);
                Ground::Tiles {
                    color,
                    grout: [g, g, g * 0.95],
                    tile: rng.range(0.5, 1.5),
                    angle_deg: rng.range(0.0, 90.0),
                    seed,
                }
            }
            _ => Ground::Noise { color, scale: rng.range(0.05, 0.4), contrast: rng.range(0.25, 0.6), seed },
        }
    }

    /// The texture's name (for set.json and the scene file's comments).
    pub fn name(&self) -> &'static str {
        match self {
            Ground::Solid { .. } => "solid",
            Ground::Wood { .. } => "wood",
            Ground::Tiles { .. } => "tiles",
            Ground::Noise { .. } => "noise",
        }
    }

    /// Whether the ground is textured (anything but solid).
    pub fn is_textured(&self) -> bool {
        !matches!(self, Ground::Solid { .. })
    }

    /// The color at plane point `q`.
    pub fn color(&self, q: DVec2) -> [f64; 3] {
        match *self {
            Ground::Solid { color } => color,
            Ground::Wood { color, plank_width, angle_deg, seed } => {
                let (u, v) = rotate(q, angle_deg);
                let plank = (v / plank_width).floor();
                // Planks are 4 to 8 widths long, their ends staggered per plank.
                let length = plank_width * (4.0 + 4.0 * hash01(plank as i64, 7, seed));
                let along = u / length + hash01(plank as i64, 11, seed);
                let piece = along.floor();
                let tint = 0.85 + 0.3 * hash01(plank as i64, piece as i64, seed);
                let grain = 0.06 * ((u * 23.0 + 4.0 * fbm(DVec2::new(u * 1.5, v * 12.0), seed, 3)).sin());
                let fv = frac(v / plank_width);
                let fu = frac(along);
                let joint = !(0.02..=0.98).contains(&fv) || !(0.004..=0.996).contains(&fu);
                let f = if joint { 0.55 } else { tint + grain };
                color.map(|c| c * f)
            }
            Ground::Tiles { color, grout, tile, angle_deg, seed } => {
                let (u, v) = rotate(q, angle_deg);
                let (iu, iv) = ((u / tile).floor(), (v / tile).floor());
                let (fu, fv) = (frac(u / tile), frac(v / tile));
                let line = 0.035;
                if fu < line || fu > 1.0 - line || fv < line || fv > 1.0 - line {
                    return grout;
                }
                let tint = 0.9 + 0.2 * hash01(iu as i64, iv as i64, seed);
                let speckle = 0.06 * (fbm(q / (tile * 0.15), seed ^ 0x5eed, 2) - 0.5);
                color.map(|c| c * (tint + speckle))
            }
            Ground::Noise { color, scale, contrast, seed } => {
                let n = fbm(q / scale, seed, 4);
                color.map(|c| c * (1.0 - contrast / 2.0 + contrast * n))
            }
        }
    }
}

/// A muted, mid-to-light color like a floor or a table: hue anywhere, low saturation.
fn muted_color(rng: &mut SplitMix64) -> [f64; 3] {
    let hue = rng.range(0.0, 6.0);
    let sat = rng.range(0.05, 0.45);
    let val = rng.range(0.45, 0.88);
    let c = val * sat;
    let x = c * (1.0 - ((hue % 2.0) - 1.0).abs());
    let (r, g, b) = match hue as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = val - c;
    [r + m, g + m, b + m]
}

/// The fractional part in [0, 1), also for negative numbers.
fn frac(x: f64) -> f64 {
    x - x.floor()
}

/// `q` in a frame turned by `angle_deg`: (along, across).
fn rotate(q: DVec2, angle_deg: f64) -> (f64, f64) {
    let (s, c) = angle_deg.to_radians().sin_cos();
    (c * q.x + s * q.y, -s * q.x + c * q.y)
}

/// A hash of a lattice point to [0, 1).
fn hash01(x: i64, y: i64, seed: u64) -> f64 {
    let mut h = SplitMix64::new(
        seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    );
    h.unit()
}

/// Value noise in [0, 1]: a hashed lattice, smoothly interpolated.
fn value_noise(p: DVec2, seed: u64) -> f64 {
    let (x0, y0) = (p.x.floor(), p.y.floor());
    let (fx, fy) = (p.x - x0, p.y - y0);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (ix, iy) = (x0 as i64, y0 as i64);
    let a = hash01(ix, iy, seed);
    let b = hash01(ix + 1, iy, seed);
    let c = hash01(ix, iy + 1, seed);
    let d = hash01(ix + 1, iy + 1, seed);
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

/// Fractal sum of `octaves` value noises, normalized to [0, 1].
fn fbm(p: DVec2, seed: u64, octaves: u32) -> f64 {
    let (mut sum, mut amp, mut norm, mut freq) = (0.0, 1.0, 0.0, 1.0);
    for o in 0..octaves {
        sum += amp * value_noise(p * freq, seed.wrapping_add(o as u64 * 0x1234_5678_9ABC));
        norm += amp;
        amp *= 0.5;
        freq *= 2.03;
    }
    sum / norm
}
