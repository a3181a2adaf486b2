//! The CPU reference scorer. Geometry in f64; per direction the work is proportional to the
//! rows the shadow covers, not to the image: the shadow polygon is built in the plane, clipped
//! to the camera's view, and each covered row is counted with two prefix-sum lookups.

use glam::{DMat3, DVec2, DVec3};
use rayon::prelude::*;

use super::raster::{clip_to_image, convex_hull, dehomogenize, scaled_shadow_point, scan_convex, RowBounds};
use super::{Counts, Scorer};
use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;

/// How the object's shadow outline is formed.
#[derive(Debug, Clone)]
pub(super) enum Silhouette {
    /// Convex mesh: the shadow is the convex hull of the projected vertices.
    ConvexHull { vertices: Vec<DVec3> },
    /// Any other mesh: the union of the projected triangles. For a closed, consistently
    /// oriented mesh only the triangles facing the light are needed (their shadows already
    /// cover the whole shadow), so `normals` holds outward normals for culling.
    TriangleUnion { triangles: Vec<[DVec3; 3]>, normals: Option<Vec<DVec3>> },
}

/// An edge of a closed mesh between triangle `left`, where it runs a → b, and `right`, where
/// it runs b → a. It is on the shadow's outline when exactly one of them faces the light.
#[derive(Debug, Clone, Copy)]
pub(super) struct MeshEdge {
    a: u32,
    b: u32,
    left: u32,
    right: u32,
}

/// The outline of a closed mesh's shadow, for the fast non-convex path.
#[derive(Debug, Clone)]
pub(super) struct Outline {
    vertices: Vec<DVec3>,
    edges: Vec<MeshEdge>,
    normals: Vec<DVec3>,
}

/// Convex meshes with more vertices than this scan their outline instead of sorting every
/// projected vertex for a hull (a UV sphere has hundreds).
const HULL_MAX_VERTICES: usize = 32;

/// Scratch buffers of one worker thread, reused across directions.
#[derive(Default)]
struct Scratch {
    ground: Vec<DVec2>,
    hull: Vec<DVec2>,
    poly: Vec<DVec3>,
    clip: Vec<DVec3>,
    pixels: Vec<DVec2>,
    bounds: RowBounds,
    coverage: Coverage,
    facing: Vec<bool>,
    projected: Vec<DVec2>,
    crossings: Vec<(u32, f64, i32)>,
}

/// The union of a non-convex shadow's triangles as a bitmap, one bit per pixel, with the words
/// each row touched, so clearing and counting cost only what the shadow covers.
#[derive(Default)]
struct Coverage {
    bits: Vec<u64>,
    /// Per row, the touched word range [lo, hi); lo > hi-ish sentinel when untouched.
    word_lo: Vec<u32>,
    word_hi: Vec<u32>,
    rows: Vec<u32>,
}

impl Coverage {
    fn ensure(&mut self, words_per_row: usize, height: usize) {
        if self.bits.len() != words_per_row * height {
            self.bits = vec![0; words_per_row * height];
            self.word_lo = vec![u32::MAX; height];
            self.word_hi = vec![0; height];
            self.rows.clear();
        }
    }

    /// Sets the bits of pixels x0..x1 of `row`.
    fn set_span(&mut self, words_per_row: usize, row: usize, x0: u32, x1: u32) {
        let (w0, w1) = ((x0 / 64) as usize, ((x1 - 1) / 64) as usize);
        if self.word_lo[row] == u32::MAX {
            self.rows.push(row as u32);
        }
        self.word_lo[row] = self.word_lo[row].min(w0 as u32);
        self.word_hi[row] = self.word_hi[row].max(w1 as u32 + 1);
        let base = row * words_per_row;
        let first = !0u64 << (x0 % 64);
        let last = !0u64 >> (63 - (x1 - 1) % 64);
        if w0 == w1 {
            self.bits[base + w0] |= first & last;
        } else {
            self.bits[base + w0] |= first;
            self.bits[base + w0 + 1..base + w1].fill(!0);
            self.bits[base + w1] |= last;
        }
    }
}

/// Scores directions against one mask M for one camera and object.
pub struct CpuScorer {
    pub(super) width: u32,
    pub(super) height: u32,
    /// Plane point (x, y, w) → homogeneous mask pixel: K [r1 r2 t].
    pub(super) homography: DMat3,
    pub(super) silhouette: Silhouette,
    /// Per row, `width + 1` running counts of pixels not covered by the object's own image.
    pub(super) prefix_visible: Vec<u32>,
    /// Per row, running counts of mask pixels not covered by the object's own image.
    pub(super) prefix_hit: Vec<u32>,
    pub(super) mask_pixels: u32,
    pub(super) object_image: Vec<bool>,
    /// Bitsets (64 pixels a word, rows padded to whole words) of M ∧ ¬object and of ¬object,
    /// for the non-convex scorer's popcounts.
    /// Closed non-convex meshes: the mesh's edges, for scanning the shadow's outline.
    pub(super) outline: Option<Outline>,
    pub(super) hit_bits: Vec<u64>,
    pub(super) visible_bits: Vec<u64>,
}

