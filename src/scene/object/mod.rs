//! The object standing on the marker: its specification as the scene file gives it, and the
//! triangle mesh placed in the marker frame (z up, standing on the plane z = 0).
//!
//! Primitives are built standing on the plane around the origin; glTF meshes are converted from
//! glTF's Y-up axes, welded and set on the plane. Then every kind is turned by `yaw_deg` about
//! +z and moved to `position`. All meshes have outward, counter-clockwise winding, so the
//! signed volume is positive and face normals point out (the scorer and the app rely on it).
//!
//! The rooms: `spec` (what `[object]` says, validated, and the placed mesh it makes),
//! `primitives` (the box, cylinder and sphere meshes) and `gltf` (reading glTF meshes in,
//! writing meshes out). Everything is re-exported here, so users name `scene::object::X`.

mod gltf;
mod primitives;
mod spec;

pub use self::gltf::{gltf_document, load_gltf, weld, write_gltf};
pub use self::primitives::{box_mesh, cylinder_mesh, sphere_mesh, CYLINDER_SEGMENTS, SPHERE_RINGS, SPHERE_SEGMENTS};
pub use self::spec::{set_on_plane, turn_and_move, ObjectSpec, Shape};

#[cfg(test)]
mod tests;
