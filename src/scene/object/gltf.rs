//! glTF files (.gltf or .glb): reading their triangles into the marker frame (converted from
//! glTF's Y-up axes, node transforms applied, welded), and writing a mesh, optionally with a
//! light, as a self-contained .gltf file.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::{DMat3, DMat4, DVec3};

use crate::error::{Error, Result};
use crate::scene::mesh::Mesh;

/// glTF (x, y, z) → marker frame (x, −z, y): glTF is Y-up, the marker frame is Z-up. A proper
/// rotation, so windings keep their sense.
fn gltf_to_marker(p: DVec3) -> DVec3 {
    DVec3::new(p.x, -p.z, p.y)
}

/// Marker frame (x, y, z) → glTF (x, z, −y), the inverse of `gltf_to_marker`.
pub(super) fn marker_to_gltf(p: DVec3) -> DVec3 {
    DVec3::new(p.x, p.z, -p.y)
}

/// Reads every triangle of a glTF file (.gltf or .glb) into the marker frame, welded, not yet
/// placed. The error is a plain message; the caller names the file and field.
///
/// Walks the default scene (else the first scene, else every mesh untransformed) applying node
/// transforms. Only primitives in Triangles mode count; points, lines, strips and fans are
/// skipped. The gltf crate reads accessors from untrusted offsets; a panic inside it is caught
/// and reported like any other malformed file.
pub fn load_gltf(path: &Path) -> std::result::Result<Mesh, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let read = std::panic::catch_unwind(|| read_gltf_triangles(&bytes, base));
    let (vertices, triangles) = read.unwrap_or_else(|_| Err("malformed glTF data".to_string()))?;
    let read = triangles.len();
    let mesh = weld(Mesh { vertices, triangles });
    if mesh.triangles.is_empty() {
        return Err(if read == 0 {
            "contains no triangles (no mesh, or no primitive in Triangles mode with positions)".to_string()
        } else {
            format!(
                "contains no triangles of non-zero size: all {read} collapse when coincident vertices (within \
                 1e-9 of the mesh's size; positions are f32 in glTF) are merged"
            )
        });
    }
    Ok(mesh)
}

type Triangles = (Vec<DVec3>, Vec<[u32; 3]>);