impl CpuScorer {
    /// Prepares everything that does not depend on the light: the object's own image (which
    /// hides its shadow), and the prefix sums of M and of the visible area. `camera` must be in
    /// the mask's pixels (see `Camera::cropped`) and `mask` row-major `width × height`.
    pub fn new(camera: &Camera, mesh: &Mesh, mask: &[bool]) -> CpuScorer {
        let (width, height) = (camera.width, camera.height);
        assert_eq!(mask.len(), (width * height) as usize, "mask and camera sizes differ");
        let object_image = object_image(camera, mesh);
        let stride = width as usize + 1;
        let mut prefix_visible = vec![0u32; stride * height as usize];
        let mut prefix_hit = vec![0u32; stride * height as usize];
        for y in 0..height as usize {
            let (mut vis, mut hit) = (0u32, 0u32);
            for x in 0..width as usize {
                let i = y * width as usize + x;
                if !object_image[i] {
                    vis += 1;
                    hit += mask[i] as u32;
                }
                prefix_visible[y * stride + x + 1] = vis;
                prefix_hit[y * stride + x + 1] = hit;
            }
        }
        let wpr = (width as usize).div_ceil(64);
        let mut hit_bits = vec![0u64; wpr * height as usize];
        let mut visible_bits = vec![0u64; wpr * height as usize];
        for y in 0..height as usize {
            for x in 0..width as usize {
                let i = y * width as usize + x;
                let bit = 1u64 << (x % 64);
                if !object_image[i] {
                    visible_bits[y * wpr + x / 64] |= bit;
                    if mask[i] {
                        hit_bits[y * wpr + x / 64] |= bit;
                    }
                }
            }
        }
        let silhouette = if mesh.is_convex() {
            Silhouette::ConvexHull { vertices: mesh.vertices.clone() }
        } else {
            let triangles: Vec<[DVec3; 3]> = (0..mesh.triangles.len()).map(|t| mesh.triangle(t)).collect();
            let normals = mesh.outward_normals();
            Silhouette::TriangleUnion { triangles, normals }
        };
        let wants_outline = match &silhouette {
            Silhouette::TriangleUnion { normals, .. } => normals.is_some(),
            Silhouette::ConvexHull { vertices } => vertices.len() > HULL_MAX_VERTICES,
        };
        let outline = if wants_outline {
            match (mesh_edges(mesh), mesh.outward_normals()) {
                (Some(edges), Some(normals)) => Some(Outline { vertices: mesh.vertices.clone(), edges, normals }),
                _ => None,
            }
        } else {
            None
        };
        CpuScorer {
            width,
            height,
            homography: camera.plane_homography(),
            silhouette,
            prefix_visible,
            prefix_hit,
            mask_pixels: mask.iter().filter(|&&m| m).count() as u32,
            object_image,
            outline,
            hit_bits,
            visible_bits,
        }
    }

    /// The mask's width and height, pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Number of shadow pixels in M.
    pub fn mask_pixels(&self) -> u32 {
        self.mask_pixels
    }

    /// The object's own image (row-major), where its shadow is hidden.
    pub fn object_image(&self) -> &[bool] {
        &self.object_image
    }

    /// Counts for one direction.
    pub fn score(&self, light: DVec3) -> Counts {
        self.score_with(light, &mut Scratch::default())
    }

    /// The visible shadow S(v) as a row-major bitmap (for overlays, synthetic masks, tests).
    pub fn visible_shadow(&self, light: DVec3) -> Vec<bool> {
        let w = self.width as usize;
        let mut out = vec![false; w * self.height as usize];
        self.shadow_spans(light, &mut Scratch::default(), |row, x0, x1| {
            for x in x0 as usize..x1 as usize {
                let i = row * w + x;
                out[i] = !self.object_image[i];
            }
        });
        out
    }

    /// The shadow cast on the plane as the camera would see it without the object in the way
    /// (S(v) plus the part the object hides), row-major.
    pub fn cast_shadow(&self, light: DVec3) -> Vec<bool> {
        let w = self.width as usize;
        let mut out = vec![false; w * self.height as usize];
        self.shadow_spans(light, &mut Scratch::default(), |row, x0, x1| {
            out[row * w + x0 as usize..row * w + x1 as usize].fill(true);
        });
        out
    }

