// The bodies of the fuzz targets, shared (by `include!`) between the cargo-fuzz targets in
// `fuzz_targets/` and the stable test harness `tests/fuzz_corpus.rs`, which replays
// `fuzz/corpus/*` and generated inputs without nightly. Each body must never panic: every
// input ends in a value or an `umbra::Error`.

#[allow(dead_code)]
mod fuzz_bodies {
    use std::path::{Path, PathBuf};

    /// A file of this process (and thread) to hand bytes to loaders that read from a path.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("umbra-fuzz-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        dir.join(format!("{:?}-{name}", std::thread::current().id()).replace(['(', ')'], ""))
    }

    /// Scene files: parse and validate arbitrary text. Relative paths point into a folder that
    /// does not exist, so masks, frames, calibration and glTF files are "missing" errors.
    pub fn scene_parser(data: &[u8]) {
        let Ok(text) = std::str::from_utf8(data) else { return };
        let path = Path::new("/nonexistent-umbra-fuzz/scene.toml");
        let _ = umbra::scene::file::parse(text, path);
        if let Ok(scene) = umbra::pipeline::scene_from_toml_str(text, path) {
            // A valid scene: its search section must validate or fail cleanly too.
            let _ = umbra::search::SearchParams::from_section(&scene.search).validate();
            let _ = scene.mesh.object_points();
        }
    }

    /// Masks: decode arbitrary bytes as an image file, then preprocess (Otsu, contours, fill)
    /// with both polarities when it decodes.
    pub fn mask_loader(data: &[u8]) {
        let path = scratch("mask");
        if std::fs::write(&path, data).is_err() {
            return;
        }
        if let Ok(gray) = umbra::mask::load_gray(&path, "inputs.mask") {
            // Keep the fuzzer fast: preprocessing is linear in the pixels.
            if u64::from(gray.width()) * u64::from(gray.height()) <= 1 << 20 {
                for polarity in [umbra::mask::Polarity::White, umbra::mask::Polarity::Black] {
                    if let Ok((mask, report)) = umbra::mask::preprocess(&gray, polarity, &path, "inputs.mask") {
                        assert_eq!(mask.pixels.len(), (gray.width() * gray.height()) as usize);
                        assert_eq!(mask.count(), report.shadow_pixels);
                        assert!(report.shadow_pixels > 0);
                    }
                }
            }
        }
        let _ = std::fs::remove_file(&path);
    }

    /// glTF: load arbitrary bytes as a .gltf/.glb file; a mesh that loads must index its own
    /// vertices and have finite coordinates.
    pub fn gltf_loader(data: &[u8]) {
        let path = scratch("mesh.gltf");
        if std::fs::write(&path, data).is_err() {
            return;
        }
        if let Ok(mesh) = umbra::scene::object::load_gltf(&path) {
            assert!(!mesh.triangles.is_empty());
            assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < mesh.vertices.len()));
            assert!(mesh.vertices.iter().all(|v| v.is_finite()));
            let placed = umbra::scene::object::set_on_plane(mesh);
            let _ = placed.object_points();
            let _ = placed.is_convex();
        }
        let _ = std::fs::remove_file(&path);
    }
}
