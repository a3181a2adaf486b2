//! Reading an AprilTag's code from a quad: each cell's brightness against a local black/white
//! model, and for tags too small for that, a fit of the cells to the pixels.
//!
//! The sampled read ([`sampled_cells`]):
//! 1. Cell centres from the homography of the tag's square onto the quad. Each cell's
//!    brightness is the mean of nine bilinear samples over its central 40 %: one point sample
//!    is easily a neighbour's light on a blurred or slightly misfitted quad, while the cell's
//!    middle is its own.
//! 2. The black/white model: the cells known before the code is read, the light ring just
//!    outside the black border and the border itself, each fitted with a plane in tag
//!    coordinates (light falls off across a tag in a photo; a plane is the simplest model that
//!    follows it). The ring must be the lighter at the centre (the darker for families with a
//!    reversed border). A cell's value is its brightness minus the two planes' mean there.
//! 3. Blur spreads each cell into its four neighbours; a Laplacian (AprilTag's published
//!    `decode_sharpening` of 0.25, Wang & Olson 2016) takes the spread back, the grid's edge
//!    continued by its own cells.
//! 4. The code word is the bits' signs, read in each of the four rotations through the cell
//!    tables of [`BitCells`], and looked up in the family's table within `max_hamming` wrong
//!    bits. The decision margin is the smaller of the mean |value| of the white and of the black
//!    bits, gray levels of the image read.
//!
//! Why umbra reads the cells itself: kornia-apriltag 0.2 samples each cell with pixel (i, j) at
//! (i, j), while its quads put it at (i + 0.5, j + 0.5): its samples sit half a pixel off the
//! cells' centres, a fifth of a cell on a tag 20 pixels wide; and the modelled read needs the
//! first.
//!
//! The modelled read: below about 3 pixels a cell, the cell's middle is mostly its
//! neighbours. It lowers the smallest tag found every time on rendered frames to 13 pixels, and
//! finds more of the tags on AprilTag's test photos' cubes. There every pixel over the tag is
//! modelled as the cells' brightness seen through the pixel's footprint and a Gaussian blur, and
//! the cells' brightness is solved for in least squares, at the blur that fits best. The sampled
//! read has to come within [`MODEL_GATE_BITS`] ([`EXACT_MODEL_GATE_BITS`] for the families read
//! with no corrected bit) of the same id in the same rotation first, so a texture gets no
//! second, independent chance to pass for a code.

use glam::{DMat3, DVec2, DVec3};
use kornia_apriltag::family::TagFamily;

use super::refine::GrayF;
use super::solve::homography;

/// A tag read from a quad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodedTag {
    pub id: u32,
    /// Bits that differ from the id's code word.
    pub hamming: u32,
    /// The smaller of the white and black bits' mean distance from the threshold (gray levels).
    pub decision_margin: f64,
    /// The printed tag's corners in the image: its top-left, top-right, bottom-right,
    /// bottom-left (row 0 of the layout at the top, `tags::TagLayout`).
    pub printed: [DVec2; 4],
}

/// A plane `v = a·x + b·y + c` fitted by least squares to gray values at tag coordinates.
#[derive(Default)]
struct PlaneFit {
    /// Σ of [x y 1]ᵀ[x y 1] and of [x y 1]ᵀ v over the samples.
    normal: DMat3,
    rhs: DVec3,
    count: usize,
}

impl PlaneFit {
    fn add(&mut self, t: DVec2, v: f64) {
        let row = t.extend(1.0);
        self.normal += DMat3::from_cols(row * row.x, row * row.y, row * row.z);
        self.rhs += row * v;
        self.count += 1;
    }

    /// The plane's value at `t`: `(a, b, c)`; the samples' mean where they do not span a
    /// plane (a tag cut by the frame's edge leaves only a line of them).
    fn solve(&self) -> Option<DVec3> {
        if self.count == 0 {
            return None;
        }
        if self.normal.determinant().abs() > 1e-9 {
            return Some(self.normal.inverse() * self.rhs);
        }
        Some(DVec3::new(0.0, 0.0, self.rhs.z / self.count as f64))
    }
}