    /// The outline of the shadow cast on the plane (the part the object hides included) as a
    /// polygon in pixel coordinates (pixel (i, j) covers [i, i + 1) × [j, j + 1)), clipped to
    /// the image, counter-clockwise or clockwise as it falls: the convex hull of the vertices'
    /// shadows. For a convex object it is the shadow's exact outline; for any other it encloses
    /// the shadow (the photo route uses it only to find the light coarsely). Empty when the
    /// light casts no shadow in view.
    pub fn shadow_outline(&self, light: DVec3) -> Vec<DVec2> {
        if !(light.is_finite() && light.z > 1e-12) {
            return Vec::new();
        }
        let light = light.normalize();
        let vertices: &[DVec3] = match &self.silhouette {
            Silhouette::ConvexHull { vertices } => vertices,
            Silhouette::TriangleUnion { triangles, .. } => {
                let points: Vec<DVec3> = triangles.iter().flatten().copied().collect();
                return self.hull_outline(&points, light);
            }
        };
        self.hull_outline(vertices, light)
    }

    fn hull_outline(&self, points: &[DVec3], light: DVec3) -> Vec<DVec2> {
        let mut s = Scratch::default();
        s.ground.extend(points.iter().map(|p| scaled_shadow_point(*p, light)));
        convex_hull(&mut s.ground, &mut s.hull);
        s.poly.extend(s.hull.iter().map(|g| self.homography * DVec3::new(g.x, g.y, light.z)));
        clip_to_image(&mut s.poly, &mut s.clip, self.width as f64, self.height as f64);
        dehomogenize(&s.poly, &mut s.pixels);
        s.pixels
    }

    fn score_with(&self, light: DVec3, scratch: &mut Scratch) -> Counts {
        let stride = self.width as usize + 1;
        let (mut tp, mut visible) = (0u32, 0u32);
        let mut count = |row: usize, x0: u32, x1: u32| {
            let base = row * stride;
            tp += self.prefix_hit[base + x1 as usize] - self.prefix_hit[base + x0 as usize];
            visible += self.prefix_visible[base + x1 as usize] - self.prefix_visible[base + x0 as usize];
        };
        if matches!(self.silhouette, Silhouette::TriangleUnion { .. }) {
            if !self.outline_spans(light, scratch, &mut count) {
                return self.score_union(light, scratch);
            }
        } else {
            self.shadow_spans(light, scratch, count);
        }
        Counts { tp, fp: visible - tp, fn_: self.mask_pixels - tp }
    }

    /// Emits disjoint row spans (row, x0, x1) covering the shadow's image on the plane,
    /// before the object's own image is taken out.
    fn shadow_spans(&self, light: DVec3, s: &mut Scratch, mut emit: impl FnMut(usize, u32, u32)) {
        // Below ~1e-12 the shadow is a sliver at the horizon; no shadow on the upper side at all
        // for z ≤ 0. Non-finite input never reaches the geometry.
        let casts_shadow = light.is_finite() && light.z > 1e-12;
        if !casts_shadow {
            return;
        }
        let light = light.normalize();
        match &self.silhouette {
            Silhouette::ConvexHull { vertices } => {
                if self.outline_spans(light, s, &mut emit) {
                    return;
                }
                s.ground.clear();
                s.ground.extend(vertices.iter().map(|p| scaled_shadow_point(*p, light)));
                convex_hull(&mut s.ground, &mut s.hull);
                let hull = std::mem::take(&mut s.hull);
                self.rasterize_ground_polygon(&hull, light.z, s, &mut emit);
                s.hull = hull;
            }
            Silhouette::TriangleUnion { .. } => {
                if self.outline_spans(light, s, &mut emit) {
                    return;
                }
                self.union_coverage(light, s);
                let wpr = self.words_per_row();
                let cov = &mut s.coverage;
                cov.rows.sort_unstable();
                for &row in &cov.rows {
                    let row = row as usize;
                    let (lo, hi) = (cov.word_lo[row] as usize, cov.word_hi[row] as usize);
                    let words = &mut cov.bits[row * wpr + lo..row * wpr + hi];
                    // Runs of set bits become spans.
                    let mut run: Option<u32> = None;
                    for (k, word) in words.iter_mut().enumerate() {
                        for bit in 0..64 {
                            let x = ((lo + k) * 64 + bit) as u32;
                            let on = *word >> bit & 1 == 1;
                            match (on, run) {
                                (true, None) => run = Some(x),
                                (false, Some(start)) => {
                                    emit(row, start, x);
                                    run = None;
                                }
                                _ => {}
                            }
                        }
                        *word = 0;
                    }
                    if let Some(start) = run {
                        emit(row, start, ((hi * 64) as u32).min(self.width));
                    }
                    cov.word_lo[row] = u32::MAX;
                    cov.word_hi[row] = 0;
                }
                cov.rows.clear();
            }
        }
    }

