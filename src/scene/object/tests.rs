//! Tests of the object meshes: primitives, glTF loading (written by hand and by `write_gltf`),
//! placement and winding.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};
use serde_json::json;

use super::gltf::{base64, marker_to_gltf};
use super::primitives::band;
use super::*;
use crate::error::Error;
use crate::scene::mesh::Mesh;

fn spec(shape: Shape, position: [f64; 2], yaw_deg: f64) -> ObjectSpec {
    ObjectSpec { shape, position: DVec2::from_array(position), yaw_deg, size_tolerance: None }
}

fn build(shape: Shape, position: [f64; 2], yaw_deg: f64) -> Mesh {
    spec(shape, position, yaw_deg).build_mesh(Path::new("scene.toml")).expect("builds")
}

fn primitives() -> Vec<Shape> {
    vec![
        Shape::Box { size: DVec3::new(1.0, 2.0, 0.5) },
        Shape::Cylinder { radius: 0.4, height: 1.5 },
        Shape::Sphere { radius: 0.7 },
    ]
}

/// Six times the signed volume enclosed, positive for outward winding.
fn signed_volume(mesh: &Mesh) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.triangle(t);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// True when every directed edge appears once and its reverse once: a closed surface with
/// consistent winding.
fn is_closed_and_consistent(mesh: &Mesh) -> bool {
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for &[a, b, c] in &mesh.triangles {
        for e in [(a, b), (b, c), (c, a)] {
            *edges.entry(e).or_default() += 1;
        }
    }
    edges.iter().all(|(&(a, b), &count)| count == 1 && edges.get(&(b, a)) == Some(&1))
}

/// Every face normal points away from the solid's center (for convex solids).
fn normals_point_out(mesh: &Mesh) -> bool {
    let (lo, hi) = mesh.bounds().expect("vertices");
    let center = (lo + hi) * 0.5;
    (0..mesh.triangles.len()).all(|t| {
        let [a, b, c] = mesh.triangle(t);
        (b - a).cross(c - a).dot((a + b + c) / 3.0 - center) > 0.0
    })
}

fn assert_on_plane_over(mesh: &Mesh, position: [f64; 2]) {
    let (lo, hi) = mesh.bounds().expect("vertices");
    assert!(lo.z.abs() < 1e-12, "lowest point at z = {}", lo.z);
    assert!(mesh.vertices.iter().all(|v| v.z >= -1e-12));
    let center = (lo + hi) * 0.5;
    assert!((center.x - position[0]).abs() < 1e-9 && (center.y - position[1]).abs() < 1e-9, "{center:?}");
}

#[test]
fn a_box_has_the_thesis_counts() {
    let mesh = box_mesh(DVec3::ONE);
    assert_eq!(mesh.vertices.len(), 8);
    assert_eq!(mesh.triangles.len(), 12);
    assert_eq!(mesh.object_points().len(), 38);
    assert!((signed_volume(&mesh) - 1.0).abs() < 1e-12);
}

#[test]
fn primitives_have_the_documented_resolution() {
    let cylinder = cylinder_mesh(1.0, 1.0);
    assert_eq!(cylinder.vertices.len(), 96);
    assert_eq!(cylinder.triangles.len(), 96 + 2 * 46);
    let sphere = sphere_mesh(1.0);
    let (n, rings) = (SPHERE_SEGMENTS as usize, SPHERE_RINGS as usize);
    assert_eq!(sphere.vertices.len(), (rings - 1) * n + 2);
    assert_eq!(sphere.triangles.len(), 2 * n + (rings - 2) * n * 2);
    assert_eq!(sphere.vertices.iter().filter(|v| v.z == 0.0).count(), 1, "the lowest pole is one vertex");
}

#[test]
fn primitives_are_closed_convex_and_wound_outward() {
    for shape in primitives() {
        let mesh = build(shape.clone(), [0.0, 0.0], 0.0);
        assert!(mesh.is_convex(), "{shape:?}");
        assert!(is_closed_and_consistent(&mesh), "{shape:?}");
        assert!(normals_point_out(&mesh), "{shape:?}");
        assert!(signed_volume(&mesh) > 0.0, "{shape:?}");
    }
    let v = signed_volume(&cylinder_mesh(0.4, 1.5));
    assert!((v / (PI * 0.16 * 1.5) - 1.0).abs() < 0.01, "{v}");
    let v = signed_volume(&sphere_mesh(0.7));
    assert!((v / (4.0 / 3.0 * PI * 0.343) - 1.0).abs() < 0.03, "{v}");
}

