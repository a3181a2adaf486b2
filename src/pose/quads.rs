//! Quad candidates: the dark squares with a light surround (or the reverse) in a gray frame,
//! the first stage of every marker umbra reads (AprilTags are decoded from these quads by
//! [`super::decode`], ARToolKit patterns matched by [`super::pattern`]).
//!
//! 1. The threshold ([`LocalRange`]): AprilTag 3's local threshold (Wang & Olson 2016): the
//!    frame cut into 4 × 4-pixel tiles, each tile's darkest and brightest value taken over its
//!    3 × 3 tiles, a pixel dark below `split` of that range, and no decision in tiles whose
//!    range is under 10 gray levels ([`MIN_CONTRAST`]). The ranges are computed once per
//!    frame; each split only compares.
//! 2. The outlines ([`trace_outlines`]): every boundary between dark and not-dark pixels,
//!    followed along the pixel edges ("cracks") from a raster scan, each edge once (border
//!    following as in Suzuki & Abe 1985, on cracks rather than pixels). A dark region's outer
//!    boundary comes out clockwise on the screen, a light hole's counter-clockwise, which gives
//!    each outline its polarity, and its points (the cracks' midpoints) come in order, so no
//!    ordering by angle is needed. Dark regions are 4-connected: two tags touching at a corner
//!    stay apart.
//! 3. The outline's running sums for line fits, each crack weighted by the contrast across it
//!    (an edge the threshold drew through flat gray counts for little), in f64 and relative to
//!    the centroid.
//! 4. The corners: the outline's extreme points as first guesses (each a vertex of a convex
//!    quadrilateral), then a local search that moves each corner to where its two sides fit
//!    their lines best ([`corner_indices`]).
//! 5. The sides: a total-least-squares line fitted to each side's points, the ends next to the
//!    corners left out; the corners are the lines' intersections, good to a small fraction of a
//!    pixel (`tests` below).
//! 6. Acceptance: straight sides, the fitted corners near the outline's, a least area, no corner
//!    within 10° of flat or of a spike, turning clockwise.
//!
//! Why umbra finds the quads itself: kornia-apriltag 0.2's quad fit keeps its running sums in
//! f32 and in 1280 × 960 and larger frames found almost no tag of 80 px and more; its
//! components and boundary clusters (a union-find over every pixel, hash maps of boundary
//! points) took 7 ms of a 640 × 480 frame, where the crack outlines take a fraction of that.

use glam::DVec2;

/// One quad: four corners clockwise in the image (y down), the first one the corner the quad
/// fit put first; `reversed` when it is light inside and dark outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadCandidate {
    pub corners: [DVec2; 4],
    pub reversed: bool,
}

/// Which quads to look for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadSearch {
    /// The smallest marker's side, in cells of its code (a quad of less area than its square in
    /// pixels² is dropped: no cell would be a pixel wide).
    pub min_width_cells: usize,
    /// Dark inside, light around (black-bordered tags, ARToolKit patterns).
    pub normal: bool,
    /// Light inside, dark around (tag families with a reversed border).
    pub reversed: bool,
}

/// The side of a tile of the local threshold, pixels.
const TILE: usize = 4;
/// Tiles whose darkest and brightest values (over 3 × 3 tiles) are closer than this make no
/// decision. AprilTag publishes 5 (`min_white_black_diff`); umbra takes 10, from what a read
/// needs: a tag is kept only when its cells clear the threshold by 15 levels
/// (`detect::MIN_DECISION_MARGIN`), and the read's sharpening at most doubles a contrast, so an
/// edge of under 10 levels (over 12 pixels) can hold no tag umbra keeps, while it is what a
/// smooth texture or a gradient is made of: between 5 and 10 a textured floor at 1280 × 960
/// gives twice the outlines to follow (`umbra bench --markers`, the same tags found).
const MIN_CONTRAST: u8 = 10;
/// The largest mean squared distance of a side's points from its line (pixels²; AprilTag's
/// published `max_line_fit_mse`).
const MAX_LINE_MSE: f64 = 10.0;
/// Corners within 10° of flat or of a spike are refused (AprilTag's published critical angle).
const MAX_CORNER_COS: f64 = 0.984_807_753_012_208; // cos 10°

/// Each tile's darkest and brightest value over its 3 × 3 neighbourhood of tiles.
pub struct LocalRange<'a> {
    gray: &'a image::GrayImage,
    tiles_x: usize,
    tiles_y: usize,
    /// (min, max) per tile, row by row.
    range: Vec<(u8, u8)>,
}

