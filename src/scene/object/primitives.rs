//! The primitive meshes: box, cylinder and sphere, each standing on the plane z = 0 around the
//! z axis, at the fixed resolutions the thesis's object points come from.

use std::f64::consts::PI;

use glam::DVec3;

use crate::scene::mesh::Mesh;

/// Segments around a cylinder.
pub const CYLINDER_SEGMENTS: u32 = 48;
/// Segments around a sphere (meridians).
pub const SPHERE_SEGMENTS: u32 = 24;
/// Latitude bands of a sphere, pole to pole.
pub const SPHERE_RINGS: u32 = 12;

/// A box with extents `size`, standing on z = 0, centered on the z axis: 8 vertices and
/// 12 triangles (two per face), so its object points are the thesis's 38.
pub fn box_mesh(size: DVec3) -> Mesh {
    let h = size * 0.5;
    // Vertex i has x bit 0, y bit 1, z bit 2.
    let vertices = (0..8u32)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { 0.0 } else { size.z },
            )
        })
        .collect();
    // Each face's corners counter-clockwise seen from outside.
    let faces = [
        [0, 2, 3, 1], // bottom, -z
        [4, 5, 7, 6], // top, +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    let triangles = faces.iter().flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]]).collect();
    Mesh { vertices, triangles }
}

/// Triangles of the side band between two rims of `segments` vertices starting at `lower` and
/// `upper`, both counter-clockwise seen from above.
pub(super) fn band(lower: u32, upper: u32, segments: u32, triangles: &mut Vec<[u32; 3]>) {
    for j in 0..segments {
        let k = (j + 1) % segments;
        let (a, b, c, d) = (lower + j, lower + k, upper + k, upper + j);
        triangles.push([a, b, c]);
        triangles.push([a, c, d]);
    }
}

/// The rim of `segments` vertices of radius `radius` at height `z`, counter-clockwise from +x.
fn rim(radius: f64, z: f64, segments: u32) -> impl Iterator<Item = DVec3> {
    (0..segments).map(move |j| {
        let theta = 2.0 * PI * j as f64 / segments as f64;
        DVec3::new(radius * theta.cos(), radius * theta.sin(), z)
    })
}

/// A cylinder of `radius` and `height` standing on z = 0 around the z axis, 48 segments. The
/// caps are triangle fans from the first rim vertex (no center vertex: the object points stay
/// those of the surface the thesis uses).
pub fn cylinder_mesh(radius: f64, height: f64) -> Mesh {
    let n = CYLINDER_SEGMENTS;
    let vertices: Vec<DVec3> = rim(radius, 0.0, n).chain(rim(radius, height, n)).collect();
    let mut triangles = Vec::new();
    band(0, n, n, &mut triangles);
    for j in 1..n - 1 {
        triangles.push([0, j + 1, j]); // bottom, facing -z
        triangles.push([n, n + j, n + j + 1]); // top, facing +z
    }
    Mesh { vertices, triangles }
}

/// A UV sphere of `radius` resting on z = 0 (center at z = radius): 24 segments × 12 rings,
/// the poles single vertices.
pub fn sphere_mesh(radius: f64) -> Mesh {
    let (n, rings) = (SPHERE_SEGMENTS, SPHERE_RINGS);
    let mut vertices = vec![DVec3::ZERO]; // the lowest point, on the plane
    for i in 1..rings {
        // Polar angle from the bottom pole.
        let phi = PI * i as f64 / rings as f64;
        vertices.extend(rim(radius * phi.sin(), radius * (1.0 - phi.cos()), n));
    }
    let top = vertices.len() as u32;
    vertices.push(DVec3::new(0.0, 0.0, 2.0 * radius));

    let ring = |i: u32| 1 + (i - 1) * n; // first vertex of ring i = 1..rings-1
    let mut triangles = Vec::new();
    for j in 0..n {
        let k = (j + 1) % n;
        triangles.push([0, ring(1) + k, ring(1) + j]);
    }
    for i in 1..rings - 1 {
        band(ring(i), ring(i + 1), n, &mut triangles);
    }
    let last = ring(rings - 1);
    for j in 0..n {
        let k = (j + 1) % n;
        triangles.push([top, last + j, last + k]);
    }
    Mesh { vertices, triangles }
}