#[test]
fn every_kind_stands_on_the_plane_over_its_position() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("l.gltf");
    write_gltf(&l_prism(), &path).expect("write");
    let mut shapes = primitives();
    shapes.push(Shape::Gltf { path });
    for shape in shapes {
        for position in [[0.0, 0.0], [1.5, -2.25]] {
            let mesh = build(shape.clone(), position, 0.0);
            assert_on_plane_over(&mesh, position);
        }
        let sphere_or_not = build(shape.clone(), [0.0, 0.0], 0.0);
        assert!(sphere_or_not.vertices.iter().any(|v| v.z == 0.0), "{shape:?}");
    }
    let sphere = build(Shape::Sphere { radius: 0.7 }, [0.0, 0.0], 0.0);
    let (_, hi) = sphere.bounds().expect("vertices");
    assert!((hi.z - 1.4).abs() < 1e-12);
}

#[test]
fn yaw_turns_about_the_base_center() {
    let shape = Shape::Box { size: DVec3::new(2.0, 1.0, 1.0) };
    let mesh = build(shape.clone(), [3.0, 4.0], 90.0);
    let (lo, hi) = mesh.bounds().expect("vertices");
    assert!(((hi - lo) - DVec3::new(1.0, 2.0, 1.0)).length() < 1e-12);
    assert_on_plane_over(&mesh, [3.0, 4.0]);
    // The corner (+1, -0.5) turns counter-clockwise to (0.5, 1), then moves by (3, 4).
    let unturned = build(shape.clone(), [0.0, 0.0], 0.0);
    let turned = mesh.vertices[1];
    assert_eq!(unturned.vertices[1], DVec3::new(1.0, -0.5, 0.0));
    assert!((turned - DVec3::new(3.5, 5.0, 0.0)).length() < 1e-12, "{turned:?}");
    assert!(signed_volume(&mesh) > 0.0);
}

// ---- glTF ----

/// An L-shaped prism (non-convex), counter-clockwise footprint, height 1.
fn l_prism() -> Mesh {
    let footprint = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
    let n = footprint.len() as u32;
    let vertices = footprint
        .iter()
        .map(|&[x, y]| DVec3::new(x, y, 0.0))
        .chain(footprint.iter().map(|&[x, y]| DVec3::new(x, y, 1.0)))
        .collect();
    let mut triangles = Vec::new();
    band(0, n, n, &mut triangles);
    // The footprint is star-shaped from vertex 0, so fans from it cover the caps.
    for j in 1..n - 1 {
        triangles.push([0, j + 1, j]);
        triangles.push([n, n + j, n + j + 1]);
    }
    Mesh { vertices, triangles }
}

#[test]
fn the_l_prism_fixture_is_sound() {
    let mesh = l_prism();
    assert!(is_closed_and_consistent(&mesh));
    assert!((signed_volume(&mesh) - 3.0).abs() < 1e-12);
    assert!(!mesh.is_convex());
}

#[test]
fn write_then_load_round_trips() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("l.gltf");
    let original = l_prism();
    write_gltf(&original, &path).expect("write");
    let loaded = load_gltf(&path).expect("load");
    assert_eq!(loaded, original);

    // Through the scene's placement: the same vertices, set on the plane over `position`.
    let placed = build(Shape::Gltf { path }, [0.5, -0.25], 0.0);
    let expected = turn_and_move(set_on_plane(original), 0.0, DVec2::new(0.5, -0.25));
    assert_eq!(placed, expected);
    assert!(!placed.is_convex());
    assert!(signed_volume(&placed) > 0.0);
}

