//! Stage 0: the scene file. Parses and validates `scene.toml` (docs/formats.md) into a `Scene`: the
//! camera, the marker, the object's mesh placed in the marker frame, the input images, the
//! optional true light and the search parameters.
//!
//! Validation happens here, once, so later stages can trust a `Scene`: every failure is an
//! `Error::Input` that names the scene file and the TOML path of the field at fault.

pub mod camera;
pub mod edit;
pub mod file;
pub mod lens;
pub mod mesh;
pub mod object;
pub mod pose_report;
pub mod views;

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::error::{Error, Result};
pub use object::{ObjectSpec, Shape};

/// A loaded, validated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene file.
    pub path: PathBuf,
    /// The folder relative paths in the scene file start from.
    pub dir: PathBuf,
    /// The camera, pose included: from `R`, `t` in the file, else solved from the marker
    /// (see `pose`).
    pub camera: camera::Camera,
    /// Lens distortion, when the scene declares it (`camera.distortion` or the calibration
    /// file); `camera.k` is then the pinhole part, and pixels are undistorted before use.
    pub distortion: Option<lens::Distortion>,
    /// How the frames' values relate to light (`[camera] transfer`).
    pub transfer: crate::base::images::Transfer,
    /// Where `camera.k` came from.
    pub intrinsics: pose_report::IntrinsicsSource,
    /// How the pose was solved, when the file gave no `R` and `t`.
    pub pose: Option<pose_report::PoseReport>,
    pub marker: Marker,
    /// The object as the file specifies it.
    pub object: ObjectSpec,
    /// The object's mesh, placed in the marker frame.
    pub mesh: mesh::Mesh,
    pub inputs: Inputs,
    pub truth: Option<Truth>,
    pub search: SearchSection,
    /// What looks wrong in the file without being an error (a size that suggests a unit slip).
    pub warnings: Vec<crate::warning::Warning>,
}

/// `[marker]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Side of the outer black square, scene units.
    pub size: f64,
    pub family: Option<String>,
    pub id: Option<u32>,
    /// Four clicked corners, pixel coordinates in umbra's convention, in marker-frame order
    /// (−, −), (+, −), (+, +), (−, +).
    pub corners: Option<[[f64; 2]; 4]>,
    /// Which frame a detected AprilTag's pose is given in (`[marker] orientation`).
    pub orientation: MarkerOrientation,
    /// For `family = "artoolkit"`: the pattern and its ratio.
    pub pattern: Option<PatternSpec>,
}

/// The family name of ARToolKit / AR.js pattern markers.
pub const ARTOOLKIT: &str = "artoolkit";

/// An ARToolKit pattern marker's picture (`[marker] pattern`, `pattern_ratio`).
#[derive(Debug, Clone, PartialEq)]
pub struct PatternSpec {
    /// "hiro", "kanji", or a `.patt` file's path (resolved from the scene's folder).
    pub name: String,
    /// The picture's share of the black square's side.
    pub ratio: f64,
}

/// Whose tag images the printed AprilTag follows, and so which marker frame a detection gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MarkerOrientation {
    /// The official AprilTag images (AprilRobotics): x toward the image's right, y toward its top.
    #[default]
    AprilTag,
    /// OpenCV's `generateImageMarker` images of the AprilTag dictionaries, which are the
    /// official ones turned by 180°: the frame OpenCV's ArUco reports for them (the official
    /// frame turned by 180° about z).
    OpenCv,
}

/// The mask name that stands for the mask extracted from the photos (`--mask photo`); a scene's
/// `[inputs.masks]` may not use it.
pub const PHOTO_MASK: &str = "photo";

/// The prefix of the mask names that choose a named photo variant (`--mask photo:NAME`,
/// `[inputs.photos.NAME]`); reserved in `[inputs.masks]` as `photo` is.
pub const PHOTO_VARIANT_PREFIX: &str = "photo:";

/// Whether a mask name (as `--mask` or a result's `mask` name gives it) is a mask extracted from
/// photos: `photo` or `photo:NAME`.
pub fn is_photo_mask(name: &str) -> bool {
    name == PHOTO_MASK || name.starts_with(PHOTO_VARIANT_PREFIX)
}