fn plane_at(plane: DVec3, t: DVec2) -> f64 {
    plane.x * t.x + plane.y * t.y + plane.z
}

/// The tag coordinate ([−1, 1], AprilTag's) of position `u` along a side `width` cells wide.
fn tag_coordinate(u: f64, width: usize) -> f64 {
    2.0 * (u / width as f64 - 0.5)
}

/// `p` mapped by the homography `h`; `None` on its line at infinity.
fn map_point(h: &DMat3, p: DVec2) -> Option<DVec2> {
    let v = *h * p.extend(1.0);
    (v.z.abs() > 1e-12).then(|| DVec2::new(v.x / v.z, v.y / v.z))
}

/// Tag coordinates turned a quarter (the same cell one rotation of the quad later).
fn turn(p: DVec2) -> DVec2 {
    DVec2::new(-p.y, p.x)
}

/// Quads with cells narrower than this (pixels) get the modelled read when the sampled one
/// fails.
const SMALL_CELL_PX: f64 = 3.0;
/// The sampled read must be within this many bits of an id for the modelled read to be tried.
const MODEL_GATE_BITS: u32 = 6;
/// [`MODEL_GATE_BITS`] for a read that corrects no bit (`detect`'s families of few bits, whose
/// codes lie close): 2. Within 6 bits of one of tag16h5's codes lies nearly every pattern of 16
/// cells, so every quad of a textured frame went on to the fit (AprilTag's second test photo
/// searched as tag16h5: 40–51 ms; 21–24 ms with 2, where a quarter of random patterns pass).
/// Of 30 tag16h5 tags turned and blurred at 1.4 px a cell this finds 12 where 6 found 15 (and
/// the 2 corrected bits of before 17, with 2 wrong ids at 1.4 and 1.6 px); all find every one
/// from 1.8 px a cell up (`tests/phantom_tags.rs`).
const EXACT_MODEL_GATE_BITS: u32 = 2;

/// The bits the sampled read may be off for the modelled read to be tried.
fn model_gate(max_hamming: u32) -> u32 {
    if max_hamming == 0 {
        EXACT_MODEL_GATE_BITS
    } else {
        MODEL_GATE_BITS
    }
}

/// Blurs the modelled read tries (Gaussian σ, pixels, besides the pixel's own square).
const MODEL_BLURS_PX: [f64; 3] = [0.35, 0.7, 1.0];
/// Ridge added to the modelled read's normal equations (relative to a pixel's unit weight):
/// keeps cells that few pixels see near the mean of their neighbours' solution.
const MODEL_RIDGE: f64 = 0.01;

/// The cells of a tag's grid, `total_width` on a side starting at cell `min_coord` (negative:
/// the grid includes the white ring outside the black border), each as its brightness minus
/// the local black/white threshold.
struct Cells {
    total: usize,
    min_coord: i64,
    values: Vec<f64>,
}

impl Cells {
    fn new(family: &TagFamily) -> Cells {
        let total = family.total_width;
        Cells { total, min_coord: (family.width_at_border as i64 - total as i64) / 2, values: vec![0.0; total * total] }
    }

    fn index(&self, x: i64, y: i64) -> usize {
        ((y - self.min_coord) as usize) * self.total + (x - self.min_coord) as usize
    }
}

/// The best id for a read: fewest wrong bits over the four rotations.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Match {
    id: u32,
    hamming: u32,
    /// Quarter turns of the layout to the quad's corners.
    rotation: usize,
    decision_margin: f64,
}

/// Where each code bit lies in the cell grid, in each of the four rotations of the quad: the
/// layout's cell of bit `i` turned `r` quarter turns, (x, y) → (W − 1 − y, x) on a grid of `W`
/// cells at the border, as index into [`Cells::values`].
struct BitCells {
    index: [Vec<usize>; 4],
}