    /// The fast non-convex path: for a closed mesh, the shadow is where the projected outline
    /// (the edges between a light-facing and a back-facing triangle, oriented as in the facing
    /// one) winds around a pixel center a nonzero number of times — the count of facing
    /// triangles over it. Each row then costs a sort of its few crossings and prefix-sum
    /// lookups. Returns false, having emitted nothing, when the mesh is not closed or part of
    /// the shadow lies behind or beside the camera's view (the outline would need clipping);
    /// the triangle union handles those.
    fn outline_spans(&self, light: DVec3, s: &mut Scratch, emit: &mut impl FnMut(usize, u32, u32)) -> bool {
        let Some(outline) = &self.outline else {
            return false;
        };
        let normals = &outline.normals;
        let casts_shadow = light.is_finite() && light.z > 1e-12;
        if !casts_shadow {
            return true; // no shadow: nothing to emit
        }
        let light = light.normalize();
        // Projected coordinates this far out would lose the pixel's precision.
        const FAR: f64 = 1e7;
        s.projected.clear();
        for p in &outline.vertices {
            let g = scaled_shadow_point(*p, light);
            let h = self.homography * DVec3::new(g.x, g.y, light.z);
            if !(h.z > 0.0) {
                return false;
            }
            let q = DVec2::new(h.x / h.z, h.y / h.z);
            if !(q.x.abs() < FAR && q.y.abs() < FAR) {
                return false;
            }
            s.projected.push(q);
        }
        s.facing.clear();
        s.facing.extend(normals.iter().map(|n| n.dot(light) > 0.0));
        s.crossings.clear();
        let height = self.height as i64;
        for e in &outline.edges {
            let (fl, fr) = (s.facing[e.left as usize], s.facing[e.right as usize]);
            if fl == fr {
                continue;
            }
            // Oriented as in the facing triangle.
            let (a, b) = if fl { (e.a, e.b) } else { (e.b, e.a) };
            let (pa, pb) = (s.projected[a as usize], s.projected[b as usize]);
            if pa.y == pb.y {
                continue;
            }
            let (top, bottom, dir) = if pa.y < pb.y { (pa, pb, 1) } else { (pb, pa, -1) };
            // Rows whose center yc satisfies top.y ≤ yc < bottom.y, as in `scan_convex`.
            let first = ((top.y - 0.5).ceil() as i64).max(0);
            let last = ((bottom.y - 0.5).ceil() as i64).min(height);
            let slope = (bottom.x - top.x) / (bottom.y - top.y);
            for row in first..last {
                let yc = row as f64 + 0.5;
                s.crossings.push((row as u32, top.x + (yc - top.y) * slope, dir));
            }
        }
        s.crossings.sort_unstable_by(|p, q| p.0.cmp(&q.0).then(p.1.total_cmp(&q.1)));
        let w = self.width as f64;
        let mut winding = 0;
        let mut start = 0.0;
        for &(row, x, dir) in &s.crossings {
            let before = winding;
            winding += dir;
            if before == 0 && winding != 0 {
                start = x;
            } else if before != 0 && winding == 0 {
                // Columns whose centers satisfy start ≤ x + 0.5 < x_end.
                let x0 = (start - 0.5).ceil().clamp(0.0, w) as u32;
                let x1 = (x - 0.5).ceil().clamp(0.0, w) as u32;
                if x1 > x0 {
                    emit(row as usize, x0, x1);
                }
            }
        }
        true
    }

    fn words_per_row(&self) -> usize {
        (self.width as usize).div_ceil(64)
    }

    /// Fills `s.coverage` with the union of the light-facing triangles' shadows.
    fn union_coverage(&self, light: DVec3, s: &mut Scratch) {
        let Silhouette::TriangleUnion { triangles, normals } = &self.silhouette else { return };
        let wpr = self.words_per_row();
        s.coverage.ensure(wpr, self.height as usize);
        let casts_shadow = light.is_finite() && light.z > 1e-12;
        if !casts_shadow {
            return;
        }
        let light = light.normalize();
        let mut tri = [DVec2::ZERO; 3];
        let mut coverage = std::mem::take(&mut s.coverage);
        for (t, corners) in triangles.iter().enumerate() {
            if let Some(normals) = normals {
                if normals[t].dot(light) <= 0.0 {
                    continue; // faces away from the light: covered by the front faces
                }
            }
            for (k, p) in corners.iter().enumerate() {
                tri[k] = scaled_shadow_point(*p, light);
            }
            self.rasterize_ground_polygon(&tri, light.z, s, &mut |row, x0, x1| coverage.set_span(wpr, row, x0, x1));
        }
        s.coverage = coverage;
    }