/// Why `name` cannot name a photo variant (`[inputs.photos.NAME]`), or `None`: a name is
/// letters, digits, `_`, `-` and `.`, so that `photo:NAME` needs no quoting in a comma-separated
/// `--masks` list and stays readable as a folder name.
pub fn photo_variant_name_error(name: &str) -> Option<String> {
    if name.is_empty() {
        return Some("a photo variant needs a name".into());
    }
    name.chars()
        .find(|c| !(c.is_ascii_alphanumeric() || "_-.".contains(*c)))
        .map(|c| format!("the name {name:?} holds {c:?}: use letters, digits, '_', '-' and '.'"))
}

/// `[inputs.photos.NAME]`: a named photo variant, paths resolved relative to the scene file's
/// folder.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoVariant {
    pub name: String,
    /// The photo with the object.
    pub frame_with_object: PathBuf,
    /// The reference without it; `None`: the photo alone (the single route).
    pub frame: Option<PathBuf>,
    /// How its values relate to light; `None`: the scene's `[camera] transfer`.
    pub transfer: Option<crate::base::images::Transfer>,
}

/// `[inputs]`, paths resolved relative to the scene file's folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    /// The mask an estimate uses by default; `None`: the scene has no mask file, and the mask is
    /// extracted from the photos (`frame_with_object`, with `frame` as the reference).
    pub mask: Option<PathBuf>,
    /// Other masks of the same view, ordered by name.
    pub masks: Vec<(String, PathBuf)>,
    /// Frame rectangle [x, y, w, h] the mask covers; `None`: the whole image.
    pub mask_region: Option<[f64; 4]>,
    /// True when black marks the shadow (`mask_polarity = "black"`).
    pub mask_black: bool,
    pub frame: Option<PathBuf>,
    pub frame_with_object: Option<PathBuf>,
    /// Named photo variants (`[inputs.photos.NAME]`), ordered by name.
    pub photos: Vec<PhotoVariant>,
}

/// How the true light is known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TruthKind {
    /// Known (synthetic scenes, measured light).
    Gt,
    /// Estimated ground truth, annotated by hand.
    Egt,
}

impl TruthKind {
    /// The name used in scene and result files.
    pub fn as_str(self) -> &'static str {
        match self {
            TruthKind::Gt => "gt",
            TruthKind::Egt => "egt",
        }
    }
}

/// `[truth]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// Unit vector in the marker frame toward the light, z > 0.
    pub light: DVec3,
    pub kind: TruthKind,
    /// The light's 90 % uncertainty radius, degrees (`[truth] radius90_deg`), when the truth
    /// was estimated with one (`umbra egt --edge`).
    pub radius90_deg: Option<f64>,
}

/// `[search]` as the file gives it (one type with the file's table: the values are checked by
/// the search stage, `crate::search::check_section`); `None` takes the search stage's default.
pub use file::SearchSection;

/// A scene file parsed and validated, its camera pose not yet resolved: what this module does
/// alone, with no computer vision. The pose stage turns it into a [`Scene`]
/// (`crate::pose::resolve`), from R and t when the file gives them, else from the marker's
/// corners or by detecting the marker in the frame; `crate::pipeline::load_scene` does both.
#[derive(Debug, Clone)]
pub struct ParsedScene {
    pub path: PathBuf,
    pub dir: PathBuf,
    /// Intrinsics, pinhole part when `distortion` is declared.
    pub k: glam::DMat3,
    /// Where `k` came from.
    pub intrinsics: pose_report::IntrinsicsSource,
    pub width: u32,
    pub height: u32,
    /// `[camera] R` and `t` when the file gives them (orthonormalized).
    pub given_pose: Option<(glam::DMat3, DVec3)>,
    pub distortion: Option<lens::Distortion>,
    pub transfer: crate::base::images::Transfer,
    pub marker: Marker,
    pub object: ObjectSpec,
    pub mesh: mesh::Mesh,
    pub inputs: Inputs,
    pub truth: Option<Truth>,
    /// `[search]` as given; the search stage checks it (`crate::search::check_section`).
    pub search: SearchSection,
    /// What looks wrong in the file without being an error (`size_warnings`).
    pub warnings: Vec<crate::warning::Warning>,
}