impl<'a> LocalRange<'a> {
    pub fn new(gray: &'a image::GrayImage) -> LocalRange<'a> {
        let (w, h) = (gray.width() as usize, gray.height() as usize);
        let (tiles_x, tiles_y) = (w.div_ceil(TILE).max(1), h.div_ceil(TILE).max(1));
        let pixels = gray.as_raw();
        // Each tile's own extremes: a row of tiles at a time, its rows' element-wise extremes
        // first (which the compiler vectorises), then each group of TILE columns.
        let mut own = vec![(u8::MAX, u8::MIN); tiles_x * tiles_y];
        let (mut lo, mut hi) = (vec![0u8; w], vec![0u8; w]);
        for ty in 0..tiles_y {
            let rows = ty * TILE..((ty + 1) * TILE).min(h);
            for (i, y) in rows.enumerate() {
                let row = &pixels[y * w..(y + 1) * w];
                if i == 0 {
                    lo.copy_from_slice(row);
                    hi.copy_from_slice(row);
                } else {
                    for ((l, u), &v) in lo.iter_mut().zip(hi.iter_mut()).zip(row) {
                        *l = (*l).min(v);
                        *u = (*u).max(v);
                    }
                }
            }
            // Whole tiles four columns at a time (no bounds to check), then a last partial one.
            let tiles = &mut own[ty * tiles_x..(ty + 1) * tiles_x];
            let whole = w / TILE;
            for (tile, (l, u)) in tiles.iter_mut().zip(lo.chunks_exact(TILE).zip(hi.chunks_exact(TILE))) {
                *tile = (l.iter().copied().fold(u8::MAX, u8::min), u.iter().copied().fold(u8::MIN, u8::max));
            }
            if whole < tiles_x {
                let cols = whole * TILE..w;
                tiles[whole] = (
                    lo[cols.clone()].iter().copied().fold(u8::MAX, u8::min),
                    hi[cols].iter().copied().fold(u8::MIN, u8::max),
                );
            }
        }
        // Then over each tile's 3 × 3 neighbourhood, as a row pass and a column pass (six
        // comparisons a tile instead of nine).
        let across: Vec<(u8, u8)> = own
            .chunks_exact(tiles_x)
            .flat_map(|row| {
                (0..tiles_x).map(move |tx| {
                    let near = &row[tx.saturating_sub(1)..(tx + 2).min(tiles_x)];
                    near.iter().fold((u8::MAX, u8::MIN), |r, o| (r.0.min(o.0), r.1.max(o.1)))
                })
            })
            .collect();
        let mut range = vec![(u8::MAX, u8::MIN); tiles_x * tiles_y];
        for ty in 0..tiles_y {
            let out = &mut range[ty * tiles_x..(ty + 1) * tiles_x];
            for ny in ty.saturating_sub(1)..(ty + 2).min(tiles_y) {
                for (r, o) in out.iter_mut().zip(&across[ny * tiles_x..(ny + 1) * tiles_x]) {
                    *r = (r.0.min(o.0), r.1.max(o.1));
                }
            }
        }
        LocalRange { gray, tiles_x, tiles_y, range }
    }

    /// The frame's pixels classified at `split` of each tile's range: [`DARK`] or [`LIGHT`]
    /// (pixels of tiles too flat to decide are never dark), row by row, with a border of one
    /// light pixel all round (so that the outlines' walk needs no bounds checks):
    /// `(w + 2) × (h + 2)` values.
    fn classes(&self, split: f32) -> Vec<u8> {
        let (w, h) = (self.gray.width() as usize, self.gray.height() as usize);
        // Each tile's threshold as a whole gray level: v < lo + split (hi − lo) exactly when
        // v < its ceiling; 0 (nothing below it) for tiles too flat to decide.
        let thresholds: Vec<u8> = self
            .range
            .iter()
            .map(|&(lo, hi)| {
                if hi >= lo && hi - lo >= MIN_CONTRAST {
                    (f32::from(lo) + split * f32::from(hi - lo)).ceil().min(255.0) as u8
                } else {
                    0
                }
            })
            .collect();
        let pixels = self.gray.as_raw();
        let stride = w + 2;
        let mut out = vec![LIGHT; stride * (h + 2)];
        // A row of each pixel's threshold, made once per row of tiles, so that the comparison
        // runs over whole rows (which the compiler vectorises).
        let mut row_thresholds = vec![0u8; w];
        for y in 0..h {
            if y % TILE == 0 {
                let tiles = &thresholds[(y / TILE).min(self.tiles_y - 1) * self.tiles_x..][..self.tiles_x];
                for (x, t) in row_thresholds.iter_mut().enumerate() {
                    *t = tiles[x / TILE];
                }
            }
            let src = &pixels[y * w..(y + 1) * w];
            let dst = &mut out[(y + 1) * stride + 1..(y + 1) * stride + 1 + w];
            for ((c, v), t) in dst.iter_mut().zip(src).zip(&row_thresholds) {
                *c = u8::from(*v >= *t);
            }
        }
        out
    }

    /// The quads of the frame thresholded at `split` (AprilTag's own threshold is the middle,
    /// 0.5). Corners are in umbra's pixel convention (pixel centres at i + 0.5). The quads'
    /// edges are not moved onto the gray edges here: umbra refines the corners of the decoded
    /// markers on their edges (`refine`), which costs nothing for the many quads that decode to
    /// nothing.
    pub fn quads(&self, split: f32, search: &QuadSearch) -> Vec<QuadCandidate> {
        let classes = self.classes(split);
        let (w, h) = (self.gray.width() as usize, self.gray.height() as usize);
        let min_side = search.min_width_cells.max(3);
        // An outline shorter than the smallest square's perimeter, or longer than the frame's
        // (a dark region as large as the frame), cannot be a marker.
        let (shortest, longest) = (4 * min_side, 4 * (w + h));
        let band = |rows: std::ops::Range<usize>| {
            let mut quads = Vec::new();
            trace_outlines(&classes, w, h, rows, |cracks, light_inside| {
                if cracks.len() < shortest || cracks.len() > longest {
                    return;
                }
                if (light_inside && !search.reversed) || (!light_inside && !search.normal) {
                    return;
                }
                let (lo, hi) = cracks.iter().fold(((i32::MAX, i32::MAX), (i32::MIN, i32::MIN)), |(lo, hi), c| {
                    ((lo.0.min(c.x), lo.1.min(c.y)), (hi.0.max(c.x), hi.1.max(c.y)))
                });
                // Along a convex outline the cracks add up to its box's perimeter; a ragged or
                // concave one (most of a textured frame's) is longer. Half as much again allows
                // for a threshold's wobble along a real edge in a noisy photo.
                if cracks.len() as f64 > 1.5 * 2.0 * f64::from(hi.0 - lo.0 + hi.1 - lo.1) {
                    return;
                }
                let outline = Outline::of_cracks(self.gray, cracks, light_inside);
                if let Some(corners) = fit_quad(&outline, min_side) {
                    quads.push(QuadCandidate { corners, reversed: light_inside });
                }
            });
            quads
        };
        // The upper and the lower half of the frame are followed in parallel (each outline by
        // the half its top row is in), the upper half's quads first.
        if h < 64 {
            return band(0..h);
        }
        let (mut upper, lower) = rayon::join(|| band(0..h / 2), || band(h / 2..h));
        upper.extend(lower);
        upper
    }
}

/// A pixel below its tile's threshold.
const DARK: u8 = 0;
/// A pixel at or above its tile's threshold, or in a tile too flat to decide.
const LIGHT: u8 = 1;

/// One crack of an outline: where it starts (a pixel corner: pixel (i, j) spans
/// [i, i + 1] × [j, j + 1]) and its direction, east, south, west or north (y down). The dark
/// pixel lies on its right.
#[derive(Debug, Clone, Copy)]
struct Crack {
    x: i32,
    y: i32,
    dir: u8,
}

/// The turn at a vertex, in quarter turns to the right, by whether the pixel ahead on the right
/// and the one ahead on the left are dark: right dark and left not, straight on (0); right
/// not dark, a right turn (1); both dark, a left turn (3).
const TURN: [[u8; 2]; 2] = [[1, 1], [0, 3]];

/// Unit steps east, south, west, north (y down).
const STEP: [(i32, i32); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];

impl Crack {
    /// The crack's midpoint, umbra's pixel convention.
    fn mid(&self) -> DVec2 {
        let (sx, sy) = STEP[self.dir as usize];
        DVec2::new(f64::from(self.x) + 0.5 * f64::from(sx), f64::from(self.y) + 0.5 * f64::from(sy))
    }
}

/// The pixels of a row where a dark run begins (dark, with a pixel that is not dark on its
/// left): `row` holds the row's pixels after one pixel on their left, and the positions are of
/// the pixels (0 is `row[1]`). Eight pixels are tested at a time: the outlines begin at few
/// places of a row, and a pixel-by-pixel test mispredicted its branch at every run, most of
/// the whole trace's time.
fn outline_starts(row: &[u8]) -> impl Iterator<Item = usize> + '_ {
    const LOW: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    const HIGH: u64 = 0x8080_8080_8080_8080;
    // The high bit of each byte that is not 0 (DARK is 0).
    let not_dark = |v: u64| (((v & LOW) + LOW) | v) & HIGH;
    let n = row.len() - 1;
    (0..n.div_ceil(8)).flat_map(move |block| {
        let x0 = block * 8;
        let word = |offset: usize| match row.get(offset..offset + 8) {
            Some(bytes) => u64::from_le_bytes(bytes.try_into().unwrap_or([LIGHT; 8])),
            // The row's last pixels, padded with light ones.
            None => {
                let mut bytes = [LIGHT; 8];
                bytes[..row.len() - offset].copy_from_slice(&row[offset..]);
                u64::from_le_bytes(bytes)
            }
        };
        // Byte i: pixel x0 + i dark, and the one on its left not.
        let mut starts = !not_dark(word(x0 + 1)) & not_dark(word(x0)) & HIGH;
        std::iter::from_fn(move || {
            (starts != 0).then(|| {
                let i = starts.trailing_zeros() as usize / 8;
                starts &= starts - 1;
                x0 + i
            })
        })
        .filter(move |&x| x < n)
    })
}

