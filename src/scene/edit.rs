//! Edits of a scene file that keep everything else in it: the app saves an annotated light
//! (EGT), clicked marker corners or a new scene through here. The file is edited as a TOML
//! document (toml_edit), so comments, key order and keys umbra does not touch survive. The
//! functions here make text; `crate::pipeline::edit_scene_file` validates it as a scene (pose
//! included) before it replaces the file atomically.

use std::path::{Path, PathBuf};

use glam::DVec3;
use toml_edit::{value, Array, DocumentMut, Item, Table};

use super::TruthKind;
use crate::error::{Error, Result};

/// Rounds to 9 decimals: a light or a pixel needs no more, and files stay readable.
fn rounded(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

fn number_array(values: &[f64]) -> Array {
    values.iter().map(|&x| rounded(x)).collect()
}

/// The scene file's text with `[truth]` set to `light` (normalized) and `kind`; a
/// `radius90_deg` of an earlier truth is removed (it described that light, not this one).
pub fn with_truth(text: &str, path: &Path, light: DVec3, kind: TruthKind) -> Result<String> {
    with_truth_radius(text, path, light, kind, None)
}

/// The scene file's text with `[truth]` set to `light` (normalized), `kind` and, when given,
/// `radius90_deg` (the light's 90 % uncertainty radius, degrees); without one, the key is removed.
pub fn with_truth_radius(
    text: &str,
    path: &Path,
    light: DVec3,
    kind: TruthKind,
    radius90_deg: Option<f64>,
) -> Result<String> {
    if let Some(r) = radius90_deg.filter(|r| !(r.is_finite() && *r > 0.0 && *r < 180.0)) {
        return Err(Error::input(path, "truth.radius90_deg", format!("{r} is not an angle between 0 and 180 degrees")));
    }
    if !(light.is_finite() && light.length() > 0.0) {
        return Err(Error::input(path, "truth.light", format!("{light} is not a direction")));
    }
    if light.z <= 0.0 {
        return Err(Error::input(path, "truth.light", "the light must be above the marker plane (z > 0)"));
    }
    let mut doc = parse(text, path)?;
    let truth = table_mut(&mut doc, "truth", path)?;
    truth["light"] = value(number_array(&light.normalize().to_array()));
    truth["kind"] = value(kind.as_str());
    match radius90_deg {
        Some(r) => truth["radius90_deg"] = value(rounded(r)),
        None => {
            truth.remove("radius90_deg");
        }
    }
    Ok(doc.to_string())
}

/// The scene file's text with `[marker] corners` set to four pixel positions.
pub fn with_marker_corners(text: &str, path: &Path, corners: &[[f64; 2]; 4]) -> Result<String> {
    let mut doc = parse(text, path)?;
    let marker = table_mut(&mut doc, "marker", path)?;
    let mut list = Array::new();
    for c in corners {
        list.push(number_array(c));
    }
    marker["corners"] = value(list);
    Ok(doc.to_string())
}

/// The scene file's text with the pose to be solved from four clicked corners: `[marker]
/// corners` set, `[camera] R` and `t` removed (a pose in the file would take precedence).
pub fn with_pose_from_corners(text: &str, path: &Path, corners: &[[f64; 2]; 4]) -> Result<String> {
    let text = with_marker_corners(text, path, corners)?;
    let mut doc = parse(&text, path)?;
    let camera = table_mut(&mut doc, "camera", path)?;
    camera.remove("R");
    camera.remove("t");
    Ok(doc.to_string())
}

/// The scene file's text with `table.key` set to `file`, written relative to the scene's
/// folder when it lies below it.
pub fn with_path(text: &str, path: &Path, table: &str, key: &str, file: &Path) -> Result<String> {
    let mut doc = parse(text, path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let t = table_mut(&mut doc, table, path)?;
    t[key] = value(relative_to(file, dir));
    Ok(doc.to_string())
}

/// The scene file's text with the object replaced by the glTF file `file` (its placement,
/// `position` and `yaw_deg`, kept).
pub fn with_gltf_object(text: &str, path: &Path, file: &Path) -> Result<String> {
    let mut doc = parse(text, path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let object = table_mut(&mut doc, "object", path)?;
    for key in ["size", "radius", "height"] {
        object.remove(key);
    }
    object["kind"] = value("gltf");
    object["path"] = value(relative_to(file, dir));
    Ok(doc.to_string())
}

fn parse(text: &str, path: &Path) -> Result<DocumentMut> {
    text.parse::<DocumentMut>().map_err(|e| Error::input(path, "toml", e.to_string()))
}

fn table_mut<'d>(doc: &'d mut DocumentMut, name: &str, path: &Path) -> Result<&'d mut Table> {
    let item = doc.entry(name).or_insert(Item::Table(Table::new()));
    item.as_table_mut().ok_or_else(|| Error::input(path, name, format!("[{name}] must be a table")))
}

/// What a new scene is made of, as the app's "New scene" form collects it.
#[derive(Debug, Clone, PartialEq)]
pub struct NewScene {
    pub frame: Option<PathBuf>,
    pub mask: PathBuf,
    pub frame_with_object: Option<PathBuf>,
    pub image_size: [u32; 2],
    /// Vertical field of view (degrees), used when `k` is `None`.
    pub fov_y_deg: f64,
    pub k: Option<[[f64; 3]; 3]>,
    /// Marker → camera pose; `None` leaves the pose to marker detection.
    pub pose: Option<([[f64; 3]; 3], [f64; 3])>,
    pub marker_size: f64,
    pub object: NewObject,
}

/// The object of a new scene.
#[derive(Debug, Clone, PartialEq)]
pub enum NewObject {
    Box { size: [f64; 3] },
    Cylinder { radius: f64, height: f64 },
    Sphere { radius: f64 },
    Gltf { path: PathBuf },
}

/// A pose typed as text (the "New scene" form): twelve numbers, R row by row then t, separated by
/// spaces, commas or brackets; empty text is no pose (the marker is then detected).
pub fn parse_pose_text(text: &str) -> std::result::Result<Option<([[f64; 3]; 3], [f64; 3])>, String> {
    let numbers: Vec<f64> = text
        .split(|c: char| c.is_whitespace() || c == ',' || c == '[' || c == ']')
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<f64>().map_err(|_| format!("pose: {s:?} is not a number")))
        .collect::<std::result::Result<_, _>>()?;
    match numbers.len() {
        0 => Ok(None),
        12 => Ok(Some((
            [
                [numbers[0], numbers[1], numbers[2]],
                [numbers[3], numbers[4], numbers[5]],
                [numbers[6], numbers[7], numbers[8]],
            ],
            [numbers[9], numbers[10], numbers[11]],
        ))),
        k => Err(format!("pose: give 12 numbers (R row by row, then t), got {k}")),
    }
}