impl ParsedScene {
    /// Reads and validates the scene file at `path`.
    pub fn load(path: &Path) -> Result<ParsedScene> {
        let text =
            std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), error: source })?;
        ParsedScene::from_toml_str(&text, path)
    }

    /// Validates scene text as if read from `path`: `path` is named in errors, and relative
    /// paths (masks, frames, the glTF file, which is loaded now) start from its folder.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<ParsedScene> {
        let table = file::parse(text, path)?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let missing = |section: &str| Error::input(path, section, format!("missing [{section}] section"));

        // The frame whose EXIF focal length gives K when [camera] gives none.
        let exif_frame = table
            .inputs
            .as_ref()
            .and_then(|i| i.frame.as_deref().or(i.frame_with_object.as_deref()))
            .filter(|p| !p.trim().is_empty())
            .map(|p| dir.join(p));
        let spec = validate_camera(
            table.camera.as_ref().ok_or_else(|| missing("camera"))?,
            path,
            &dir,
            exif_frame.as_deref(),
        )?;
        let marker = validate_marker(table.marker.as_ref().ok_or_else(|| missing("marker"))?, path)?;
        let object = ObjectSpec::from_table(table.object.as_ref().ok_or_else(|| missing("object"))?, path, &dir)?;
        // Every key of [inputs] is optional, and so is the section: a stream's scene (umbra live)
        // has no frame or mask of its own.
        let no_inputs = file::InputsTable::default();
        let inputs = validate_inputs(table.inputs.as_ref().unwrap_or(&no_inputs), path, &dir)?;
        if let Some((r, t)) = spec.pose {
            check_pose(&camera::Camera { k: spec.k, width: spec.width, height: spec.height, r, t }, path, "camera.t")?;
        }
        let truth = table.truth.as_ref().map(|t| validate_truth(t, path)).transpose()?;
        let search = table.search.clone().unwrap_or_default();
        let mesh = object.build_mesh(path)?;
        let warnings = size_warnings(&table, marker.size, &mesh);
        Ok(ParsedScene {
            path: path.to_path_buf(),
            dir,
            k: spec.k,
            intrinsics: spec.intrinsics,
            width: spec.width,
            height: spec.height,
            given_pose: spec.pose,
            distortion: spec.distortion,
            transfer: table.camera.as_ref().and_then(|c| c.transfer).unwrap_or_default(),
            marker,
            object,
            mesh,
            inputs,
            truth,
            search,
            warnings,
        })
    }

    /// The scene with the camera pose `r`, `t`, obtained as `record` says (`None`: from the
    /// file). `field` names where the pose came from in errors ("camera.t", "marker.corners",
    /// "inputs.frame").
    pub fn with_pose(
        self,
        r: glam::DMat3,
        t: DVec3,
        record: Option<pose_report::PoseReport>,
        field: &str,
    ) -> Result<Scene> {
        let camera = camera::Camera { k: self.k, width: self.width, height: self.height, r, t };
        check_pose(&camera, &self.path, field)?;
        Ok(Scene {
            path: self.path,
            dir: self.dir,
            camera,
            distortion: self.distortion,
            transfer: self.transfer,
            intrinsics: self.intrinsics,
            pose: record,
            marker: self.marker,
            object: self.object,
            mesh: self.mesh,
            inputs: self.inputs,
            truth: self.truth,
            search: self.search,
            warnings: self.warnings,
        })
    }
}