fn read_gltf_triangles(bytes: &[u8], base: &Path) -> std::result::Result<Triangles, String> {
    let invalid = |e: gltf::Error| format!("not a valid glTF file: {e}");
    let gltf = gltf::Gltf::from_slice_without_validation(bytes).map_err(invalid)?;
    // gltf-json's validation indexes the accessors with a primitive's POSITION index unchecked
    // (it panics on an index past them; found by fuzzing): check those first.
    let blob = gltf.blob;
    let json = gltf.document.into_json();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            for (semantic, accessor) in &primitive.attributes {
                if accessor.value() >= json.accessors.len() {
                    return Err(format!(
                        "not a valid glTF file: meshes[{m}].primitives[{p}].attributes: {semantic:?} names accessor \
                         {} of {}",
                        accessor.value(),
                        json.accessors.len()
                    ));
                }
            }
        }
    }
    let document = gltf::Document::from_json(json).map_err(invalid)?;
    let buffers =
        gltf::import_buffers(&document, Some(base), blob).map_err(|e| format!("cannot load its buffers: {e}"))?;
    let document = &document;

    // (mesh, world transform) pairs.
    let mut instances: Vec<(gltf::Mesh, DMat4)> = Vec::new();
    match document.default_scene().or_else(|| document.scenes().next()) {
        Some(scene) => {
            // Iterative walk; `seen` guards against a node listed twice or a cycle in a broken
            // file (which would otherwise never end).
            let mut stack: Vec<(gltf::Node, DMat4)> = scene.nodes().map(|n| (n, DMat4::IDENTITY)).collect();
            let mut seen = HashSet::new();
            while let Some((node, parent)) = stack.pop() {
                if !seen.insert(node.index()) {
                    continue;
                }
                let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(f64::from)));
                let world = parent * local;
                if let Some(mesh) = node.mesh() {
                    instances.push((mesh, world));
                }
                stack.extend(node.children().map(|c| (c, world)));
            }
        }
        None => instances.extend(document.meshes().map(|m| (m, DMat4::IDENTITY))),
    }

    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for (mesh, world) in instances {
        // A mirroring transform turns windings around; swap two corners to keep them outward.
        let mirrored = DMat3::from_mat4(world).determinant() < 0.0;
        for primitive in mesh.primitives() {
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            // The reader assumes the types the specification requires (it panics on indices that
            // are not unsigned integers; found by fuzzing): check them first.
            use gltf::accessor::{DataType, Dimensions};
            if let Some(p) = primitive.get(&gltf::Semantic::Positions) {
                if p.data_type() != DataType::F32 || p.dimensions() != Dimensions::Vec3 {
                    return Err(format!(
                        "mesh {} primitive {}: POSITION accessor {} is {:?} {:?}, not f32 Vec3",
                        mesh.index(),
                        primitive.index(),
                        p.index(),
                        p.data_type(),
                        p.dimensions()
                    ));
                }
            }
            if let Some(i) = primitive.indices() {
                if !matches!(i.data_type(), DataType::U8 | DataType::U16 | DataType::U32)
                    || i.dimensions() != Dimensions::Scalar
                {
                    return Err(format!(
                        "mesh {} primitive {}: indices accessor {} is {:?} {:?}, not unsigned integer scalars",
                        mesh.index(),
                        primitive.index(),
                        i.index(),
                        i.data_type(),
                        i.dimensions()
                    ));
                }
            }
            let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let unreadable = |what: &str| {
                format!(
                    "mesh {} primitive {}: its {what} cannot be read (the accessor or its buffer view runs past \
                     the buffer)",
                    mesh.index(),
                    primitive.index()
                )
            };
            let Some(positions) = reader.read_positions() else {
                if primitive.get(&gltf::Semantic::Positions).is_some() {
                    return Err(unreadable("positions"));
                }
                continue;
            };
            let first = vertices.len();
            for p in positions {
                let p = world.transform_point3(DVec3::from_array(p.map(f64::from)));
                if !p.is_finite() {
                    return Err(format!("mesh {} has a non-finite vertex", mesh.index()));
                }
                vertices.push(gltf_to_marker(p));
            }
            let count = vertices.len() - first;
            let indices: Vec<u32> = match reader.read_indices() {
                Some(indices) => indices.into_u32().collect(),
                None if primitive.indices().is_some() => return Err(unreadable("indices")),
                None => (0..count as u32).collect(),
            };
            for corner in indices.chunks_exact(3) {
                if let Some(bad) = corner.iter().find(|&&i| i as usize >= count) {
                    return Err(format!("mesh {} has index {bad} past its {count} vertices", mesh.index()));
                }
                let [a, b, c] = [corner[0], corner[1], corner[2]].map(|i| (first + i as usize) as u32);
                triangles.push(if mirrored { [a, c, b] } else { [a, b, c] });
            }
        }
    }
    Ok((vertices, triangles))
}

/// Merges vertices that coincide within 1e-9 of the mesh's size, so triangles of different
/// primitives (or files that repeat vertices per face) share edges, and drops triangles that
/// collapse. Vertices keep the order of their first occurrence.
pub fn weld(mesh: Mesh) -> Mesh {
    let Some((lo, hi)) = mesh.bounds() else { return mesh };
    let tol = (1e-9 * (hi - lo).length()).max(1e-300);
    // A grid of cells of side `tol`: equal points lie in the same or a neighbouring cell.
    let cell = |p: DVec3| {
        let q = ((p - lo) / tol).floor();
        (q.x as i64, q.y as i64, q.z as i64)
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    let mut vertices: Vec<DVec3> = Vec::new();
    let remap: Vec<u32> = mesh
        .vertices
        .iter()
        .map(|&p| {
            let (x, y, z) = cell(p);
            let near = (-1..=1)
                .flat_map(|dx| (-1..=1).flat_map(move |dy| (-1..=1).map(move |dz| (x + dx, y + dy, z + dz))))
                .filter_map(|key| grid.get(&key))
                .flatten()
                .copied()
                .find(|&i| (vertices[i as usize] - p).abs().max_element() <= tol);
            near.unwrap_or_else(|| {
                let i = vertices.len() as u32;
                vertices.push(p);
                grid.entry((x, y, z)).or_default().push(i);
                i
            })
        })
        .collect();
    let triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| remap[i as usize]))
        .filter(|[a, b, c]| a != b && b != c && a != c)
        .collect();
    Mesh { vertices, triangles }
}

