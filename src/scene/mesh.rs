//! A triangle mesh in the marker frame (z up, the plane is z = 0), and the object points A.

use glam::DVec3;

/// A triangle mesh in marker coordinates. Triangles index `vertices`.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// Outward face normals (length = twice the area) when the mesh is closed and consistently oriented (every directed edge
    /// appears once and its reverse once); `None` otherwise, and then no triangle is culled.
    pub fn outward_normals(&self) -> Option<Vec<DVec3>> {
        use std::collections::HashMap;
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for tri in &self.triangles {
            for k in 0..3 {
                *edges.entry((tri[k], tri[(k + 1) % 3])).or_default() += 1;
            }
        }
        let closed = edges.iter().all(|(&(a, b), &count)| count == 1 && edges.get(&(b, a)) == Some(&1));
        if !closed {
            return None;
        }
        let normals: Vec<DVec3> = (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle(t);
                (b - a).cross(c - a)
            })
            .collect();
        // Signed volume tells whether the consistent orientation points outward.
        let volume: f64 = (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle(t);
                a.dot(b.cross(c))
            })
            .sum();
        let sign = if volume < 0.0 { -1.0 } else { 1.0 };
        Some(normals.into_iter().map(|n| n * sign).collect())
    }

    /// The triangle's three corners.
    pub fn triangle(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]]
    }

    /// Axis-aligned bounds (min, max); `None` for a mesh without vertices.
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let first = *self.vertices.first()?;
        Some(self.vertices.iter().fold((first, first), |(lo, hi), v| (lo.min(*v), hi.max(*v))))
    }

    /// True when the mesh is convex: every vertex lies on the inner side of the plane of every
    /// (non-degenerate) triangle, within a tolerance relative to the mesh's size. Convex meshes
    /// cast the convex hull of their projected vertices; others need the union of triangles.
    pub fn is_convex(&self) -> bool {
        let Some((lo, hi)) = self.bounds() else { return true };
        let tol = 1e-9 * (hi - lo).length().max(1e-12);
        // Orientation-free: for each face plane, all vertices must lie on one side.
        self.triangles.iter().enumerate().all(|(t, _)| {
            let [a, b, c] = self.triangle(t);
            let n = (b - a).cross(c - a);
            let len = n.length();
            if len <= 1e-300 {
                return true;
            }
            let n = n / len;
            let (mut neg, mut pos) = (false, false);
            for v in &self.vertices {
                let d = n.dot(*v - a);
                if d > tol {
                    pos = true;
                } else if d < -tol {
                    neg = true;
                }
            }
            !(neg && pos)
        })
    }

    /// Object points A (thesis 4.2.1, docs/conventions.md): the vertices, the midpoints of the triangles'
    /// edges and the triangles' centroids, without duplicates, in that order (first occurrence
    /// wins). A box of 12 triangles gives 8 + 18 + 12 = 38 points.
    pub fn object_points(&self) -> Vec<DVec3> {
        let mut points: Vec<DVec3> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let size = self.bounds().map_or(1.0, |(lo, hi)| (hi - lo).max_element());
        let step = if size.is_finite() && size > 0.0 { 1e-9 * size.min(1.0) } else { 1e-9 };
        let mut push = |p: DVec3, points: &mut Vec<DVec3>| {
            // Quantize to merge points that are equal up to rounding: steps of 1e-9 of the
            // mesh's size for meshes smaller than one unit, so tiny meshes keep their
            // points too. The key is the rounded value's bits, not an integer cast: `as i64`
            // saturates beyond 9.2e18 steps and would merge every point of a huge mesh into one
            // (`+ 0.0` makes −0 and 0 equal).
            let q = |x: f64| ((x / step).round() + 0.0).to_bits();
            let key = (q(p.x), q(p.y), q(p.z));
            if seen.insert(key) {
                points.push(p);
            }
        };
        for v in &self.vertices {
            push(*v, &mut points);
        }
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.triangle(t);
            for (p, q) in [(a, b), (b, c), (c, a)] {
                push((p + q) * 0.5, &mut points);
            }
        }
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.triangle(t);
            push((a + b + c) / 3.0, &mut points);
        }
        points
    }
}