/// Follows every boundary of the dark regions of `classes` (`w × h` inside a border of one
/// light pixel, as [`LocalRange::classes`] makes it) along the pixel edges, and hands
/// each closed outline to `found`: its cracks in order, walking with the dark side on the
/// right (clockwise on the screen around a dark region), and whether it bounds a light hole
/// (counter-clockwise) rather than a dark region. Only the outlines whose top row lies in
/// `rows` are handed on, so that bands of rows can be followed apart (an outline that reaches
/// up out of the band is followed to its end, as it must be marked, and dropped: the band
/// above has it).
fn trace_outlines(
    classes: &[u8],
    w: usize,
    h: usize,
    rows: std::ops::Range<usize>,
    mut found: impl FnMut(&[Crack], bool),
) {
    let stride = (w + 2) as isize;
    // A vertex (pixel corner) is walked by the index of the pixel south-east of it; the other
    // three pixels around it are at fixed offsets, so the walk needs no multiplication.
    let (se, sw, ne, nw) = (0isize, -1isize, -stride, -stride - 1);
    // Per direction (east, south, west, north): the index step to the next vertex, and the
    // pixels ahead of it to the left and to the right of the way on.
    let step = [1, stride, -1, -stride];
    let ahead = [(ne, se), (se, sw), (sw, nw), (nw, ne)];
    let dark = |i: isize| classes[i as usize] == DARK;
    // The left edges of dark pixels already followed (every outline goes up some left edge).
    let mut followed = vec![false; classes.len()];
    let mut cracks: Vec<Crack> = Vec::new();
    debug_assert!(rows.end <= h);
    for y in rows.clone() {
        let row = (y + 1) * (w + 2) + 1;
        for x in outline_starts(&classes[row - 1..row + w]) {
            let k = row + x;
            if followed[k] {
                continue;
            }
            // Start up the pixel's left edge, from its lower-left corner.
            cracks.clear();
            let start = (k as isize + stride, 3usize);
            let (mut v, mut d) = start;
            let (mut cx, mut cy) = (x as i32, y as i32 + 1);
            // Right turns less left turns: +4 around a dark region, −4 around a light hole.
            let mut turns = 0i32;
            // The outline's top row of pixels (a crack's vertex row, less one going north).
            let mut top = y as i32;
            loop {
                if d == 3 {
                    followed[(v + ne) as usize] = true;
                    top = top.min(cy - 1);
                }
                cracks.push(Crack { x: cx, y: cy, dir: d as u8 });
                v += step[d];
                let (sx, sy) = STEP[d];
                (cx, cy) = (cx + sx, cy + sy);
                // The next direction from the two pixels ahead, without a branch (the turns of a
                // ragged outline defeat any prediction): the dark region ends ahead to the right,
                // so turn right (also where only a diagonal neighbour is dark: dark regions are
                // 4-connected); dark on both sides ahead, turn left; else straight on.
                let (left, right) = ahead[d];
                let turn = TURN[usize::from(dark(v + right))][usize::from(dark(v + left))];
                d = (d + turn as usize) % 4;
                turns += i32::from(turn == 1) - i32::from(turn == 3);
                if (v, d) == start {
                    break;
                }
            }
            if top >= rows.start as i32 {
                found(&cracks, turns < 0);
            }
        }
    }
}