impl BitCells {
    fn new(family: &TagFamily, cells: &Cells) -> BitCells {
        let width = family.width_at_border as i64;
        let index = std::array::from_fn(|rotation| {
            (0..family.nbits)
                .map(|i| {
                    let (mut x, mut y) = (i64::from(family.bit_x[i]), i64::from(family.bit_y[i]));
                    for _ in 0..rotation {
                        (x, y) = (width - 1 - y, x);
                    }
                    cells.index(x, y)
                })
                .collect()
        });
        BitCells { index }
    }
}

fn best_match(family: &TagFamily, cells: &Cells) -> Option<Match> {
    let bits = BitCells::new(family, cells);
    // The margin does not depend on the rotation: the same cells, read in another order.
    let values = || bits.index[0].iter().map(|&k| cells.values[k]);
    let mean_of = |light: bool| {
        let chosen: Vec<f64> = values().filter(|v| (*v > 0.0) == light).map(f64::abs).collect();
        chosen.iter().sum::<f64>() / chosen.len().max(1) as f64
    };
    let decision_margin = mean_of(true).min(mean_of(false));
    let mut best: Option<Match> = None;
    for (rotation, index) in bits.index.iter().enumerate() {
        // Bit 0 of the layout is the code word's most significant bit.
        let code = index.iter().fold(0u64, |code, &k| (code << 1) | u64::from(cells.values[k] > 0.0));
        for (id, &word) in family.code_data.iter().enumerate() {
            let hamming = (code ^ word as u64).count_ones();
            if best.is_none_or(|b| hamming < b.hamming) {
                best = Some(Match { id: id as u32, hamming, rotation, decision_margin });
            }
        }
    }
    best
}

/// Reads `family`'s code from the quad `corners` (clockwise in the image, y down) of `gray`
/// (the frame's stored values or its linear light; the threshold is local, so either works).
/// `None` when no id is within `max_hamming` bits or the quad is degenerate.
pub fn decode_quad(
    gray: &GrayF,
    family: &TagFamily,
    corners: [DVec2; 4],
    max_hamming: u32,
    sharpening: f64,
) -> Option<DecodedTag> {
    let tag = [DVec2::new(-1.0, -1.0), DVec2::new(1.0, -1.0), DVec2::new(1.0, 1.0), DVec2::new(-1.0, 1.0)];
    let h = homography(&tag, &corners)?;
    let project = |t: DVec2| map_point(&h, t);
    let sampled = sampled_cells(gray, family, &project, sharpening)?;
    let first = best_match(family, &sampled)?;
    let found = if first.hamming <= max_hamming {
        first
    } else {
        if super::detect::mean_side(&corners) / family.width_at_border as f64 >= SMALL_CELL_PX
            || first.hamming > model_gate(max_hamming)
        {
            return None;
        }
        let modelled = MODEL_BLURS_PX
            .iter()
            .filter_map(|&blur| modelled_cells(gray, family, corners, blur))
            .min_by(|a, b| a.1.total_cmp(&b.1))?
            .0;
        let second = best_match(family, &modelled)?;
        if second.hamming > max_hamming || second.id != first.id || second.rotation != first.rotation {
            return None;
        }
        second
    };
    if found.decision_margin < 0.0 {
        return None;
    }
    // The printed corners: the layout's corner turned as its cells were.
    let printed = tag.map(|mut t| {
        for _ in 0..found.rotation {
            t = turn(t);
        }
        project(t)
    });
    let [Some(a), Some(b), Some(c), Some(d)] = printed else { return None };
    Some(DecodedTag {
        id: found.id,
        hamming: found.hamming,
        decision_margin: found.decision_margin,
        printed: [a, b, c, d],
    })
}