impl Scene {
    /// The mask chosen with `--mask`: `None` is `[inputs] mask`; a name listed in
    /// `[inputs.masks]` is that mask; anything else is a path relative to the current folder,
    /// which must exist. Returns the name to show (and write in results) and the path.
    pub fn mask_path(&self, name_or_path: Option<&str>) -> Result<(String, PathBuf)> {
        let Some(wanted) = name_or_path else {
            let Some(mask) = &self.inputs.mask else {
                if self.inputs.frame_with_object.is_none() {
                    return Err(Error::input(
                        &self.path,
                        "inputs.mask",
                        "the scene has no shadow mask: give one on the command line (--mask PATH) or in the scene \
                         ([inputs] mask = \"mask.png\"), or give [inputs] frame_with_object to extract it from the photo",
                    ));
                }
                return self.mask_path(Some(PHOTO_MASK));
            };
            let name = self.inputs.masks.iter().find(|(_, p)| p == mask).map_or("mask".to_string(), |(n, _)| n.clone());
            return Ok((name, mask.clone()));
        };
        if wanted == PHOTO_MASK {
            // The photo mask is made from this frame (see `crate::pipeline`).
            return match &self.inputs.frame_with_object {
                Some(photo) => Ok((PHOTO_MASK.to_string(), photo.clone())),
                None => Err(Error::input(
                    &self.path,
                    "inputs.frame_with_object",
                    "--mask photo extracts the shadow from [inputs] frame_with_object (and frame), which the scene \
                     does not give",
                )),
            };
        }
        if let Some(name) = wanted.strip_prefix(PHOTO_VARIANT_PREFIX) {
            return self.photo_variant(name).map(|v| (wanted.to_string(), v.frame_with_object.clone()));
        }
        if let Some((name, path)) = self.inputs.masks.iter().find(|(n, _)| n == wanted) {
            return Ok((name.clone(), path.clone()));
        }
        let path = PathBuf::from(wanted);
        if path.is_file() {
            return Ok((wanted.to_string(), path));
        }
        let known: Vec<&str> = self.inputs.masks.iter().map(|(n, _)| n.as_str()).collect();
        let known = if known.is_empty() { "none".to_string() } else { known.join(", ") };
        Err(Error::input(
            &self.path,
            "--mask",
            format!("no mask named {wanted} in [inputs.masks] (known: {known}) and no such file"),
        ))
    }
}

impl Scene {
    /// The photo variant `[inputs.photos.NAME]` (`--mask photo:NAME`); an error lists the
    /// variants the scene declares.
    pub fn photo_variant(&self, name: &str) -> Result<&PhotoVariant> {
        self.inputs.photos.iter().find(|v| v.name == name).ok_or_else(|| {
            let known: Vec<String> =
                self.inputs.photos.iter().map(|v| format!("{PHOTO_VARIANT_PREFIX}{}", v.name)).collect();
            let known = if known.is_empty() { "none".to_string() } else { known.join(", ") };
            Error::input(
                &self.path,
                "--mask",
                format!("no photo variant named {name:?} in [inputs.photos] (known: {known})"),
            )
        })
    }
}

/// Largest entry of |RᵀR − I| a rotation read from a file may have (docs/conventions.md).
const ROTATION_TOLERANCE: f64 = 1e-3;

/// `[camera]` validated: intrinsics resolved (K, fov_y_deg or a calibration file), the pose as
/// given (`None`: to be solved from the marker).
struct CameraSpec {
    k: glam::DMat3,
    intrinsics: pose_report::IntrinsicsSource,
    width: u32,
    height: u32,
    distortion: Option<lens::Distortion>,
    pose: Option<(glam::DMat3, DVec3)>,
}