/// A path as written in a scene file in `dir`: relative to `dir` (with `..` where it lies
/// beside it, so a folder of photos and scenes can move as a whole), absolute only where the two
/// share nothing but the root.
pub fn relative_to(path: &Path, dir: &Path) -> String {
    use std::path::Component;
    let absolute = |p: &Path| {
        p.canonicalize().unwrap_or_else(|_| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                std::env::current_dir().map(|d| d.join(p)).unwrap_or_else(|_| p.to_path_buf())
            }
        })
    };
    let (file, folder) = (absolute(path), absolute(dir));
    let written = match file.strip_prefix(&folder) {
        Ok(rel) => rel.to_path_buf(),
        Err(_) => {
            let f: Vec<Component> = file.components().collect();
            let d: Vec<Component> = folder.components().collect();
            let common = f.iter().zip(&d).take_while(|(a, b)| a == b).count();
            // Only the root (and on Windows the drive) in common: an absolute path says more.
            let shares_a_folder = f[..common].iter().any(|c| matches!(c, Component::Normal(_)));
            if shares_a_folder {
                let mut rel = PathBuf::new();
                for _ in common..d.len() {
                    rel.push("..");
                }
                for c in &f[common..] {
                    rel.push(c.as_os_str());
                }
                rel
            } else {
                file
            }
        }
    };
    written.to_string_lossy().replace('\\', "/")
}

impl NewScene {
    /// The scene file text for a scene saved at `scene_path` (paths relative to its folder).
    pub fn to_toml(&self, scene_path: &Path) -> String {
        let dir = scene_path.parent().unwrap_or(Path::new("."));
        let mut doc = DocumentMut::new();
        let mut camera = Table::new();
        camera["image_size"] = value(Array::from_iter(self.image_size.iter().map(|&x| x as i64)));
        match self.k {
            Some(k) => camera["K"] = value(Array::from_iter(k.iter().map(|row| number_array(row)))),
            None => camera["fov_y_deg"] = value(rounded(self.fov_y_deg)),
        }
        if let Some((r, t)) = self.pose {
            camera["R"] = value(Array::from_iter(r.iter().map(|row| number_array(row))));
            camera["t"] = value(number_array(&t));
        }
        doc["camera"] = Item::Table(camera);
        let mut marker = Table::new();
        marker["size"] = value(rounded(self.marker_size));
        doc["marker"] = Item::Table(marker);
        let mut object = Table::new();
        match &self.object {
            NewObject::Box { size } => {
                object["kind"] = value("box");
                object["size"] = value(number_array(size));
            }
            NewObject::Cylinder { radius, height } => {
                object["kind"] = value("cylinder");
                object["radius"] = value(rounded(*radius));
                object["height"] = value(rounded(*height));
            }
            NewObject::Sphere { radius } => {
                object["kind"] = value("sphere");
                object["radius"] = value(rounded(*radius));
            }
            NewObject::Gltf { path } => {
                object["kind"] = value("gltf");
                object["path"] = value(relative_to(path, dir));
            }
        }
        doc["object"] = Item::Table(object);
        let mut inputs = Table::new();
        inputs["mask"] = value(relative_to(&self.mask, dir));
        if let Some(f) = &self.frame {
            inputs["frame"] = value(relative_to(f, dir));
        }
        if let Some(f) = &self.frame_with_object {
            inputs["frame_with_object"] = value(relative_to(f, dir));
        }
        doc["inputs"] = Item::Table(inputs);
        doc.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEMO: &str = include_str!("../../assets/demo/scene.toml");

    #[test]
    fn truth_edit_keeps_the_rest_of_the_file_and_reloads() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/scene.toml");
        let light = DVec3::new(0.2, -0.3, 0.9).normalize();
        let text = with_truth(DEMO, &path, light, TruthKind::Egt).unwrap();
        let scene = crate::scene::ParsedScene::from_toml_str(&text, &path).unwrap();
        let truth = scene.truth.expect("truth");
        assert_eq!(truth.kind, TruthKind::Egt);
        assert!((truth.light - light).length() < 1e-8);
        // Every line outside [truth] survives unchanged.
        let outside = |t: &str| -> Vec<String> {
            let mut in_truth = false;
            t.lines()
                .filter(|l| {
                    if l.starts_with('[') {
                        in_truth = l.trim() == "[truth]";
                    }
                    !in_truth
                })
                .map(str::to_string)
                .collect()
        };
        assert_eq!(outside(DEMO), outside(&text));
    }