/// Offsets of a cell's nine samples from its centre, in cells: its central 40 %.
const CELL_SAMPLE_OFFSETS: [f64; 3] = [-0.2, 0.0, 0.2];

/// Steps 1–3 of the sampled read: every cell of the grid (the ring outside the border
/// included) measured over its middle, the black/white planes fitted to the ring and the
/// border, the cells taken relative to the planes' mean and sharpened. `project` maps tag
/// coordinates ([−1, 1]², AprilTag's) to the image.
fn sampled_cells(
    gray: &GrayF,
    family: &TagFamily,
    project: &dyn Fn(DVec2) -> Option<DVec2>,
    sharpening: f64,
) -> Option<Cells> {
    let width = family.width_at_border as i64;
    let mut cells = Cells::new(family);
    let (total, min_coord) = (cells.total as i64, cells.min_coord);
    let tag_point = |u: f64, v: f64| DVec2::new(tag_coordinate(u, width as usize), tag_coordinate(v, width as usize));
    // 1. Each cell's mean brightness over its middle; `None` where no sample lands in the frame.
    let mut brightness: Vec<Option<f64>> = vec![None; cells.values.len()];
    for y in min_coord..min_coord + total {
        for x in min_coord..min_coord + total {
            let (mut sum, mut count) = (0.0, 0u32);
            for dy in CELL_SAMPLE_OFFSETS {
                for dx in CELL_SAMPLE_OFFSETS {
                    let t = tag_point(x as f64 + 0.5 + dx, y as f64 + 0.5 + dy);
                    if let Some(v) = project(t).and_then(|p| gray.sample(p)) {
                        sum += v;
                        count += 1;
                    }
                }
            }
            brightness[cells.index(x, y)] = (count > 0).then(|| sum / f64::from(count));
        }
    }
    // 2. The planes of the ring (one cell outside the border) and of the border's cells.
    let (mut ring, mut border) = (PlaneFit::default(), PlaneFit::default());
    for y in -1..=width {
        for x in -1..=width {
            let on_ring = x == -1 || y == -1 || x == width || y == width;
            let on_border = !on_ring && (x == 0 || y == 0 || x == width - 1 || y == width - 1);
            if !(on_ring || on_border) || x < min_coord || y < min_coord {
                continue;
            }
            let Some(v) = brightness[cells.index(x, y)] else { continue };
            let t = tag_point(x as f64 + 0.5, y as f64 + 0.5);
            if on_ring {
                ring.add(t, v);
            } else {
                border.add(t, v);
            }
        }
    }
    let (ring, border) = (ring.solve()?, border.solve()?);
    if (ring.z - border.z < 0.0) != family.reversed_border {
        return None;
    }
    for y in min_coord..min_coord + total {
        for x in min_coord..min_coord + total {
            let k = cells.index(x, y);
            let t = tag_point(x as f64 + 0.5, y as f64 + 0.5);
            cells.values[k] = brightness[k].map_or(0.0, |v| v - 0.5 * (plane_at(ring, t) + plane_at(border, t)));
        }
    }
    // 3. The spread taken back; beyond the grid's edge, the edge cell itself.
    let values = &cells.values;
    let at = |x: i64, y: i64| {
        let (x, y) = (x.clamp(min_coord, min_coord + total - 1), y.clamp(min_coord, min_coord + total - 1));
        values[((y - min_coord) * total + (x - min_coord)) as usize]
    };
    let mut sharpened = Vec::with_capacity(values.len());
    for y in min_coord..min_coord + total {
        for x in min_coord..min_coord + total {
            let laplacian = 4.0 * at(x, y) - at(x - 1, y) - at(x + 1, y) - at(x, y - 1) - at(x, y + 1);
            sharpened.push(at(x, y) + sharpening * laplacian);
        }
    }
    cells.values = sharpened;
    Some(cells)
}

