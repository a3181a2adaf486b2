//! Where the object is in the mask: the physics that decides which mask components can be its
//! shadow.
//!
//! The cast shadow of an object resting on the plane is one connected region on the plane that
//! touches the object's footprint; in the image, the object's own picture may hide part of it,
//! and may cut what is left into pieces, but every piece borders the object's picture or its
//! footprint. So a mask component that neither touches nor comes within a few pixels of the
//! object's image or footprint cannot be the object's shadow: specks, salt, stray lines, a far
//! blob, another object's shadow. A piece of the shadow on the far side of the object (the
//! object's image cut it off) borders the object's image too, so it survives the same test.
//!
//! A shadow falling on the marker's black square is invisible to any estimator (black in shadow
//! is still black), so the shadow of an object standing on a marker often shows as a piece
//! beyond the marker's border, cut off from the object by it. The marker's image therefore
//! joins the object's image and footprint as a "bridge" for the test: a component within reach
//! of the marker's image is near too. (The reach and the speck size still come from the
//! object alone.)
//!
//! The "few pixels" (`reach_px`) absorb a pose a little off, an object slightly smaller than
//! declared, and an estimator's eroded contact line; they grow with the object's image size,
//! because such errors are proportional to it.

/// The reach is this fraction of the object's image size (the larger side of the bounding box
/// of its image and footprint, in mask pixels)...
pub const REACH_FRACTION: f64 = 0.05;
/// ...and never less than this many pixels.
pub const REACH_MIN_PX: u32 = 3;
/// A component smaller than this fraction of the object's image area is a speck...
pub const SPECK_FRACTION: f64 = 0.01;
/// ...or smaller than this many pixels, whatever the object's size.
pub const SPECK_MIN_PX: usize = 4;

/// The object's image and footprint in the mask's pixels, and the band around them within which
/// a mask component counts as touching.
#[derive(Debug, Clone)]
pub struct ObjectRegion {
    pub width: u32,
    pub height: u32,
    /// The object's own image ∪ the image of its footprint on the plane, row-major.
    pub pixels: Vec<bool>,
    /// `pixels` grown by `reach_px` (chessboard distance), row-major.
    near: Vec<bool>,
    /// Pixels in `pixels`.
    pub area: usize,
    /// The larger side of `pixels`' bounding box (0 when empty).
    pub size_px: u32,
    /// How far from the object a component may lie and still count as touching it.
    pub reach_px: u32,
    /// Components under this many pixels are specks (see `SPECK_FRACTION`).
    pub speck_px: usize,
}

impl ObjectRegion {
    /// From the object's own image and its footprint's image (both row-major, `width × height`).
    pub fn new(width: u32, height: u32, object_image: &[bool], footprint: &[bool]) -> ObjectRegion {
        Self::with_bridge(width, height, object_image, footprint, &[])
    }

    /// As `new`, with `bridge` (row-major, or empty for none): surfaces where a shadow may be
    /// invisible next to the object, i.e. the marker's image. Components within reach of it
    /// count as near.
    pub fn with_bridge(
        width: u32,
        height: u32,
        object_image: &[bool],
        footprint: &[bool],
        bridge: &[bool],
    ) -> ObjectRegion {
        let (w, h) = (width as usize, height as usize);
        let pixels: Vec<bool> = object_image.iter().zip(footprint).map(|(&a, &b)| a || b).collect();
        let area = pixels.iter().filter(|&&p| p).count();
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0usize, 0usize);
        for (i, _) in pixels.iter().enumerate().filter(|(_, &p)| p) {
            let (x, y) = (i % w, i / w);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
        let size_px = if area == 0 { 0 } else { (x1 - x0 + 1).max(y1 - y0 + 1) as u32 };
        let reach_px = ((size_px as f64 * REACH_FRACTION).round() as u32).max(REACH_MIN_PX);
        let speck_px = ((area as f64 * SPECK_FRACTION).ceil() as usize).max(SPECK_MIN_PX);
        let near = if bridge.len() == pixels.len() {
            let joined: Vec<bool> = pixels.iter().zip(bridge).map(|(&a, &b)| a || b).collect();
            dilate(&joined, w, h, reach_px as usize)
        } else {
            dilate(&pixels, w, h, reach_px as usize)
        };
        ObjectRegion { width, height, pixels, near, area, size_px, reach_px, speck_px }
    }

    /// True when the object shows nowhere in the mask (the rule cannot apply).
    pub fn is_empty(&self) -> bool {
        self.area == 0
    }