    #[test]
    fn a_typed_pose_reads_as_r_then_t() {
        let (r, t) = parse_pose_text("[[1, 0, 0], [0, -1, 0], [0, 0, -1]]  0.1, 0.2, 5").unwrap().unwrap();
        assert_eq!(r, [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]);
        assert_eq!(t, [0.1, 0.2, 5.0]);
        assert_eq!(parse_pose_text("  ").unwrap(), None);
        assert!(parse_pose_text("1 2 3").unwrap_err().contains("12 numbers"));
        assert!(parse_pose_text("1 2 x").unwrap_err().contains("\"x\""));
    }

    #[test]
    fn a_truth_radius_is_saved_read_back_and_dropped_with_a_new_light() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/scene.toml");
        let light = DVec3::new(0.2, -0.3, 0.9).normalize();
        let text = with_truth_radius(DEMO, &path, light, TruthKind::Egt, Some(1.25)).unwrap();
        let truth = crate::scene::ParsedScene::from_toml_str(&text, &path).unwrap().truth.unwrap();
        assert_eq!(truth.radius90_deg, Some(1.25));
        // A light set without a radius does not keep the old light's.
        let again = with_truth(&text, &path, light, TruthKind::Egt).unwrap();
        assert!(!again.contains("radius90_deg"), "{again}");
        let truth = crate::scene::ParsedScene::from_toml_str(&again, &path).unwrap().truth.unwrap();
        assert_eq!(truth.radius90_deg, None);
        let bad = with_truth_radius(DEMO, &path, light, TruthKind::Egt, Some(f64::NAN)).unwrap_err();
        assert!(bad.to_string().contains("truth.radius90_deg"), "{bad}");
        let read = crate::scene::ParsedScene::from_toml_str(&text.replace("1.25", "-1"), &path).unwrap_err();
        assert!(read.to_string().contains("truth.radius90_deg"), "{read}");
    }

    #[test]
    fn truth_below_the_plane_is_refused() {
        let err = with_truth(DEMO, Path::new("s.toml"), DVec3::new(0.0, 0.0, -1.0), TruthKind::Egt).unwrap_err();
        assert!(err.to_string().contains("truth.light"), "{err}");
    }

    #[test]
    fn corners_edit_round_trips() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/scene.toml");
        let corners = [[10.5, 20.25], [100.0, 20.0], [100.0, 90.0], [10.0, 90.0]];
        let text = with_marker_corners(DEMO, &path, &corners).unwrap();
        let scene = crate::scene::ParsedScene::from_toml_str(&text, &path).unwrap();
        assert_eq!(scene.marker.corners.unwrap(), corners);
    }

    #[test]
    fn new_scene_writes_a_loadable_file_with_relative_paths() {
        let dir = tempfile::tempdir().unwrap();
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo");
        for name in ["frame.png", "mask_soft.png"] {
            std::fs::copy(demo.join(name), dir.path().join(name)).unwrap();
        }
        let scene = crate::pipeline::load_scene(&demo.join("scene.toml")).unwrap();
        let new = NewScene {
            frame: Some(dir.path().join("frame.png")),
            mask: dir.path().join("mask_soft.png"),
            frame_with_object: None,
            image_size: [scene.camera.width, scene.camera.height],
            fov_y_deg: 40.0,
            k: Some(crate::base::mat3_rows(scene.camera.k)),
            pose: Some((crate::base::mat3_rows(scene.camera.r), scene.camera.t.to_array())),
            marker_size: scene.marker.size,
            object: NewObject::Box { size: [1.0, 1.0, 1.0] },
        };
        let path = dir.path().join("scene.toml");
        let saved = crate::pipeline::save_new_scene(&new, &path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("mask = \"mask_soft.png\""), "{text}");
        let reloaded = crate::pipeline::load_scene(&path).unwrap();
        assert_eq!(reloaded.inputs.mask, saved.inputs.mask);
        assert!((reloaded.camera.k - scene.camera.k).abs_diff_eq(glam::DMat3::ZERO, 1e-6));
    }
}