/// The modelled read: every cell's brightness solved for from the pixels over the tag, each
/// pixel the cells seen through its square and a Gaussian blur of `blur` pixels; the values
/// are then taken relative to the midpoint of the white ring's and the black border's mean.
/// Also returns the fit's sum of squared residuals, to choose the blur.
fn modelled_cells(gray: &GrayF, family: &TagFamily, corners: [DVec2; 4], blur: f64) -> Option<(Cells, f64)> {
    let mut cells = Cells::new(family);
    let (total, min_coord) = (cells.total, cells.min_coord);
    let w = family.width_at_border as f64;
    let square = [DVec2::ZERO, DVec2::new(w, 0.0), DVec2::new(w, w), DVec2::new(0.0, w)];
    // Cell coordinates (cell (i, j) spans [i, i + 1] × [j, j + 1]) ↔ image.
    let to_image = homography(&square, &corners)?;
    let to_cells = to_image.inverse();
    if !to_cells.is_finite() {
        return None;
    }
    let cell_of = |p: DVec2| map_point(&to_cells, p);
    // The pixel's footprint: a 5 × 5 grid over ±2 σ of the box-and-Gaussian blur, weighted.
    let spread = (blur * blur + 1.0 / 12.0).sqrt();
    let footprint: Vec<(DVec2, f64)> = (0..25)
        .map(|i| {
            let o = DVec2::new((i % 5) as f64 - 2.0, (i / 5) as f64 - 2.0) * spread;
            (o, (-o.length_squared() / (2.0 * spread * spread)).exp())
        })
        .collect();
    let norm: f64 = footprint.iter().map(|(_, w)| w).sum();
    let (lo, hi) = (min_coord as f64 + 0.4, (min_coord + total as i64) as f64 - 0.4);
    let n = total * total;
    let (mut ata, mut atb) = (vec![0.0; n * n], vec![0.0; n]);
    let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
    let bounds = corners
        .iter()
        .fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |(a, b), c| (a.min(*c), b.max(*c)));
    let margin = 2.0 * (bounds.1 - bounds.0).max_element() / w;
    let x_range = (bounds.0.x - margin).max(0.0) as usize..((bounds.1.x + margin).max(0.0) as usize).min(gray.width);
    let y_range = (bounds.0.y - margin).max(0.0) as usize..((bounds.1.y + margin).max(0.0) as usize).min(gray.height);
    for y in y_range {
        for x in x_range.clone() {
            let center = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            let Some(u) = cell_of(center) else { continue };
            if !(u.x >= lo && u.y >= lo && u.x <= hi && u.y <= hi) {
                continue;
            }
            let mut row: Vec<(usize, f64)> = Vec::with_capacity(8);
            for (offset, weight) in &footprint {
                let Some(u) = cell_of(center + *offset) else { continue };
                let clamp = |v: f64| (v.floor() as i64).clamp(min_coord, min_coord + total as i64 - 1);
                let k = cells.index(clamp(u.x), clamp(u.y));
                match row.iter_mut().find(|(i, _)| *i == k) {
                    Some(entry) => entry.1 += weight / norm,
                    None => row.push((k, weight / norm)),
                }
            }
            let value = f64::from(gray.data[y * gray.width + x]);
            for &(i, a) in &row {
                for &(j, b) in &row {
                    ata[i * n + j] += a * b;
                }
                atb[i] += a * value;
            }
            rows.push((row, value));
        }
    }
    if rows.len() < n {
        return None;
    }
    for i in 0..n {
        ata[i * n + i] += MODEL_RIDGE;
    }
    let solution = crate::base::matrix::solve_spd(ata, atb)?;
    let residual: f64 =
        rows.iter().map(|(row, value)| (value - row.iter().map(|(k, a)| a * solution[*k]).sum::<f64>()).powi(2)).sum();
    let width = family.width_at_border as i64;
    let mean = |coords: &[(i64, i64)]| {
        coords.iter().map(|&(x, y)| solution[cells.index(x, y)]).sum::<f64>() / coords.len() as f64
    };
    let ring: Vec<(i64, i64)> = (0..width).flat_map(|i| [(-1, i), (width, i), (i, -1), (i, width)]).collect();
    let border: Vec<(i64, i64)> = (0..width).flat_map(|i| [(0, i), (width - 1, i), (i, 0), (i, width - 1)]).collect();
    let threshold = (mean(&ring) + mean(&border)) / 2.0;
    cells.values = solution.iter().map(|v| v - threshold).collect();
    Some((cells, residual))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::tags::TagLayout;
    use kornia_apriltag::family::TagFamilyKind;

    /// A frame of `side` pixels with tag36h11 `id` drawn `cell` pixels a cell, turned by
    /// `angle` about the frame's centre plus `offset`, blurred by a Gaussian of `blur` pixels
    /// (16 × 16 samples a pixel); white 200, black 40. Returns it and the printed tag's corners
    /// (top-left, top-right, bottom-right, bottom-left).
    fn drawn(id: u32, cell: f64, angle: f64, offset: DVec2, blur: f64, side: usize) -> (GrayF, [DVec2; 4]) {
        let tag = TagLayout::new("tag36h11", id).unwrap();
        let w = tag.width as f64;
        let (s, c) = angle.sin_cos();
        let centre = DVec2::splat(side as f64 / 2.0) + offset;
        // Tag cell coordinates (0..w, row 0 at the top) → image.
        let to_image = |u: DVec2| {
            let d = (u - DVec2::splat(w / 2.0)) * cell;
            centre + DVec2::new(c * d.x - s * d.y, s * d.x + c * d.y)
        };
        let to_cells = |p: DVec2| {
            let d = p - centre;
            DVec2::new(c * d.x + s * d.y, -s * d.x + c * d.y) / cell + DVec2::splat(w / 2.0)
        };
        let sharp: Vec<f64> = (0..side * side)
            .map(|k| {
                let (x, y) = ((k % side) as f64, (k / side) as f64);
                let mut sum = 0.0;
                for i in 0..16 {
                    for j in 0..16 {
                        let u = to_cells(DVec2::new(x + (i as f64 + 0.5) / 16.0, y + (j as f64 + 0.5) / 16.0));
                        let inside = u.x >= 0.0 && u.y >= 0.0 && u.x < w && u.y < w;
                        let white = !inside || tag.is_white(u.x as usize, u.y as usize);
                        sum += if white { 200.0 } else { 40.0 };
                    }
                }
                sum / 256.0
            })
            .collect();
        // Separable Gaussian blur.
        let radius = (3.0 * blur).ceil() as i64;
        let kernel: Vec<f64> = (-radius..=radius).map(|d| (-(d * d) as f64 / (2.0 * blur * blur)).exp()).collect();
        let total: f64 = kernel.iter().sum();
        let pass = |src: &[f64], dx: i64, dy: i64| -> Vec<f64> {
            (0..side * side)
                .map(|k| {
                    let (x, y) = ((k % side) as i64, (k / side) as i64);
                    let mut acc = 0.0;
                    for (i, kv) in kernel.iter().enumerate() {
                        let d = i as i64 - radius;
                        let (xx, yy) = ((x + d * dx).clamp(0, side as i64 - 1), (y + d * dy).clamp(0, side as i64 - 1));
                        acc += kv * src[yy as usize * side + xx as usize];
                    }
                    acc / total
                })
                .collect()
        };
        let blurred = pass(&pass(&sharp, 1, 0), 0, 1);
        let image = GrayF { width: side, height: side, data: blurred.iter().map(|v| *v as f32).collect() };
        let corners = [DVec2::new(0.0, 0.0), DVec2::new(w, 0.0), DVec2::new(w, w), DVec2::new(0.0, w)].map(to_image);
        (image, corners)
    }

    fn family() -> TagFamily {
        TagFamily::try_from(&TagFamilyKind::Tag36H11).unwrap()
    }

    /// Each of the four corner orders decodes to the id, and the printed corners come back in
    /// the printed tag's order whichever corner the quad started at.
    #[test]
    fn reads_the_id_and_the_printed_corners_in_every_rotation() {
        let fam = family();
        let (image, printed) = drawn(42, 6.0, 0.3, DVec2::new(0.3, -0.2), 0.5, 96);
        for shift in 0..4 {
            let quad: [DVec2; 4] = std::array::from_fn(|i| printed[(i + shift) % 4]);
            let tag = decode_quad(&image, &fam, quad, 2, 0.25).expect("decoded");
            assert_eq!((tag.id, tag.hamming), (42, 0), "shift {shift}");
            for (got, want) in tag.printed.iter().zip(&printed) {
                assert!(got.distance(*want) < 1e-6, "shift {shift}: {got} vs {want}");
            }
            assert!(tag.decision_margin > 30.0, "{}", tag.decision_margin);
        }
        // Counter-clockwise corners are a mirrored tag: not read as the id.
        let mirrored = [printed[0], printed[3], printed[2], printed[1]];
        assert!(decode_quad(&image, &fam, mirrored, 2, 0.25).is_none_or(|t| t.id != 42));
        // A flat gray quad reads nothing.
        let flat = GrayF { width: 96, height: 96, data: vec![120.0; 96 * 96] };
        assert!(decode_quad(&flat, &fam, printed, 2, 0.25).is_none());
    }

    /// Tags 1.4 pixels a cell: the modelled read has fewer wrong bits than the sampled read
    /// and reads every placement, where the sampled one misses some.
    #[test]
    fn the_modelled_read_reads_tags_too_small_for_point_samples() {
        let fam = family();
        let (mut sampled_ok, mut modelled_ok, mut placements) = (0, 0, 0);
        let (mut sampled_bits, mut modelled_bits) = (0, 0);
        for (i, angle) in [0.0, 0.2, 0.45, 0.7].into_iter().enumerate() {
            for j in 0..4 {
                let offset = DVec2::new(0.25 * j as f64, 0.1 + 0.2 * i as f64);
                let (image, printed) = drawn(7 + i as u32, 1.4, angle, offset, 0.6, 32);
                let tag = [DVec2::new(-1.0, -1.0), DVec2::new(1.0, -1.0), DVec2::new(1.0, 1.0), DVec2::new(-1.0, 1.0)];
                let h = homography(&tag, &printed).unwrap();
                let project = |t: DVec2| map_point(&h, t);
                let sampled = best_match(&fam, &sampled_cells(&image, &fam, &project, 0.25).unwrap()).unwrap();
                let modelled = MODEL_BLURS_PX
                    .iter()
                    .filter_map(|&b| modelled_cells(&image, &fam, printed, b))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(cells, _)| best_match(&fam, &cells).unwrap())
                    .unwrap();
                let right = |m: &Match| m.id == 7 + i as u32 && m.rotation == 0;
                sampled_ok += usize::from(right(&sampled) && sampled.hamming <= 2);
                modelled_ok += usize::from(right(&modelled) && modelled.hamming <= 2);
                sampled_bits += if right(&sampled) { sampled.hamming } else { 36 };
                modelled_bits += if right(&modelled) { modelled.hamming } else { 36 };
                placements += 1;
                // What decode_quad makes of it: the right id or nothing.
                if let Some(t) = decode_quad(&image, &fam, printed, 2, 0.25) {
                    assert_eq!(t.id, 7 + i as u32);
                }
            }
        }
        eprintln!(
            "1.4 px a cell, {placements} placements: sampled read {sampled_ok} ({sampled_bits} wrong bits), modelled \
             read {modelled_ok} ({modelled_bits})"
        );
        assert_eq!(modelled_ok, placements);
        assert!(modelled_bits < sampled_bits);
    }
}
