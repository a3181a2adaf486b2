//! What `[object]` says: the object's shape and placement, validated from the scene file's
//! table, and the mesh that specification makes. A primitive (`primitives`) or a glTF mesh
//! (`gltf`, set on the plane) is built standing around the origin, then turned by `yaw_deg`
//! about +z and moved to `position`.

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec2, DVec3};

use super::gltf::load_gltf;
use super::primitives::{box_mesh, cylinder_mesh, sphere_mesh};
use crate::error::{Error, Result};
use crate::scene::file::{LengthField, ObjectKindField, ObjectTable};
use crate::scene::mesh::Mesh;

/// The shape of the object, with the measurements its kind needs.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Extents along x, y, z.
    Box {
        size: DVec3,
    },
    Cylinder {
        radius: f64,
        height: f64,
    },
    Sphere {
        radius: f64,
    },
    /// A glTF file (.gltf or .glb), resolved relative to the scene file's folder.
    Gltf {
        path: PathBuf,
    },
}

/// What `[object]` says, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectSpec {
    pub shape: Shape,
    /// Base center on the plane (default: the marker center).
    pub position: DVec2,
    /// Turn about +z, degrees, counter-clockwise seen from above.
    pub yaw_deg: f64,
    /// `size_tolerance`: the largest relative error of the extents along the object's x, y, z
    /// (the calibrated bound adds the light shift it allows).
    pub size_tolerance: Option<DVec3>,
}

impl ObjectSpec {
    /// Validates `[object]` of scene file `file`; relative paths are taken from `dir`.
    pub fn from_table(table: &ObjectTable, file: &Path, dir: &Path) -> Result<ObjectSpec> {
        let err = |field: &str, message: String| Error::input(file, format!("object.{field}"), message);
        let length = |field: &str, value: &LengthField| value.metres().map_err(|m| err(field, m));
        let positive = |field: &str, value: Option<&LengthField>| -> Result<f64> {
            match value.map(|v| length(field, v)).transpose()? {
                None => Err(err(field, format!("missing (a {} object needs it)", kind_name(table.kind)))),
                Some(v) if v.is_finite() && v > 0.0 => Ok(v),
                Some(v) => Err(err(field, format!("must be a positive finite length, not {v}"))),
            }
        };
        let kind = table.kind.ok_or_else(|| err("kind", "missing (box, cylinder, sphere or gltf)".to_string()))?;

        // Fields another kind uses are refused, so that a scene edited from one kind to another
        // does not keep a measurement that silently means nothing.
        let used: &[&str] = match kind {
            ObjectKindField::Box => &["size"],
            ObjectKindField::Cylinder => &["radius", "height"],
            ObjectKindField::Sphere => &["radius"],
            ObjectKindField::Gltf => &["path"],
        };
        let given = [
            ("size", table.size.is_some()),
            ("radius", table.radius.is_some()),
            ("height", table.height.is_some()),
            ("path", table.path.is_some()),
        ];
        if let Some((field, _)) = given.iter().find(|(f, is_given)| *is_given && !used.contains(f)) {
            return Err(err(field, format!("not used by a {} object", kind_name(Some(kind)))));
        }

        let shape = match kind {
            ObjectKindField::Box => {
                let size =
                    table.size.as_ref().ok_or_else(|| err("size", "missing (a box object needs it)".to_string()))?;
                let size = [length("size", &size[0])?, length("size", &size[1])?, length("size", &size[2])?];
                if let Some(bad) = size.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                    return Err(err("size", format!("extents must be positive finite numbers, not {bad}")));
                }
                Shape::Box { size: DVec3::from_array(size) }
            }
            ObjectKindField::Cylinder => Shape::Cylinder {
                radius: positive("radius", table.radius.as_ref())?,
                height: positive("height", table.height.as_ref())?,
            },
            ObjectKindField::Sphere => Shape::Sphere { radius: positive("radius", table.radius.as_ref())? },
            ObjectKindField::Gltf => {
                let path =
                    table.path.as_deref().ok_or_else(|| err("path", "missing (a gltf object needs it)".to_string()))?;
                if path.trim().is_empty() {
                    return Err(err("path", "is empty".to_string()));
                }
                Shape::Gltf { path: dir.join(path) }
            }
        };

        let position = match &table.position {
            None => [0.0, 0.0],
            Some([x, y]) => [length("position", x)?, length("position", y)?],
        };
        if position.iter().any(|v| !v.is_finite()) {
            return Err(err("position", "must be two finite numbers".to_string()));
        }
        let yaw_deg = table.yaw_deg.unwrap_or(0.0);
        if !yaw_deg.is_finite() {
            return Err(err("yaw_deg", "must be a finite number".to_string()));
        }
        let size_tolerance = match table.size_tolerance {
            None => None,
            Some(field) => {
                let t = match field {
                    crate::scene::file::SizeToleranceField::All(v) => DVec3::splat(v),
                    crate::scene::file::SizeToleranceField::PerAxis(v) => DVec3::from_array(v),
                };
                if let Some(bad) = t.to_array().iter().find(|v| !(v.is_finite() && (0.0..1.0).contains(*v))) {
                    return Err(err(
                        "size_tolerance",
                        format!("relative fractions lie in [0, 1) (0.05 for ±5 %), not {bad}"),
                    ));
                }
                Some(t)
            }
        };
        Ok(ObjectSpec { shape, position: DVec2::from_array(position), yaw_deg, size_tolerance })
    }

    /// The mesh of the object placed in the marker frame. `file` (the scene file) is named in
    /// errors about the glTF file.
    pub fn build_mesh(&self, file: &Path) -> Result<Mesh> {
        let standing = match &self.shape {
            Shape::Box { size } => box_mesh(*size),
            Shape::Cylinder { radius, height } => cylinder_mesh(*radius, *height),
            Shape::Sphere { radius } => sphere_mesh(*radius),
            Shape::Gltf { path } => {
                let mesh = load_gltf(path)
                    .map_err(|message| Error::input(file, "object.path", format!("{}: {message}", path.display())))?;
                set_on_plane(mesh)
            }
        };
        Ok(turn_and_move(standing, self.yaw_deg, self.position))
    }
}

fn kind_name(kind: Option<ObjectKindField>) -> &'static str {
    match kind {
        Some(ObjectKindField::Box) => "box",
        Some(ObjectKindField::Cylinder) => "cylinder",
        Some(ObjectKindField::Sphere) => "sphere",
        Some(ObjectKindField::Gltf) => "gltf",
        None => "this",
    }
}

/// Moves a mesh so that its lowest point is on the plane and its bounding box is centered
/// over the origin.
pub fn set_on_plane(mut mesh: Mesh) -> Mesh {
    if let Some((lo, hi)) = mesh.bounds() {
        let shift = DVec3::new(-(lo.x + hi.x) * 0.5, -(lo.y + hi.y) * 0.5, -lo.z);
        for v in &mut mesh.vertices {
            *v += shift;
        }
    }
    mesh
}

/// Turns a mesh standing around the origin by `yaw_deg` about +z, then moves it to `position`.
pub fn turn_and_move(mut mesh: Mesh, yaw_deg: f64, position: DVec2) -> Mesh {
    let turn = DMat3::from_rotation_z(yaw_deg.to_radians());
    let shift = position.extend(0.0);
    for v in &mut mesh.vertices {
        *v = turn * *v + shift;
    }
    mesh
}