/// Weighted sums of an outline's points up to each point (Σ w, Σ wx, Σ wy, Σ wx², Σ wxy, Σ wy²),
/// so that a line can be fitted to any run of points in constant time. The coordinates are taken
/// relative to the outline's centroid and kept in f64: a run's sums are differences of two
/// prefix sums, and in f32 those differences lose the line's error to rounding once coordinates
/// reach a few hundred pixels (kornia 0.2's fit lost nearly every tag of 80 px and more in
/// 1280 × 960 frames that way).
#[derive(Clone, Copy, Default)]
struct Moments {
    w: f64,
    x: f64,
    y: f64,
    xx: f64,
    xy: f64,
    yy: f64,
}

impl Moments {
    fn of(p: DVec2, w: f64) -> Moments {
        Moments { w, x: w * p.x, y: w * p.y, xx: w * p.x * p.x, xy: w * p.x * p.y, yy: w * p.y * p.y }
    }

    fn add(self, o: Moments) -> Moments {
        Moments {
            w: self.w + o.w,
            x: self.x + o.x,
            y: self.y + o.y,
            xx: self.xx + o.xx,
            xy: self.xy + o.xy,
            yy: self.yy + o.yy,
        }
    }

    fn sub(self, o: Moments) -> Moments {
        Moments {
            w: self.w - o.w,
            x: self.x - o.x,
            y: self.y - o.y,
            xx: self.xx - o.xx,
            xy: self.xy - o.xy,
            yy: self.yy - o.yy,
        }
    }
}

/// A line fitted to a run of outline points by total least squares: through the run's weighted
/// mean, along the principal axis of its scatter.
#[derive(Debug, Clone, Copy)]
struct LineFit {
    point: DVec2,
    /// Unit direction along the line.
    direction: DVec2,
    /// Weighted mean squared distance of the points from the line (pixels²): the scatter's
    /// smaller eigenvalue.
    mse: f64,
}

/// An outline's points in order around it, with their running [`Moments`].
struct Outline {
    points: Vec<DVec2>,
    /// `prefix[i]`: the sums over points `0..i` (so `prefix[0]` is zero).
    prefix: Vec<Moments>,
    /// Added back to fitted points: the coordinates in `points` are relative to it.
    origin: DVec2,
}

impl Outline {
    fn len(&self) -> usize {
        self.points.len()
    }

    /// The sums over the `count` points starting at `start`, wrapping around the outline.
    fn run(&self, start: usize, count: usize) -> Moments {
        let n = self.len();
        let end = start + count;
        if end <= n {
            self.prefix[end].sub(self.prefix[start])
        } else {
            self.prefix[n].sub(self.prefix[start]).add(self.prefix[end - n])
        }
    }

    /// The run's weighted mean and scatter (Σ w (p − mean)(p − mean)ᵀ / Σ w as sxx, sxy, syy)
    /// and its total weight; `None` for fewer than two points or no weight.
    fn scatter(&self, start: usize, count: usize) -> Option<(DVec2, f64, f64, f64, f64)> {
        if count < 2 {
            return None;
        }
        let m = self.run(start, count);
        if m.w <= 0.0 {
            return None;
        }
        let mean = DVec2::new(m.x / m.w, m.y / m.w);
        Some((mean, m.xx / m.w - mean.x * mean.x, m.xy / m.w - mean.x * mean.y, m.yy / m.w - mean.y * mean.y, m.w))
    }

    /// The scatter's smaller eigenvalue: the mean squared distance from the best line.
    fn smaller_eigenvalue(sxx: f64, sxy: f64, syy: f64) -> f64 {
        let half_gap = (0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy).sqrt();
        (0.5 * (sxx + syy) - half_gap).max(0.0)
    }

    /// The weighted sum of squared distances of the run from its best line (what the corner
    /// search minimises; no direction needed).
    fn line_sse(&self, start: usize, count: usize) -> f64 {
        self.scatter(start, count)
            .map_or(f64::INFINITY, |(_, sxx, sxy, syy, w)| Self::smaller_eigenvalue(sxx, sxy, syy) * w)
    }

    /// The line through the `count` points from `start` (wrapping); `None` for fewer than two
    /// points or no weight.
    fn fit(&self, start: usize, count: usize) -> Option<LineFit> {
        let (mean, sxx, sxy, syy, _) = self.scatter(start, count)?;
        let mse = Self::smaller_eigenvalue(sxx, sxy, syy);
        // The direction: the eigenvector of the larger eigenvalue λ, (sxy, λ − sxx) or
        // (λ − syy, sxy), whichever is longer (one of them vanishes on an axis-aligned run).
        let large = sxx + syy - mse;
        let (a, b) = (DVec2::new(sxy, large - sxx), DVec2::new(large - syy, sxy));
        let v = if a.length_squared() > b.length_squared() { a } else { b };
        let direction = if v.length_squared() > 0.0 { v.normalize() } else { DVec2::X };
        Some(LineFit { point: mean + self.origin, direction, mse })
    }