fn validate_camera(t: &file::CameraTable, path: &Path, dir: &Path, exif_frame: Option<&Path>) -> Result<CameraSpec> {
    let err = |field: &str, message: String| Error::input(path, format!("camera.{field}"), message);

    let calibration = match &t.calibration {
        Some(p) if p.trim().is_empty() => return Err(err("calibration", "is an empty path".into())),
        Some(p) => Some(lens::read_calibration(&dir.join(p))?),
        None => None,
    };

    let size = match (t.image_size, calibration.as_ref().and_then(|c| c.image_size)) {
        (Some(s), _) => s,
        (None, Some([w, h])) => [i64::from(w), i64::from(h)],
        (None, None) => return Err(err("image_size", "missing ([width, height] in pixels)".into())),
    };
    let [w, h] = size;
    let size_ok = |v: i64| v > 0 && v <= i64::from(u32::MAX);
    if !(size_ok(w) && size_ok(h)) {
        return Err(err("image_size", format!("must be two positive integers, not [{w}, {h}]")));
    }
    let (width, height) = (w as u32, h as u32);
    if let Some(message) = crate::base::images::image_size_error(u64::from(width), u64::from(height)) {
        return Err(err("image_size", message));
    }
    if let Some([cw, ch]) = calibration.as_ref().and_then(|c| c.image_size) {
        if [cw, ch] != [width, height] {
            return Err(err(
                "image_size",
                format!("is [{width}, {height}] but the calibration file is for {cw} × {ch} images"),
            ));
        }
    }

    use pose_report::IntrinsicsSource;
    let mut intrinsics = match (t.k, t.fov_y_deg, &calibration) {
        (Some(_), _, _) => IntrinsicsSource::File,
        (None, Some(_), _) => IntrinsicsSource::Fov,
        (None, None, Some(_)) => IntrinsicsSource::Calibration,
        (None, None, None) => IntrinsicsSource::Exif,
    };
    let k = match (t.k, t.fov_y_deg, &calibration) {
        (Some(_), Some(_), _) => return Err(err("K", "give either K or fov_y_deg, not both".into())),
        (Some(_), _, Some(_)) | (_, Some(_), Some(_)) => {
            return Err(err("calibration", "give one of K, fov_y_deg and calibration".into()))
        }
        (None, None, None) => {
            // A phone photo: its EXIF 35 mm equivalent focal length, the principal point at the
            // centre (`warning::code::INTRINSICS_FROM_EXIF` says a calibration is better).
            let f35 = exif_frame.and_then(crate::base::images::exif_focal_35mm).ok_or_else(|| {
                err(
                    "K",
                    match exif_frame {
                        Some(f) => format!(
                            "missing: give K, fov_y_deg or calibration ({} has no EXIF 35 mm focal length)",
                            f.display()
                        ),
                        None => "missing: give K, fov_y_deg or calibration".into(),
                    },
                )
            })?;
            intrinsics = IntrinsicsSource::Exif;
            let f = crate::base::images::focal_px_from_35mm(f35, width, height);
            let (cx, cy) = (f64::from(width) / 2.0, f64::from(height) / 2.0);
            crate::base::mat3_from_rows([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
        }
        (None, None, Some(c)) => c.k,
        (Some(rows), None, None) => {
            if rows.iter().flatten().any(|v| !v.is_finite()) {
                return Err(err("K", "entries must be finite".into()));
            }
            let [fx, fy] = [rows[0][0], rows[1][1]];
            if !(fx > 0.0 && fy > 0.0) {
                return Err(err("K", format!("fx and fy must be positive, not {fx} and {fy}")));
            }
            if rows[1][0].abs() > 1e-9 {
                return Err(err("K", "row 2 must be [0, fy, cy]".into()));
            }
            let bottom = rows[2];
            if (bottom[0].abs() > 1e-9) || (bottom[1].abs() > 1e-9) || ((bottom[2] - 1.0).abs() > 1e-9) {
                return Err(err("K", format!("the last row must be [0, 0, 1], not {bottom:?}")));
            }
            crate::base::mat3_from_rows(rows)
        }
        (None, Some(fov), None) => {
            if !(fov.is_finite() && fov > 0.0 && fov < 180.0) {
                return Err(err("fov_y_deg", format!("must lie strictly between 0 and 180 degrees, not {fov}")));
            }
            let (cx, cy) = (f64::from(width) / 2.0, f64::from(height) / 2.0);
            let f = cy / (fov.to_radians() / 2.0).tan();
            crate::base::mat3_from_rows([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
        }
    };

    // Distortion only where declared: in the scene file or in the calibration file, not both.
    let distortion = match (&t.distortion, calibration.as_ref().and_then(|c| c.distortion)) {
        (Some(_), Some(_)) => {
            return Err(err("distortion", "the calibration file declares distortion too: give it in one place".into()))
        }
        (Some(c), None) => {
            let d = lens::Distortion::from_coefficients(c).map_err(|m| err("distortion", m))?;
            (!d.is_zero()).then_some(d)
        }
        (None, d) => d,
    };

    let pose = match (t.r, t.t) {
        (Some(r), Some(t)) => Some((r, t)),
        (None, None) => None,
        (None, Some(_)) => return Err(err("R", "missing: R and t must be given together".into())),
        (Some(_), None) => return Err(err("t", "missing: R and t must be given together".into())),
    };
    let pose = match pose {
        None => None,
        Some((rows, tv)) => {
            if rows.iter().flatten().any(|v| !v.is_finite()) {
                return Err(err("R", "entries must be finite".into()));
            }
            let r = crate::base::mat3_from_rows(rows);
            let off =
                (r.transpose() * r - glam::DMat3::IDENTITY).to_cols_array().iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if off > ROTATION_TOLERANCE {
                return Err(err("R", format!("not a rotation: |RᵀR − I| = {off:.3e} > {ROTATION_TOLERANCE:e}")));
            }
            if r.determinant() <= 0.0 {
                return Err(err("R", "not a rotation: det R must be positive (R is a reflection)".into()));
            }
            if tv.iter().any(|v| !v.is_finite()) {
                return Err(err("t", "entries must be finite".into()));
            }
            Some((crate::base::orthonormalize(r), DVec3::from_array(tv)))
        }
    };
    Ok(CameraSpec { k, intrinsics, width, height, distortion, pose })
}

/// The method needs the camera above the plane, looking at its upper side, with the marker in
/// front of it. (R and t are finite here, so plain comparisons suffice.) `field` names where
/// the pose came from.
fn check_pose(camera: &camera::Camera, path: &Path, field: &str) -> Result<()> {
    let center = camera.center();
    if center.z <= 0.0 {
        return Err(Error::input(
            path,
            field,
            format!("the camera is not above the marker plane (its center is at z = {:.6})", center.z),
        ));
    }
    if camera.t.z <= 0.0 {
        return Err(Error::input(path, field, "the marker center is behind the camera (t.z must be positive)"));
    }
    Ok(())
}

fn validate_marker(t: &file::MarkerTable, path: &Path) -> Result<Marker> {
    let err = |field: &str, message: String| Error::input(path, format!("marker.{field}"), message);
    let size = t
        .size
        .as_ref()
        .ok_or_else(|| err("size", "missing (side of the marker's outer black square: 0.053 or \"5.3cm\")".into()))?
        .metres()
        .map_err(|m| err("size", m))?;
    if !(size.is_finite() && size > 0.0) {
        return Err(err("size", format!("must be a positive finite length, not {size}")));
    }
    let corners = match &t.corners {
        None => None,
        Some(list) => {
            let four: [[f64; 2]; 4] = list
                .as_slice()
                .try_into()
                .map_err(|_| err("corners", format!("must be four [x, y] points, not {}", list.len())))?;
            if four.iter().flatten().any(|v| !v.is_finite()) {
                return Err(err("corners", "coordinates must be finite".into()));
            }
            Some(four)
        }
    };
    let orientation = match t.orientation.as_deref() {
        None | Some("apriltag") => MarkerOrientation::AprilTag,
        Some("opencv") => MarkerOrientation::OpenCv,
        Some(other) => {
            return Err(err(
                "orientation",
                format!("must be \"apriltag\" (official tag images) or \"opencv\" (OpenCV's images), not {other:?}"),
            ))
        }
    };
    let artoolkit = t.family.as_deref() == Some(ARTOOLKIT);
    let pattern = match (&t.pattern, artoolkit) {
        (Some(_), false) | (None, false) if t.pattern_ratio.is_some() => {
            return Err(err("pattern_ratio", "only pattern markers (family = \"artoolkit\") have one".into()))
        }
        (Some(_), false) => {
            return Err(err("pattern", "only pattern markers have one: set family = \"artoolkit\"".into()))
        }
        (None, false) => None,
        (None, true) => {
            return Err(err(
                "pattern",
                "missing: \"hiro\", \"kanji\" or a .patt file for family = \"artoolkit\"".into(),
            ))
        }
        (Some(name), true) => {
            if name.trim().is_empty() {
                return Err(err("pattern", "is empty".into()));
            }
            let ratio = t.pattern_ratio.unwrap_or(0.5);
            if !(ratio.is_finite() && ratio > 0.05 && ratio < 0.95) {
                return Err(err("pattern_ratio", format!("must lie between 0.05 and 0.95, not {ratio}")));
            }
            Some(PatternSpec { name: name.clone(), ratio })
        }
    };
    if artoolkit && t.id.is_some() {
        return Err(err("id", "pattern markers have no id: the pattern names the marker".into()));
    }
    if artoolkit && t.orientation.is_some() {
        return Err(err("orientation", "is for AprilTags printed from OpenCV; a pattern sets its own frame".into()));
    }
    Ok(Marker { size, family: t.family.clone(), id: t.id, corners, orientation, pattern })
}

/// The range of printed marker sides umbra expects (as `umbra marker` prints them): 5 mm to 2 m.
pub const PLAUSIBLE_MARKER_M: std::ops::RangeInclusive<f64> = 0.005..=2.0;

/// How many times the marker's side an object may measure before its size looks like a slip.
pub const PLAUSIBLE_OBJECT_TO_MARKER: f64 = 100.0;

/// Warnings for sizes that suggest a unit slip: a marker side outside `PLAUSIBLE_MARKER_M` or an
/// object over `PLAUSIBLE_OBJECT_TO_MARKER` times the marker. Not errors: a synthetic scene may
/// use any unit consistently (the light does not depend on the scale), but a real marker of 53 m
/// is almost always "53" written for 53 mm, which silently turns the light by tens of degrees.
fn size_warnings(table: &file::SceneTable, marker_m: f64, mesh: &mesh::Mesh) -> Vec<crate::warning::Warning> {
    use crate::base::units::describe_length;
    use crate::warning::{code, Warning};
    let mut out = Vec::new();
    let bare_marker = table.marker.as_ref().and_then(|m| m.size.as_ref()).is_some_and(|s| s.is_bare_number());
    if !PLAUSIBLE_MARKER_M.contains(&marker_m) {
        let slip = if !bare_marker {
            String::new()
        } else if marker_m > *PLAUSIBLE_MARKER_M.end() {
            // A bare number is metres; the likely intent is the same digits in mm or cm.
            let v = marker_m;
            format!(" A number without a unit is metres: if you meant {v} mm or {v} cm, write \"{v}mm\" or \"{v}cm\".")
        } else {
            format!(" A number without a unit is metres: if you meant {marker_m} cm, write \"{marker_m}cm\".")
        };
        out.push(Warning::new(
            code::IMPLAUSIBLE_SIZE,
            format!(
                "marker.size: the marker's side is {} — printed markers measure 5 mm to 2 m.{slip}",
                describe_length(marker_m)
            ),
        ));
    }
    let extent = mesh.bounds().map(|(lo, hi)| (hi - lo).max_element()).unwrap_or(0.0);
    if extent > PLAUSIBLE_OBJECT_TO_MARKER * marker_m {
        let object = table.object.as_ref();
        let bare_object = object.is_some_and(|o| {
            o.size.iter().flatten().chain(o.radius.iter()).chain(o.height.iter()).any(|l| l.is_bare_number())
        });
        let key = match object.map(|o| (o.size.is_some(), o.radius.is_some())) {
            Some((true, _)) => "object.size",
            Some((false, true)) => "object.radius",
            _ => "object",
        };
        let hint = if bare_object && !bare_marker {
            " The marker's size has a unit and the object's does not (metres): give the object's unit too, e.g. \"5cm\"."
        } else {
            " Check that the marker and the object are in the same unit (a number without a unit is metres)."
        };
        out.push(Warning::new(
            code::IMPLAUSIBLE_SIZE,
            format!(
                "{key}: the object measures {} across, {:.0} × the marker's side ({}).{hint}",
                describe_length(extent),
                extent / marker_m,
                describe_length(marker_m)
            ),
        ));
    }
    out
}

fn validate_inputs(t: &file::InputsTable, path: &Path, dir: &Path) -> Result<Inputs> {
    let err = |field: &str, message: String| Error::input(path, format!("inputs.{field}"), message);
    let resolve = |field: &str, p: &str| -> Result<PathBuf> {
        if p.trim().is_empty() {
            return Err(err(field, "is an empty path".into()));
        }
        Ok(dir.join(p))
    };
    // No mask file is fine: the mask is then extracted from the photos (frame_with_object), or
    // given on the command line (`--mask PATH`), or not needed at all (`umbra pose`); what
    // needs one and has none says so then (`Scene::mask_path`).
    let mask = t.mask.as_deref().map(|m| resolve("mask", m)).transpose()?;
    if let Some((name, _)) = t.masks.iter().flatten().find(|(name, _)| is_photo_mask(name)) {
        return Err(err(
            &format!("masks.{name}"),
            format!(
                "\"{PHOTO_MASK}\" and names starting with \"{PHOTO_VARIANT_PREFIX}\" are reserved for the masks \
                 extracted from the photos (--mask {PHOTO_MASK}, --mask {PHOTO_VARIANT_PREFIX}NAME)"
            ),
        ));
    }
    let masks = t
        .masks
        .iter()
        .flatten()
        .map(|(name, p)| Ok((name.clone(), resolve(&format!("masks.{name}"), p)?)))
        .collect::<Result<Vec<_>>>()?;
    if let Some([x, y, w, h]) = t.mask_region {
        if [x, y, w, h].iter().any(|v| !v.is_finite()) {
            return Err(err("mask_region", "must be four finite numbers [x, y, w, h]".into()));
        }
        if !(w > 0.0 && h > 0.0) {
            return Err(err("mask_region", format!("width and height must be positive, not {w} and {h}")));
        }
    }
    Ok(Inputs {
        mask,
        masks,
        mask_region: t.mask_region,
        mask_black: t.mask_polarity == Some(file::MaskPolarityField::Black),
        frame: t.frame.as_deref().map(|p| resolve("frame", p)).transpose()?,
        frame_with_object: t.frame_with_object.as_deref().map(|p| resolve("frame_with_object", p)).transpose()?,
        photos: t
            .photos
            .iter()
            .flatten()
            .map(|(name, v)| {
                let field = |key: &str| format!("photos.{name}.{key}");
                if let Some(message) = photo_variant_name_error(name) {
                    return Err(err(&format!("photos.{name}"), message));
                }
                let photo_at = &resolve;
                let with_object = v
                    .frame_with_object
                    .as_deref()
                    .ok_or_else(|| err(&field("frame_with_object"), "missing (the photo with the object)".into()))?;
                Ok(PhotoVariant {
                    name: name.clone(),
                    frame_with_object: photo_at(&field("frame_with_object"), with_object)?,
                    frame: v.frame.as_deref().map(|p| photo_at(&field("frame"), p)).transpose()?,
                    transfer: v.transfer,
                })
            })
            .collect::<Result<Vec<_>>>()?,
    })
}

/// An input file the scene names (`field`, resolved to `path`) that must exist now: a missing
/// one is the scene file's fault, said against the file and the key, with the folder relative
/// paths start from (a path written relative to the shell's folder is the usual slip). Checked
/// where a file is used, not when the scene loads: synthetic sets and `umbra prepare` validate
/// scenes before they write the files those scenes name.
pub fn check_input_exists(scene_file: &Path, dir: &Path, path: &Path, field: &str) -> Result<()> {
    if path.exists() {
        return Ok(());
    }
    let message = if path.is_absolute() && !path.starts_with(dir) {
        format!("{} does not exist", path.display())
    } else {
        let folder = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
        let written = path.strip_prefix(dir).unwrap_or(path);
        format!(
            "{} does not exist (relative paths start from the scene file's folder, {})",
            written.display(),
            folder.display()
        )
    };
    Err(Error::input(scene_file, field, message))
}

fn validate_truth(t: &file::TruthTable, path: &Path) -> Result<Truth> {
    let err = |field: &str, message: String| Error::input(path, format!("truth.{field}"), message);
    let light =
        DVec3::from_array(t.light.ok_or_else(|| err("light", "missing (marker frame, toward the light)".into()))?);
    if !light.is_finite() {
        return Err(err("light", "entries must be finite".into()));
    }
    let length = light.length();
    if length <= 1e-12 {
        return Err(err("light", "must not be the zero vector".into()));
    }
    let light = light / length;
    if light.z <= 0.0 {
        return Err(err("light", "below the marker plane (z must be positive: it points toward the light)".into()));
    }
    let kind = match t.kind {
        Some(file::TruthKindField::Gt) => TruthKind::Gt,
        Some(file::TruthKindField::Egt) => TruthKind::Egt,
        None => return Err(err("kind", "missing (\"gt\" or \"egt\")".into())),
    };
    let radius90_deg = match t.radius90_deg {
        Some(r) if !(r.is_finite() && r > 0.0 && r < 180.0) => {
            return Err(err("radius90_deg", format!("must be an angle in degrees between 0 and 180, not {r}")))
        }
        r => r,
    };
    Ok(Truth { light, kind, radius90_deg })
}