#[test]
fn write_gltf_converts_to_y_up() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("box.gltf");
    write_gltf(&box_mesh(DVec3::new(1.0, 2.0, 3.0)), &path).expect("write");
    let text = std::fs::read_to_string(&path).expect("read");
    let json: serde_json::Value = serde_json::from_str(&text).expect("json");
    // Marker z (height 3) is glTF y; marker y (extent 2) is glTF −z.
    assert_eq!(json["accessors"][0]["min"], json!([-0.5, 0.0, -1.0]));
    assert_eq!(json["accessors"][0]["max"], json!([0.5, 3.0, 1.0]));
    let leftovers = std::fs::read_dir(dir.path()).expect("list").count();
    assert_eq!(leftovers, 1, "the temporary file was renamed");
}

/// Little-endian bytes of f32 positions followed by optional u16 indices (padded to 4).
struct Buffer {
    bytes: Vec<u8>,
}

impl Buffer {
    fn new() -> Self {
        Buffer { bytes: Vec::new() }
    }

    /// Appends data; returns (offset, length).
    fn push_f32(&mut self, values: &[[f32; 3]]) -> (usize, usize) {
        let start = self.bytes.len();
        for v in values.iter().flatten() {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
        (start, self.bytes.len() - start)
    }

    fn push_u16(&mut self, values: &[u16]) -> (usize, usize) {
        let start = self.bytes.len();
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
        let len = self.bytes.len() - start;
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        (start, len)
    }

    fn uri(&self) -> String {
        format!("data:application/octet-stream;base64,{}", base64(&self.bytes))
    }
}

/// A tetrahedron in glTF's own axes: its tip is 2 up (glTF +y) and its back corner 3 toward
/// the viewer (glTF +z).
const TETRA: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]];
/// Outward winding of `TETRA`.
const TETRA_INDICES: [u16; 12] = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3];

/// A glTF document with one mesh (the tetrahedron, indexed with u16, plus a Lines primitive
/// that must be skipped) and the given nodes and scenes.
fn tetra_gltf(nodes: serde_json::Value, scenes: Option<serde_json::Value>) -> String {
    let mut buffer = Buffer::new();
    let (p_off, p_len) = buffer.push_f32(&TETRA);
    let (i_off, i_len) = buffer.push_u16(&TETRA_INDICES);
    let far = [[50.0f32, 50.0, 50.0], [60.0, 60.0, 60.0]];
    let (l_off, l_len) = buffer.push_f32(&far);
    let mut doc = json!({
        "asset": { "version": "2.0" },
        "nodes": nodes,
        "meshes": [{ "primitives": [
            { "attributes": { "POSITION": 0 }, "indices": 1 },
            { "attributes": { "POSITION": 2 }, "mode": 1 },
        ] }],
        "buffers": [{ "byteLength": buffer.bytes.len(), "uri": buffer.uri() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": p_off, "byteLength": p_len },
            { "buffer": 0, "byteOffset": i_off, "byteLength": i_len },
            { "buffer": 0, "byteOffset": l_off, "byteLength": l_len },
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [0.0, 0.0, 0.0], "max": [1.0, 2.0, 3.0] },
            { "bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR" },
            { "bufferView": 2, "componentType": 5126, "count": 2, "type": "VEC3",
              "min": [50.0, 50.0, 50.0], "max": [60.0, 60.0, 60.0] },
        ],
    });
    if let Some(scenes) = scenes {
        doc["scenes"] = scenes;
        doc["scene"] = json!(0);
    }
    doc.to_string()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write");
    path
}

#[test]
fn hand_written_gltf_is_converted_from_y_up() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = write(dir.path(), "tetra.gltf", &tetra_gltf(json!([{ "mesh": 0 }]), Some(json!([{ "nodes": [0] }]))));
    let mesh = load_gltf(&path).expect("loads");
    // (x, y, z) → (x, −z, y); the Lines primitive far away is skipped.
    let expected = [DVec3::ZERO, DVec3::X, DVec3::new(0.0, 0.0, 2.0), DVec3::new(0.0, -3.0, 0.0)];
    assert_eq!(mesh.vertices, expected);
    assert_eq!(mesh.triangles.len(), 4);
    assert!(signed_volume(&mesh) > 0.0);
    assert!(mesh.is_convex());

    // Placed: lowest point on the plane, bounding-box center over the position.
    let placed = build(Shape::Gltf { path }, [1.0, 1.0], 0.0);
    assert_on_plane_over(&placed, [1.0, 1.0]);
    assert!(placed.vertices.contains(&DVec3::new(0.5, 2.5, 2.0)), "{:?}", placed.vertices);
}