    /// Whether pixel `i` (row-major) lies within `reach_px` of the object's image or footprint.
    pub fn is_near(&self, i: usize) -> bool {
        self.near.get(i).copied().unwrap_or(false)
    }

    /// The rule in words, with this scene's numbers, for the result file and the summary.
    pub fn rule(&self) -> String {
        format!(
            "components within {} px of the object's image, its footprint or the marker (max({REACH_MIN_PX}, {:.0} % of its \
             {} px size)); specks under {} px ({:.0} % of its {} px area, at least {SPECK_MIN_PX}) dropped when \
             a larger component is near",
            self.reach_px,
            REACH_FRACTION * 100.0,
            self.size_px,
            self.speck_px,
            SPECK_FRACTION * 100.0,
            self.area
        )
    }
}

/// `pixels` grown by `r` pixels in chessboard distance: a (2r + 1)-square max filter, done as
/// a row pass and a column pass over running counts, so the cost does not grow with `r`.
pub fn dilate(pixels: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    // Along the rows: a prefix count per row says whether a set pixel lies within r.
    let mut rows = vec![false; pixels.len()];
    let mut prefix = vec![0u32; w + 1];
    for (src, out) in pixels.chunks(w).zip(rows.chunks_mut(w)) {
        for k in 0..w {
            prefix[k + 1] = prefix[k] + src[k] as u32;
        }
        for (k, o) in out.iter_mut().enumerate() {
            *o = prefix[(k + r + 1).min(w)] > prefix[k.saturating_sub(r)];
        }
    }
    // Along the columns, a row at a time (memory in order): a running count per column of the
    // set pixels in rows y − r ..= y + r.
    let mut out = vec![false; pixels.len()];
    let mut count = vec![0u32; w];
    let row = |y: usize| &rows[y * w..(y + 1) * w];
    for y in 0..r.min(h) {
        for (c, &v) in count.iter_mut().zip(row(y)) {
            *c += v as u32;
        }
    }
    for y in 0..h {
        if y + r < h {
            for (c, &v) in count.iter_mut().zip(row(y + r)) {
                *c += v as u32;
            }
        }
        if y > r {
            for (c, &v) in count.iter_mut().zip(row(y - r - 1)) {
                *c -= v as u32;
            }
        }
        for (o, &c) in out[y * w..(y + 1) * w].iter_mut().zip(&count) {
            *o = c > 0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilation_reaches_exactly_r_pixels_in_chessboard_distance() {
        let (w, h) = (21, 15);
        let mut p = vec![false; w * h];
        p[7 * w + 10] = true;
        let d = dilate(&p, w, h, 3);
        for y in 0..h {
            for x in 0..w {
                let inside = (x as i64 - 10).abs() <= 3 && (y as i64 - 7).abs() <= 3;
                assert_eq!(d[y * w + x], inside, "pixel ({x}, {y})");
            }
        }
    }

    #[test]
    fn dilation_matches_the_definition_at_the_borders_and_for_any_radius() {
        let (w, h) = (11usize, 7usize);
        let mut state = 12345u64;
        let pixels: Vec<bool> = (0..w * h)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (state >> 33) % 9 == 0
            })
            .collect();
        for r in [0, 1, 2, 5, 20] {
            let d = dilate(&pixels, w, h, r);
            for y in 0..h {
                for x in 0..w {
                    let near = (0..h)
                        .any(|yy| (0..w).any(|xx| pixels[yy * w + xx] && xx.abs_diff(x) <= r && yy.abs_diff(y) <= r));
                    assert_eq!(d[y * w + x], near, "r {r}, pixel ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn reach_and_speck_size_scale_with_the_object() {
        let (w, h) = (400u32, 300u32);
        let square = |side: usize| -> Vec<bool> {
            let w = w as usize;
            (0..w * h as usize)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    (50..50 + side).contains(&x) && (20..20 + side).contains(&y)
                })
                .collect()
        };
        let none = vec![false; (w * h) as usize];
        let small = ObjectRegion::new(w, h, &square(20), &none);
        let large = ObjectRegion::new(w, h, &square(200), &none);
        assert_eq!((small.size_px, small.reach_px, small.speck_px), (20, REACH_MIN_PX, SPECK_MIN_PX));
        assert_eq!((large.size_px, large.reach_px, large.speck_px), (200, 10, 400));
        assert!(large.is_near(10 * w as usize + 45) && !large.is_near(10 * w as usize + 39));
        assert!(ObjectRegion::new(w, h, &none, &none).is_empty());
    }
}