    /// Points from index `a` forward to index `b` (wrapping), both included.
    fn span(&self, a: usize, b: usize) -> usize {
        (b + self.len() - a) % self.len() + 1
    }
}

impl Outline {
    /// The outline of `cracks` (in order around it), each weighted by the contrast of the two
    /// pixels across it plus one (a crack on the frame's edge weighs one), put clockwise on
    /// the screen (a light hole's cracks come counter-clockwise and are reversed).
    fn of_cracks(gray: &image::GrayImage, cracks: &[Crack], light_inside: bool) -> Outline {
        let (w, h) = (gray.width() as usize, gray.height() as usize);
        let pixels = gray.as_raw();
        let n = cracks.len();
        // The midpoints' mean: a closed outline's steps add up to nothing, so it is the mean of
        // the cracks' starting vertices, summed exactly in integers.
        let (sx, sy) = cracks.iter().fold((0i64, 0i64), |(a, b), c| (a + i64::from(c.x), b + i64::from(c.y)));
        let centroid = DVec2::new(sx as f64, sy as f64) / n as f64;
        // Per direction (east, south, west, north), the pixel on the crack's right (the dark
        // one) and on its left, as offsets from its starting vertex: a table, not a branch on
        // the direction (which a ragged outline's turns make unpredictable).
        const SIDES: [[(i32, i32); 2]; 4] =
            [[(0, 0), (0, -1)], [(-1, 0), (0, 0)], [(-1, -1), (-1, 0)], [(0, -1), (-1, -1)]];
        // A pixel's value and whether it lies in the frame (the read is clamped into it, so it
        // never fails; a value from outside is not used).
        let value = |(x, y): (i32, i32)| {
            let inside = (x as u32 as usize) < w && (y as u32 as usize) < h;
            let (cx, cy) = ((x.max(0) as usize).min(w - 1), (y.max(0) as usize).min(h - 1));
            (f64::from(pixels[cy * w + cx]), inside)
        };
        let mut points = Vec::with_capacity(n);
        let mut prefix = Vec::with_capacity(n + 1);
        let mut acc = Moments::default();
        prefix.push(acc);
        for i in 0..n {
            let c = &cracks[if light_inside { n - 1 - i } else { i }];
            let [(dx, dy), (ox, oy)] = SIDES[c.dir as usize];
            let ((a, a_in), (b, b_in)) = (value((c.x + dx, c.y + dy)), value((c.x + ox, c.y + oy)));
            let weight = if a_in && b_in { (a - b).abs() + 1.0 } else { 1.0 };
            let q = c.mid() - centroid;
            acc = acc.add(Moments::of(q, weight));
            prefix.push(acc);
            points.push(q);
        }
        Outline { points, prefix, origin: centroid }
    }
}

