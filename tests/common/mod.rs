//! Helpers shared by the integration tests: the deterministic RNG, meshes built by hand
//! (independent of the scene module), and cameras around the marker.
#![allow(dead_code)]

use glam::{DVec2, DVec3};
use umbra::scene::camera::Camera;
use umbra::scene::mesh::Mesh;

/// The library's own generator, so a test seed means what a synth seed means.
#[allow(unused_imports)]
pub use umbra::base::SplitMix64 as Rng;

/// A light from azimuth and elevation in degrees.
pub fn light(azimuth_deg: f64, elevation_deg: f64) -> DVec3 {
    let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

/// An axis-aligned box standing on the plane, centered on the origin, outward winding.
pub fn box_mesh(size: DVec3) -> Mesh {
    let h = size * 0.5;
    let vertices: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { 0.0 } else { size.z },
            )
        })
        .collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let triangles = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    Mesh { vertices, triangles }
}

/// A prism over a 2D polygon (counter-clockwise, may be non-convex) from z = 0 to `height`.
/// Top and bottom are fans from the first vertex, valid for the star-shaped outlines used here.
pub fn prism(outline: &[DVec2], height: f64) -> Mesh {
    let n = outline.len() as u32;
    let mut vertices: Vec<DVec3> = outline.iter().map(|p| DVec3::new(p.x, p.y, 0.0)).collect();
    vertices.extend(outline.iter().map(|p| DVec3::new(p.x, p.y, height)));
    let mut triangles = Vec::new();
    for k in 1..n - 1 {
        triangles.push([0, k + 1, k]); // bottom faces down
        triangles.push([n, n + k, n + k + 1]); // top faces up
    }
    for k in 0..n {
        let j = (k + 1) % n;
        triangles.push([k, j, n + j]);
        triangles.push([k, n + j, n + k]);
    }
    Mesh { vertices, triangles }
}

/// An L-shaped prism (non-convex), fan-triangulable from its inner corner.
pub fn l_prism() -> Mesh {
    let outline = [
        DVec2::new(-0.1, -0.1), // inner corner first: the fan from it covers the L exactly
        DVec2::new(0.5, -0.1),
        DVec2::new(0.5, -0.5),
        DVec2::new(-0.5, -0.5),
        DVec2::new(-0.5, 0.5),
        DVec2::new(-0.1, 0.5),
    ];
    prism(&outline, 0.8)
}

/// A camera at `distance` from the marker center at the given elevation and azimuth (degrees).
pub fn orbit_camera(distance: f64, elevation_deg: f64, azimuth_deg: f64, fov_y_deg: f64, w: u32, h: u32) -> Camera {
    let eye = light(azimuth_deg, elevation_deg) * distance;
    let k = Camera::k_from_fov_y(fov_y_deg, w, h);
    Camera::look_at(eye, DVec3::new(0.0, 0.0, 0.3), k, w, h)
}

/// Brute-force visible shadow, independent of the scorer: each pixel center is back-projected
/// onto the plane and tested against every triangle's shadow, and tested in the image against
/// every projected triangle of the object.
pub fn brute_force_visible_shadow(camera: &Camera, mesh: &Mesh, light: DVec3) -> Vec<bool> {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let light = light.normalize();
    let shadows: Vec<[DVec2; 3]> = (0..mesh.triangles.len())
        .map(|t| mesh.triangle(t).map(|p| DVec2::new(light.z * p.x - p.z * light.x, light.z * p.y - p.z * light.y)))
        .collect();
    let images: Vec<[DVec2; 3]> = (0..mesh.triangles.len())
        .map(|t| mesh.triangle(t).map(|p| camera.project(p).expect("object in front of the camera")))
        .collect();
    let mut out = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let c = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            if images.iter().any(|t| inside_triangle(c, t)) {
                continue;
            }
            let Some(q) = camera.back_project_to_plane(c) else { continue };
            let q = DVec2::new(q.x, q.y) * light.z;
            out[y * w + x] = shadows.iter().any(|t| inside_triangle(q, t));
        }
    }
    out
}

/// Point in a triangle of either orientation (boundary counts as inside).
pub fn inside_triangle(p: DVec2, t: &[DVec2; 3]) -> bool {
    let d = [(t[1] - t[0]).perp_dot(p - t[0]), (t[2] - t[1]).perp_dot(p - t[1]), (t[0] - t[2]).perp_dot(p - t[2])];
    let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    if area.abs() < 1e-300 {
        return false;
    }
    d.iter().all(|&x| x >= 0.0) || d.iter().all(|&x| x <= 0.0)
}

// ---------------------------------------------------------------------------------------------
// The demo scene in temporary folders (the CLI and hostile-input tests)

/// The bundled demo scene's folder.
pub fn demo_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join("demo")
}

/// The demo scene file's text.
pub fn demo_text() -> String {
    std::fs::read_to_string(demo_dir().join("scene.toml")).expect("demo scene")
}

/// The demo text with `from` replaced by `to` (which must occur exactly once).
pub fn demo_with(from: &str, to: &str) -> String {
    let text = demo_text();
    assert_eq!(text.matches(from).count(), 1, "{from:?} must occur once in the demo scene");
    text.replacen(from, to, 1)
}

/// A folder holding the demo's masks and frames and a scene file with the given text.
pub struct TempScene {
    pub dir: tempfile::TempDir,
    pub path: std::path::PathBuf,
}

impl TempScene {
    pub fn new(text: &str) -> TempScene {
        let dir = tempfile::tempdir().expect("tempdir");
        for name in ["mask.png", "mask_soft.png", "frame.png", "frame_with_object.png"] {
            std::fs::copy(demo_dir().join(name), dir.path().join(name)).expect("copy demo file");
        }
        let path = dir.path().join("scene.toml");
        std::fs::write(&path, text).expect("write scene");
        TempScene { dir, path }
    }
    /// The demo with its mask replaced by `name`, a file written by `write`.
    pub fn with_mask(name: &str, write: impl FnOnce(&std::path::Path)) -> TempScene {
        let s = TempScene::new(&demo_with("mask = \"mask.png\"", &format!("mask = \"{name}\"")));
        write(&s.file(name));
        s
    }
    pub fn file(&self, name: &str) -> std::path::PathBuf {
        self.dir.path().join(name)
    }
}

/// A CSV file (RFC 4180 quoting) as its header and its rows (header → value).
pub fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<std::collections::BTreeMap<String, String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut records = Vec::new();
    let (mut field, mut record, mut quoted) = (String::new(), Vec::new(), false);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (true, c) => field.push(c),
            (false, '"') => quoted = true,
            (false, ',') => record.push(std::mem::take(&mut field)),
            (false, '\n') => {
                record.push(std::mem::take(&mut field));
                records.push(std::mem::take(&mut record));
            }
            (false, c) => field.push(c),
        }
    }
    let header = records.remove(0);
    let rows = records.into_iter().map(|r| header.iter().cloned().zip(r).collect()).collect();
    (header, rows)
}

/// A folder of test data from other public projects, read in place at `../shared/data/NAME`
/// beside the repository (those files are not the project's to commit). Where it is absent (a
/// fresh clone) the test prints `skipped: …` and passes; under `CI=true` the absence fails it.
pub fn shared_data(name: &str) -> Option<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(name);
    if dir.is_dir() {
        return Some(dir);
    }
    let shown = format!("../shared/data/{name}");
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{shown} not found (CI=true: the shared test data must be present)");
    }
    eprintln!("skipped: {shown} not found");
    None
}