#[test]
fn node_transforms_are_applied_down_the_hierarchy() {
    let dir = tempfile::tempdir().expect("temp dir");
    // Node 0 (scale 2) has child node 1 (translation +3 along glTF x, its own coordinates),
    // both holding the tetrahedron: two tetrahedra, the second one 6 away. Node 2 is not in the
    // scene and must be ignored.
    let nodes = json!([
        { "mesh": 0, "scale": [2.0, 2.0, 2.0], "children": [1] },
        { "mesh": 0, "translation": [3.0, 0.0, 0.0] },
        { "mesh": 0, "translation": [100.0, 0.0, 0.0] },
    ]);
    let path = write(dir.path(), "two.gltf", &tetra_gltf(nodes, Some(json!([{ "nodes": [0] }]))));
    let mesh = load_gltf(&path).expect("loads");
    assert_eq!(mesh.vertices.len(), 8);
    assert_eq!(mesh.triangles.len(), 8);
    let (lo, hi) = mesh.bounds().expect("vertices");
    assert_eq!(lo, DVec3::new(0.0, -6.0, 0.0));
    assert_eq!(hi, DVec3::new(8.0, 0.0, 4.0));
    assert!(!mesh.is_convex(), "two separate tetrahedra are not convex");
    assert!(signed_volume(&mesh) > 0.0);
}

#[test]
fn without_scenes_every_mesh_is_taken_untransformed() {
    let dir = tempfile::tempdir().expect("temp dir");
    let nodes = json!([{ "mesh": 0, "translation": [100.0, 0.0, 0.0] }]);
    let path = write(dir.path(), "noscene.gltf", &tetra_gltf(nodes, None));
    let mesh = load_gltf(&path).expect("loads");
    assert_eq!(mesh.bounds(), Some((DVec3::new(0.0, -3.0, 0.0), DVec3::new(1.0, 0.0, 2.0))));
}

#[test]
fn a_mirroring_node_keeps_the_winding_outward() {
    let dir = tempfile::tempdir().expect("temp dir");
    let nodes = json!([{ "mesh": 0, "scale": [-1.0, 1.0, 1.0] }]);
    let path = write(dir.path(), "mirror.gltf", &tetra_gltf(nodes, Some(json!([{ "nodes": [0] }]))));
    let mesh = load_gltf(&path).expect("loads");
    assert!(mesh.vertices.contains(&DVec3::new(-1.0, 0.0, 0.0)));
    assert!(signed_volume(&mesh) > 0.0);
}

#[test]
fn unindexed_triangles_are_welded() {
    // A cube written as 36 unindexed vertices (every triangle its own corners).
    let cube = box_mesh(DVec3::ONE);
    let soup: Vec<[f32; 3]> = (0..cube.triangles.len())
        .flat_map(|t| cube.triangle(t))
        .map(|v| marker_to_gltf(v).as_vec3().to_array())
        .collect();
    let mut buffer = Buffer::new();
    let (off, len) = buffer.push_f32(&soup);
    let doc = json!({
        "asset": { "version": "2.0" },
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 } }] }],
        "buffers": [{ "byteLength": buffer.bytes.len(), "uri": buffer.uri() }],
        "bufferViews": [{ "buffer": 0, "byteOffset": off, "byteLength": len }],
        "accessors": [{ "bufferView": 0, "componentType": 5126, "count": soup.len(), "type": "VEC3",
                        "min": [-0.5, 0.0, -0.5], "max": [0.5, 1.0, 0.5] }],
    });
    let dir = tempfile::tempdir().expect("temp dir");
    let path = write(dir.path(), "soup.gltf", &doc.to_string());
    let mesh = load_gltf(&path).expect("loads");
    assert_eq!(mesh.vertices.len(), 8);
    assert_eq!(mesh.triangles.len(), 12);
    assert!(is_closed_and_consistent(&mesh));
    assert_eq!(mesh.object_points().len(), 38);
    assert!(mesh.is_convex());
}

