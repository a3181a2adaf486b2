//! The objects of a set: the shipped L-shaped block (the non-convex object, a glTF file),
//! drawing the measurements of each kind, and the object's specification as a scene file gives
//! it.

use std::path::Path;

use glam::{DVec2, DVec3};

use super::options::ObjectKind;
use super::records::ObjectRecord;
use crate::base::SplitMix64;
use crate::scene::mesh::Mesh;
use crate::scene::{ObjectSpec, Shape};

/// The shipped non-convex object, `assets/objects/l_block.gltf`: an L-shaped block (a step),
/// [`l_block_mesh`] written once by `scene::object::write_gltf` (1.6 kB, the buffer embedded).
/// The test `shipped_l_block_is_l_block_mesh` checks the file is exactly that, and rewrites it
/// with `UMBRA_WRITE_ASSETS=1 cargo test --release --test synth shipped_l_block`. Embedded in
/// the binary, and copied into every scene folder that uses it, so a set is self-contained.
pub const L_BLOCK_GLTF: &[u8] = include_bytes!("../../assets/objects/l_block.gltf");
/// Its file name in a scene folder.
pub const L_BLOCK_FILE: &str = "l_block.gltf";

/// The L-shaped block, marker frame, standing on z = 0: an L profile in the x–z plane — a slab
/// 1.0 long and 0.4 high with a column 0.4 wide rising to 1.0 at its −x end — extruded 0.6
/// along y, centered on the origin. 12 vertices, 20 triangles, closed, outward winding.
pub fn l_block_mesh() -> Mesh {
    let profile = [(-0.5, 0.0), (0.5, 0.0), (0.5, 0.4), (-0.1, 0.4), (-0.1, 1.0), (-0.5, 1.0)];
    let (front, back) = (-0.3, 0.3);
    let n = profile.len() as u32;
    let mut vertices: Vec<DVec3> = profile.iter().map(|&(x, z)| DVec3::new(x, front, z)).collect();
    vertices.extend(profile.iter().map(|&(x, z)| DVec3::new(x, back, z)));
    let mut triangles = Vec::new();
    // The profile is counter-clockwise seen from −y, so the front cap faces −y as is. The fan
    // from vertex 0 covers the L: vertex 0 sees the whole profile.
    for k in 1..n - 1 {
        triangles.push([0, k, k + 1]);
        triangles.push([n, n + k + 1, n + k]);
    }
    for a in 0..n {
        let b = (a + 1) % n;
        triangles.push([a, n + a, n + b]);
        triangles.push([a, n + b, b]);
    }
    Mesh { vertices, triangles }
}

/// `v` rounded to a multiple of `step`.
fn round_to(v: f64, step: f64) -> f64 {
    (v / step).round() * step
}

/// The object of a scene holding `kind`: its measurements, rounded to 0.001, and its yaw, rounded
/// to 0.1°.
pub(super) fn draw_object(kind: ObjectKind, rng: &mut SplitMix64) -> ObjectRecord {
    let r3 = |v: f64| round_to(v, 0.001);
    let yaw_deg = round_to(rng.range(0.0, 360.0), 0.1);
    let mut o = ObjectRecord { kind, size: None, radius: None, height: None, path: None, yaw_deg };
    match kind {
        ObjectKind::Cube => o.size = Some([1.0, 1.0, 1.0]),
        ObjectKind::Box => {
            o.size = Some([r3(rng.range(0.35, 1.2)), r3(rng.range(0.35, 1.2)), r3(rng.range(0.3, 1.6))]);
        }
        ObjectKind::Cylinder => {
            o.radius = Some(r3(rng.range(0.2, 0.55)));
            o.height = Some(r3(rng.range(0.4, 1.5)));
        }
        ObjectKind::Sphere => o.radius = Some(r3(rng.range(0.25, 0.6))),
        ObjectKind::Gltf => o.path = Some(L_BLOCK_FILE.to_string()),
    }
    o
}

/// The object's specification as the scene file gives it (the glTF in `dir`).
pub(super) fn object_spec(o: &ObjectRecord, dir: &Path) -> ObjectSpec {
    let shape = match o.kind {
        ObjectKind::Cube | ObjectKind::Box => Shape::Box { size: DVec3::from_array(o.size.unwrap_or([1.0; 3])) },
        ObjectKind::Cylinder => Shape::Cylinder { radius: o.radius.unwrap_or(0.5), height: o.height.unwrap_or(1.0) },
        ObjectKind::Sphere => Shape::Sphere { radius: o.radius.unwrap_or(0.5) },
        ObjectKind::Gltf => Shape::Gltf { path: dir.join(o.path.as_deref().unwrap_or(L_BLOCK_FILE)) },
    };
    ObjectSpec { shape, position: DVec2::ZERO, yaw_deg: o.yaw_deg, size_tolerance: None }
}