/// The four corners' indices in the outline, in order around it. First guesses from the
/// outline's extreme points (for a convex quadrilateral each is a vertex: the point farthest
/// from the centroid, the point farthest from that one, and on each of the two arcs between
/// them the point farthest from the chord); then each corner in turn moves to the index, within
/// a third of its shorter side, that least raises the squared distances of the two sides
/// meeting there from their lines, until no corner moves.
fn corner_indices(outline: &Outline) -> Option<[usize; 4]> {
    let n = outline.len();
    let pts = &outline.points;
    // The index of `range` whose point has the largest key (the last of equals).
    let farthest = |range: &mut dyn Iterator<Item = usize>, key: &dyn Fn(DVec2) -> f64| {
        range
            .fold(None, |best: Option<(usize, f64)>, i| {
                let k = key(pts[i]);
                match best {
                    Some((_, b)) if b > k => best,
                    _ => Some((i, k)),
                }
            })
            .map(|(i, _)| i)
    };
    let a = farthest(&mut (0..n), &|p| p.length_squared())?;
    let c = farthest(&mut (0..n), &|p| p.distance_squared(pts[a]))?;
    let chord = pts[c] - pts[a];
    let off_chord = |p: DVec2| chord.perp_dot(p - pts[a]).abs();
    let (arc1, arc2) = (outline.span(a, c), outline.span(c, a));
    if arc1 < 3 || arc2 < 3 {
        return None;
    }
    let b = farthest(&mut (1..arc1 - 1).map(|k| (a + k) % n), &off_chord)?;
    let d = farthest(&mut (1..arc2 - 1).map(|k| (c + k) % n), &off_chord)?;
    let mut corners = [a, b, c, d];
    // The side from corner i to corner i + 1, its points both corners included.
    let side_cost = |from: usize, to: usize| outline.line_sse(from, outline.span(from, to));
    // An outline far from four straight sides at the first guess is no quad, and most
    // outlines of a textured frame are dropped here, before the search. The first guess of a
    // quad is off by a rounded corner's few points; a blob's arcs bow by a tenth of their chord.
    // So each side's RMS distance from its line must be under 1 px or 5 % of its chord.
    for k in 0..4 {
        let (from, to) = (corners[k], corners[(k + 1) % 4]);
        let chord = outline.points[from].distance(outline.points[to]);
        let mse = outline.fit(from, outline.span(from, to)).map_or(f64::INFINITY, |l| l.mse);
        if mse > (0.05 * chord).max(1.0).powi(2) {
            return None;
        }
    }
    // The search: each corner in turn tries steps of a third of its shorter side, halved until
    // one point, keeping any step that lowers its two sides' error (a coarse-to-fine descent:
    // the error along the outline has one valley at the corner).
    for _round in 0..6 {
        let mut moved = false;
        for k in 0..4 {
            let (prev, next) = (corners[(k + 3) % 4], corners[(k + 1) % 4]);
            let before = outline.span(prev, corners[k]) - 1;
            let after = outline.span(corners[k], next) - 1;
            let cost = |j: usize| side_cost(prev, j) + side_cost(j, next);
            let mut best = (cost(corners[k]), corners[k]);
            let mut step = (before.min(after) / 3) as i64;
            while step >= 1 {
                let here = best.1 as i64;
                for j in [here - step, here + step] {
                    let j = j.rem_euclid(n as i64) as usize;
                    // Stay strictly between the neighbouring corners.
                    let from_prev = outline.span(prev, j) - 1;
                    if from_prev == 0 || from_prev >= before + after {
                        continue;
                    }
                    let c = cost(j);
                    if c < best.0 {
                        best = (c, j);
                    }
                }
                step /= 2;
            }
            if best.1 != corners[k] {
                corners[k] = best.1;
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    // Still four distinct corners in order around the outline.
    let spans: Vec<usize> = (0..4).map(|k| outline.span(corners[k], corners[(k + 1) % 4]) - 1).collect();
    (spans.iter().all(|&s| s >= 2) && spans.iter().sum::<usize>() == n).then_some(corners)
}

/// The quad of one boundary cluster: the outline's four corners ([`corner_indices`]), a line
/// fitted to each side with the points nearest its two corners left out (blur and the threshold
/// round a corner, and its points belong to neither edge), and each corner the intersection of
/// its two sides' lines. `None` when the outline is not a quadrilateral: a side not straight,
/// a fitted corner far from the outline's corner, too small, too sharp a corner, or turning
/// the wrong way.
fn fit_quad(outline: &Outline, min_side: usize) -> Option<[DVec2; 4]> {
    let n = outline.len();
    let at = corner_indices(outline)?;
    let mut lines = Vec::with_capacity(4);
    for k in 0..4 {
        let inner = outline.span(at[k], at[(k + 1) % 4]) - 2;
        // A tenth of the side at each end, at least the corner's own neighbour.
        let trim = (inner / 10).max(1).min(inner.saturating_sub(3) / 2);
        let line = outline.fit((at[k] + 1 + trim) % n, inner - 2 * trim)?;
        if line.mse > MAX_LINE_MSE {
            return None;
        }
        lines.push(line);
    }
    let mut corners = [DVec2::ZERO; 4];
    for k in 0..4 {
        // Corner k + 1 lies where side k meets side k + 1.
        let (a, b) = (lines[k], lines[(k + 1) % 4]);
        let det = a.direction.perp_dot(b.direction);
        if det.abs() < 1e-3 {
            return None;
        }
        let t = (b.point - a.point).perp_dot(b.direction) / det;
        corners[(k + 1) % 4] = a.point + a.direction * t;
    }
    for k in 0..4 {
        let (e1, e2) = (corners[(k + 1) % 4] - corners[k], corners[(k + 2) % 4] - corners[(k + 1) % 4]);
        let (l1, l2) = (e1.length(), e2.length());
        if l1 == 0.0 || l2 == 0.0 {
            return None;
        }
        // Too sharp or too flat a corner, or one turning the wrong way (clockwise, y down).
        if (e1.dot(e2) / (l1 * l2)).abs() > MAX_CORNER_COS || e1.perp_dot(e2) <= 0.0 {
            return None;
        }
        // The fitted corner near the outline's own: a pentagon or a notched blob puts the
        // intersection of two of its sides far out.
        let seen = outline.points[at[(k + 1) % 4]] + outline.origin;
        if corners[(k + 1) % 4].distance(seen) > 1.5 + 0.2 * l1.min(l2) {
            return None;
        }
    }
    if super::detect::quad_area(&corners) < (min_side * min_side) as f64 {
        return None;
    }
    Some(corners)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dark square (corners `square`, turned) on white in a `w × h` frame, 8 × 8 samples a
    /// pixel.
    fn frame(w: usize, h: usize, square: [DVec2; 4]) -> image::GrayImage {
        let inside = |p: DVec2| (0..4).all(|i| (square[(i + 1) % 4] - square[i]).perp_dot(p - square[i]) >= 0.0);
        let pixels: Vec<u8> = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f64, (k / w) as f64);
                let dark = (0..64)
                    .filter(|s| inside(DVec2::new(x + ((s % 8) as f64 + 0.5) / 8.0, y + ((s / 8) as f64 + 0.5) / 8.0)))
                    .count();
                (220.0 - 190.0 * dark as f64 / 64.0).round() as u8
            })
            .collect();
        image::GrayImage::from_raw(w as u32, h as u32, pixels).unwrap()
    }

    /// One quad per square, clockwise, its corners on the square's to a small fraction of a
    /// pixel, in small and in large frames, wherever the square lies (kornia's f32 fit lost
    /// large squares in large frames).
    #[test]
    fn fits_a_squares_corners_in_small_and_large_frames() {
        let search = QuadSearch { min_width_cells: 8, normal: true, reversed: false };
        for (w, h, centre, half, angle) in [
            (320, 240, DVec2::new(160.3, 118.7), 30.0, 0.35f64),
            (1280, 960, DVec2::new(640.0, 480.0), 70.0, 0.6),
            (1920, 1440, DVec2::new(1000.2, 700.9), 110.0, 1.1),
        ] {
            let (s, c) = angle.sin_cos();
            // Clockwise in the image (y down).
            let square = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .map(|(x, y): (f64, f64)| centre + DVec2::new(c * x - s * y, s * x + c * y) * half);
            let image = frame(w, h, square);
            let quads = LocalRange::new(&image).quads(0.5, &search);
            let near: Vec<&QuadCandidate> = quads
                .iter()
                .filter(|q| (q.corners.iter().copied().sum::<DVec2>() / 4.0).distance(centre) < 3.0)
                .collect();
            assert_eq!(near.len(), 1, "{w} × {h}: {} quads near the square", near.len());
            let q = near[0];
            assert!(!q.reversed);
            for corner in square {
                let d = q.corners.iter().map(|p| p.distance(corner)).fold(f64::INFINITY, f64::min);
                assert!(d < 0.2, "{w} × {h}: corner {corner} off by {d} px");
            }
            let turn = (q.corners[1] - q.corners[0]).perp_dot(q.corners[2] - q.corners[1]);
            assert!(turn > 0.0, "{w} × {h}: counter-clockwise");
        }
    }

    /// An outline of `points` with unit weights, in the given order.
    fn outline_of(points: &[DVec2]) -> Outline {
        let mut prefix = vec![Moments::default()];
        for p in points {
            let last = *prefix.last().unwrap();
            prefix.push(last.add(Moments::of(*p, 1.0)));
        }
        Outline { points: points.to_vec(), prefix, origin: DVec2::ZERO }
    }

    #[test]
    fn line_fits_over_wrapping_runs() {
        // Points on the line y = 2x + 1, then one far off it.
        let mut points: Vec<DVec2> = (0..10).map(|i| DVec2::new(i as f64, 2.0 * i as f64 + 1.0)).collect();
        points.push(DVec2::new(3.0, 40.0));
        let outline = outline_of(&points);
        let fit = outline.fit(2, 7).unwrap();
        assert!(fit.mse < 1e-9, "{}", fit.mse);
        assert!(fit.direction.perp_dot(DVec2::new(1.0, 2.0)).abs() < 1e-9, "direction {}", fit.direction);
        assert!((fit.direction.length() - 1.0).abs() < 1e-12);
        // A run through the outlier and around the end is a bad fit; one around the end that
        // leaves it out is a good one.
        assert!(outline.fit(8, 5).unwrap().mse > 1.0);
        let points: Vec<DVec2> = points[..10].iter().cycle().skip(6).take(10).copied().collect();
        let wrapped = outline_of(&points);
        assert!(wrapped.fit(2, 6).unwrap().mse < 1e-9);
    }

    /// The corner search on a square's outline, sampled unevenly and started anywhere: the four
    /// corner indices are the square's corners.
    #[test]
    fn corner_search_finds_a_quadrilaterals_vertices() {
        let vertices = [DVec2::new(-10.0, -7.0), DVec2::new(12.0, -9.0), DVec2::new(9.0, 8.0), DVec2::new(-11.0, 6.0)];
        let mut points = Vec::new();
        let mut vertex_at = Vec::new();
        for k in 0..4 {
            vertex_at.push(points.len());
            let (a, b) = (vertices[k], vertices[(k + 1) % 4]);
            let steps = 15 + 4 * k;
            for i in 0..steps {
                points.push(a + (b - a) * (i as f64 / steps as f64));
            }
        }
        for start in [0, 7, 33] {
            let n = points.len();
            let turned: Vec<DVec2> = (0..n).map(|i| points[(i + start) % n]).collect();
            let mut found = corner_indices(&outline_of(&turned)).expect("four corners").to_vec();
            found.sort_unstable();
            let mut want: Vec<usize> = vertex_at.iter().map(|&v| (v + n - start) % n).collect();
            want.sort_unstable();
            assert_eq!(found, want, "start {start}");
        }
        // A circle has no four corners that its sides fit well: the quad fit refuses it.
        let circle: Vec<DVec2> =
            (0..80).map(|i| DVec2::from_angle(i as f64 * std::f64::consts::TAU / 80.0) * 20.0).collect();
        let outline = outline_of(&circle);
        let at = corner_indices(&outline);
        let straight = at.is_some_and(|at| {
            (0..4).all(|k| outline.fit(at[k], outline.span(at[k], at[(k + 1) % 4])).unwrap().mse < 0.5)
        });
        assert!(!straight, "a circle's arcs fitted as straight sides");
    }

    /// Each tile's range is the darkest and brightest pixel over its 3 × 3 tiles, as a direct
    /// count gives it, on frames whose sides are not whole tiles and on one of a single tile.
    #[test]
    fn tile_ranges_match_a_direct_count() {
        let mut rng = crate::base::SplitMix64::new(7);
        for (w, h) in [(37u32, 23u32), (64, 48), (3, 2), (5, 9)] {
            let gray = image::GrayImage::from_fn(w, h, |_, _| image::Luma([(rng.next_u64() % 256) as u8]));
            let range = LocalRange::new(&gray);
            let (tw, th) = (range.tiles_x, range.tiles_y);
            for ty in 0..th {
                for tx in 0..tw {
                    let (mut lo, mut hi) = (u8::MAX, u8::MIN);
                    for y in 0..h as usize {
                        for x in 0..w as usize {
                            if (x / TILE).abs_diff(tx) <= 1 && (y / TILE).abs_diff(ty) <= 1 {
                                let v = gray.get_pixel(x as u32, y as u32).0[0];
                                (lo, hi) = (lo.min(v), hi.max(v));
                            }
                        }
                    }
                    assert_eq!(range.range[ty * tw + tx], (lo, hi), "{w} × {h}, tile ({tx}, {ty})");
                }
            }
        }
    }

    /// Classes of a `w × h` frame drawn by `dark(x, y)`, with the border [`trace_outlines`] needs.
    fn classes_of(w: usize, h: usize, dark: impl Fn(usize, usize) -> bool) -> Vec<u8> {
        let mut out = vec![LIGHT; (w + 2) * (h + 2)];
        for y in 0..h {
            for x in 0..w {
                out[(y + 1) * (w + 2) + x + 1] = if dark(x, y) { DARK } else { LIGHT };
            }
        }
        out
    }

    /// Every outline of `classes`: its cracks' count, whether it bounds a light hole, and its
    /// cracks' midpoints' box.
    fn outlines(classes: &[u8], w: usize, h: usize, rows: std::ops::Range<usize>) -> Vec<(usize, bool, [f64; 4])> {
        let mut out = Vec::new();
        trace_outlines(classes, w, h, rows, |cracks, light_inside| {
            let mids: Vec<DVec2> = cracks.iter().map(Crack::mid).collect();
            let lo = mids.iter().fold(DVec2::splat(f64::INFINITY), |a, b| a.min(*b));
            let hi = mids.iter().fold(DVec2::splat(f64::NEG_INFINITY), |a, b| a.max(*b));
            // Consecutive cracks meet end to end.
            for (i, c) in cracks.iter().enumerate() {
                let (sx, sy) = STEP[c.dir as usize];
                let next = cracks[(i + 1) % cracks.len()];
                assert_eq!((c.x + sx, c.y + sy), (next.x, next.y), "crack {i} does not meet the next");
            }
            out.push((cracks.len(), light_inside, [lo.x, lo.y, hi.x, hi.y]));
        });
        out
    }

    /// A dark ring (a square with a square hole) has two outlines: its outer boundary, a dark
    /// region's, and its hole's, light inside; each crack once, in order, on the pixel edges.
    #[test]
    fn a_ring_has_an_outer_outline_and_a_hole() {
        let (w, h) = (20, 16);
        let classes = classes_of(w, h, |x, y| {
            (3..15).contains(&x) && (2..12).contains(&y) && !((6..11).contains(&x) && (5..9).contains(&y))
        });
        let mut found = outlines(&classes, w, h, 0..h);
        found.sort_by_key(|o| std::cmp::Reverse(o.0));
        assert_eq!(found.len(), 2, "{found:?}");
        // The outer boundary: 12 × 10 pixels, 44 cracks; midpoints half a pixel in from the box.
        assert_eq!(found[0].0, 44);
        assert!(!found[0].1);
        assert_eq!(found[0].2, [3.0, 2.0, 15.0, 12.0]);
        // The hole: 5 × 4 pixels, 18 cracks, light inside.
        assert_eq!(found[1].0, 18);
        assert!(found[1].1);
        assert_eq!(found[1].2, [6.0, 5.0, 11.0, 9.0]);
    }

    /// Two dark squares that touch only at a corner (two tags of a board side by side) are two
    /// outlines, not one: dark regions are 4-connected.
    #[test]
    fn squares_touching_at_a_corner_stay_apart() {
        let (w, h) = (24, 24);
        let classes = classes_of(w, h, |x, y| {
            ((2..10).contains(&x) && (2..10).contains(&y)) || ((10..18).contains(&x) && (10..18).contains(&y))
        });
        let found = outlines(&classes, w, h, 0..h);
        let dark: Vec<_> = found.iter().filter(|o| !o.1).collect();
        assert_eq!(dark.len(), 2, "{found:?}");
        assert!(dark.iter().all(|o| o.0 == 32), "{found:?}");
        // And as quads, in a frame of gray levels: two quads, one per square.
        let gray = image::GrayImage::from_fn(w as u32 * 4, h as u32 * 4, |x, y| {
            let (x, y) = (x / 4, y / 4);
            let dark =
                ((2..10).contains(&x) && (2..10).contains(&y)) || ((10..18).contains(&x) && (10..18).contains(&y));
            image::Luma([if dark { 30 } else { 220 }])
        });
        let search = QuadSearch { min_width_cells: 8, normal: true, reversed: false };
        assert_eq!(LocalRange::new(&gray).quads(0.5, &search).len(), 2);
    }

    /// Followed in two bands of rows, a frame's outlines are the same as followed whole: each
    /// once, by the band its top row lies in, also where it crosses into the other band.
    #[test]
    fn bands_of_rows_give_every_outline_once() {
        let (w, h) = (40, 30);
        let dark = |x: usize, y: usize| {
            let (dx, dy) = (x as f64 - 20.0, y as f64 - 15.0);
            (dx * dx + dy * dy < 90.0 && dx * dx + dy * dy > 20.0)
                || (x * 7 + y * 13) % 11 == 0
                || (30..36).contains(&x) && (12..20).contains(&y)
        };
        let classes = classes_of(w, h, dark);
        let mut whole = outlines(&classes, w, h, 0..h);
        let mut banded = outlines(&classes, w, h, 0..h / 2);
        banded.extend(outlines(&classes, w, h, h / 2..h));
        let key = |o: &(usize, bool, [f64; 4])| (o.0, o.1, o.2.map(|v| (v * 2.0) as i64));
        whole.sort_by_key(key);
        banded.sort_by_key(key);
        assert!(whole.len() > 5);
        assert_eq!(whole, banded);
    }

    /// The dark-run starts found eight pixels at a time are those found one by one.
    #[test]
    fn run_starts_match_a_pixel_by_pixel_scan() {
        let mut rng = crate::base::SplitMix64::new(5);
        for len in [1usize, 7, 8, 9, 31, 64, 100] {
            let row: Vec<u8> = (0..len + 1).map(|_| [DARK, LIGHT][(rng.next_u64() % 2) as usize]).collect();
            let fast: Vec<usize> = outline_starts(&row).collect();
            let slow: Vec<usize> = (0..len).filter(|&x| row[x + 1] == DARK && row[x] != DARK).collect();
            assert_eq!(fast, slow, "{row:?}");
        }
    }
}