#[test]
fn weld_merges_within_tolerance_only() {
    let mesh = Mesh {
        vertices: vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::new(1.0 + 1e-12, 0.0, 0.0), // the same as X
            DVec3::new(0.0, 1.0 + 1e-6, 0.0),  // a different point
            DVec3::new(1e-13, 0.0, 0.0),       // the same as the origin
        ],
        triangles: vec![[0, 1, 2], [3, 4, 0], [5, 1, 3]],
    };
    let welded = weld(mesh);
    assert_eq!(welded.vertices.len(), 4);
    assert_eq!(welded.triangles, vec![[0, 1, 2], [1, 3, 0]], "the collapsed triangle is dropped");
}

#[test]
fn bad_gltf_files_are_input_errors_on_object_path() {
    let dir = tempfile::tempdir().expect("temp dir");
    let fail = |path: PathBuf| -> String {
        let err =
            spec(Shape::Gltf { path }, [0.0, 0.0], 0.0).build_mesh(Path::new("scene.toml")).expect_err("must fail");
        assert!(matches!(err, Error::Input { .. }));
        let message = err.to_string();
        assert!(message.contains("scene.toml: object.path"), "{message}");
        message
    };
    assert!(fail(dir.path().join("missing.glb")).contains("cannot read"));
    assert!(fail(write(dir.path(), "garbage.glb", "glTF\u{1}garbage")).contains("not a valid glTF"));

    // Only a Lines primitive: nothing to cast a shadow.
    let lines = tetra_gltf(json!([{ "mesh": 0 }]), Some(json!([{ "nodes": [0] }])))
        .replace("\"indices\":1", "\"indices\":1,\"mode\":1");
    assert!(fail(write(dir.path(), "lines.gltf", &lines)).contains("contains no triangles"));

    // An index past the vertices.
    let mut buffer = Buffer::new();
    let (p_off, p_len) = buffer.push_f32(&TETRA);
    let (i_off, i_len) = buffer.push_u16(&[0, 1, 9]);
    let doc = json!({
        "asset": { "version": "2.0" },
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 1 }] }],
        "buffers": [{ "byteLength": buffer.bytes.len(), "uri": buffer.uri() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": p_off, "byteLength": p_len },
            { "buffer": 0, "byteOffset": i_off, "byteLength": i_len },
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [0.0, 0.0, 0.0], "max": [1.0, 2.0, 3.0] },
            { "bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR" },
        ],
    });
    assert!(fail(write(dir.path(), "index.gltf", &doc.to_string())).contains("index 9"));
}

#[test]
fn base64_matches_the_rfc_examples() {
    for (input, output) in
        [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foob", "Zm9vYg=="), ("foobar", "Zm9vYmFy")]
    {
        assert_eq!(base64(input.as_bytes()), output);
    }
}

#[test]
fn light_gltf_points_minus_z_along_minus_v_and_loads() {
    let mesh = box_mesh(DVec3::new(1.0, 1.0, 1.0));
    for v in [DVec3::new(-0.4, -0.4, 0.8), DVec3::new(0.3, -0.9, 0.1), DVec3::Z] {
        let v = v.normalize();
        let text = gltf_document(&mesh, Some(v)).expect("document");
        // A glTF reader accepts it.
        // `::gltf` is the crate (`gltf` alone is the sibling room, through `super::*`).
        ::gltf::Gltf::from_slice(text.as_bytes()).expect("valid glTF");
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(json["extensionsUsed"][0], "KHR_lights_punctual");
        assert_eq!(json["extensions"]["KHR_lights_punctual"]["lights"][0]["type"], "directional");
        let sun = &json["nodes"][1];
        assert_eq!(sun["extensions"]["KHR_lights_punctual"]["light"], 0);
        let q: Vec<f64> = sun["rotation"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let q = glam::DQuat::from_xyzw(q[0], q[1], q[2], q[3]);
        // The light shines along the node's −Z: in marker axes that must be −v.
        let shine_gltf = q * DVec3::NEG_Z;
        let shine_marker = DVec3::new(shine_gltf.x, -shine_gltf.z, shine_gltf.y);
        assert!((shine_marker + v).length() < 1e-6, "{shine_marker} vs −{v}");
    }
}