/// Writes `mesh` (marker frame) as a self-contained .gltf file: JSON with the buffer embedded
/// as a base64 data URI, positions converted to glTF's Y-up axes (marker (x, y, z) → glTF
/// (x, z, −y)) and stored as f32, indices as u32. Used to make assets and test fixtures; the
/// file is written atomically.
pub fn write_gltf(mesh: &Mesh, path: &Path) -> Result<()> {
    let text = gltf_document(mesh, None).map_err(|message| Error::input(path, "mesh", message))?;
    crate::base::write_atomic(path, text.as_bytes())
}

/// The .gltf text of `mesh` (as `write_gltf` writes it) and, when `light` is given (marker
/// frame, toward the light), a directional light of the KHR_lights_punctual extension. Such a
/// light shines along its node's local −Z axis, so the node's rotation maps +Z to the light
/// vector in glTF axes: −Z then points along −v, from the light into the scene, as Blender and
/// three.js expect.
pub fn gltf_document(mesh: &Mesh, light: Option<DVec3>) -> std::result::Result<String, String> {
    if mesh.vertices.is_empty() || mesh.triangles.is_empty() {
        return Err("a mesh without triangles cannot be written as glTF".into());
    }
    if mesh.triangles.iter().flatten().any(|&i| i as usize >= mesh.vertices.len()) {
        return Err("a triangle indexes past the vertices".into());
    }
    let positions: Vec<[f32; 3]> = mesh.vertices.iter().map(|&v| marker_to_gltf(v).as_vec3().to_array()).collect();
    let (lo, hi) = positions.iter().fold(([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]), |(lo, hi), p| {
        (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])))
    });

    let mut data: Vec<u8> = Vec::new();
    for p in &positions {
        for c in p {
            data.extend_from_slice(&c.to_le_bytes());
        }
    }
    let position_bytes = data.len();
    for i in mesh.triangles.iter().flatten() {
        data.extend_from_slice(&i.to_le_bytes());
    }
    let index_bytes = data.len() - position_bytes;

    let mut json = serde_json::json!({
        "asset": { "version": "2.0", "generator": "umbra" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 1, "mode": 4 }] }],
        "buffers": [{
            "byteLength": data.len(),
            "uri": format!("data:application/octet-stream;base64,{}", base64(&data)),
        }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": position_bytes, "target": 34962 },
            { "buffer": 0, "byteOffset": position_bytes, "byteLength": index_bytes, "target": 34963 },
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": positions.len(), "type": "VEC3",
              "min": lo, "max": hi },
            { "bufferView": 1, "componentType": 5125, "count": mesh.triangles.len() * 3, "type": "SCALAR" },
        ],
    });
    if let Some(v) = light {
        let v = marker_to_gltf(v);
        if !(v.is_finite() && v.length() > 0.0) {
            return Err(format!("the light {v} is not a direction"));
        }
        let rotation = glam::DQuat::from_rotation_arc(DVec3::Z, v.normalize()).as_quat();
        // Place the light above the object along v, so a viewer's gizmo shows where it comes from.
        let (_, top) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ONE));
        let distance = 3.0 * top.length().max(1e-3);
        let translation = (v.normalize() * distance).as_vec3();
        json["extensionsUsed"] = serde_json::json!(["KHR_lights_punctual"]);
        json["extensions"] = serde_json::json!({
            "KHR_lights_punctual": { "lights": [{ "name": "sun", "type": "directional", "color": [1.0, 1.0, 1.0], "intensity": 3.0 }] }
        });
        json["nodes"].as_array_mut().expect("nodes is an array").push(serde_json::json!({
            "name": "sun",
            "rotation": rotation.to_array(),
            "translation": translation.to_array(),
            "extensions": { "KHR_lights_punctual": { "light": 0 } },
        }));
        json["scenes"][0]["nodes"] = serde_json::json!([0, 1]);
    }
    serde_json::to_string_pretty(&json).map_err(|e| e.to_string())
}

/// Standard base64 with padding (RFC 4648), for glTF data URIs.
pub(crate) fn base64(data: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}