    /// Counts for a non-convex shadow: popcounts of the union bitmap against bitsets of M and
    /// of the visible area, clearing the bitmap as it goes.
    fn score_union(&self, light: DVec3, s: &mut Scratch) -> Counts {
        self.union_coverage(light, s);
        let wpr = self.words_per_row();
        let cov = &mut s.coverage;
        let (mut tp, mut visible) = (0u32, 0u32);
        for &row in &cov.rows {
            let row = row as usize;
            let (lo, hi) = (row * wpr + cov.word_lo[row] as usize, row * wpr + cov.word_hi[row] as usize);
            for i in lo..hi {
                let c = cov.bits[i];
                tp += (c & self.hit_bits[i]).count_ones();
                visible += (c & self.visible_bits[i]).count_ones();
                cov.bits[i] = 0;
            }
            cov.word_lo[row] = u32::MAX;
            cov.word_hi[row] = 0;
        }
        cov.rows.clear();
        Counts { tp, fp: visible - tp, fn_: self.mask_pixels - tp }
    }

    /// Rasterizes a convex polygon of the plane given in homogeneous plane coordinates
    /// (x, y, w) with the same w for every vertex.
    fn rasterize_ground_polygon(
        &self,
        ground: &[DVec2],
        w: f64,
        s: &mut Scratch,
        emit: &mut impl FnMut(usize, u32, u32),
    ) {
        s.poly.clear();
        s.poly.extend(ground.iter().map(|g| self.homography * DVec3::new(g.x, g.y, w)));
        clip_to_image(&mut s.poly, &mut s.clip, self.width as f64, self.height as f64);
        dehomogenize(&s.poly, &mut s.pixels);
        scan_convex(&s.pixels, self.width, self.height, &mut s.bounds, |r, a, b| emit(r, a, b));
    }
}

impl Scorer for CpuScorer {
    fn name(&self) -> &'static str {
        "cpu"
    }

    fn score_batch(&self, directions: &[DVec3]) -> crate::Result<Vec<Counts>> {
        let mut out = Vec::with_capacity(directions.len());
        directions
            .par_iter()
            .with_min_len(64)
            .map_init(Scratch::default, |s, v| self.score_with(*v, s))
            .collect_into_vec(&mut out);
        Ok(out)
    }
}

/// The object's own image: the union of its projected triangles, each clipped to the view.
fn object_image(camera: &Camera, mesh: &Mesh) -> Vec<bool> {
    let (w, h) = (camera.width, camera.height);
    let mut image = vec![false; (w * h) as usize];
    let mut s = Scratch::default();
    for t in 0..mesh.triangles.len() {
        s.poly.clear();
        s.poly.extend(mesh.triangle(t).iter().map(|p| camera.k * camera.to_camera(*p)));
        clip_to_image(&mut s.poly, &mut s.clip, w as f64, h as f64);
        dehomogenize(&s.poly, &mut s.pixels);
        scan_convex(&s.pixels, w, h, &mut s.bounds, |row, x0, x1| {
            image[row * w as usize + x0 as usize..row * w as usize + x1 as usize].fill(true);
        });
    }
    image
}

/// Every undirected edge of a closed, consistently oriented mesh with its two triangles;
/// `None` if an edge has other than one triangle on each side.
fn mesh_edges(mesh: &Mesh) -> Option<Vec<MeshEdge>> {
    use std::collections::HashMap;
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            if directed.insert((tri[k], tri[(k + 1) % 3]), t as u32).is_some() {
                return None;
            }
        }
    }
    let mut edges = Vec::new();
    for (&(a, b), &left) in &directed {
        let right = *directed.get(&(b, a))?;
        if a < b {
            edges.push(MeshEdge { a, b, left, right });
        }
    }
    edges.sort_unstable_by_key(|e| (e.a, e.b)); // deterministic order
    Some(edges)
}

/// The photo mask's single route asks the scorer for the object's shadow (`mask::photo_single`).
impl crate::mask::photo_single::ShadowGeometry for CpuScorer {
    fn outline(&self, light: DVec3) -> Vec<DVec2> {
        self.shadow_outline(light)
    }

    fn cast(&self, light: DVec3) -> Vec<bool> {
        self.cast_shadow(light)
    }
}
