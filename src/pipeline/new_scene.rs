//! A scene written for a photo (`umbra new`, the app's File → New scene): the camera from the
//! photo (its size, and its EXIF focal length, a calibration file or a field of view), the
//! marker detected in it, the object, and the photos, in a short commented file whose paths are
//! relative to it. The draft is loaded as any scene is, pose included, before it is offered, so
//! a written file always works; what cannot be guessed (the printed marker's size) is asked for
//! with the markers found listed.

use std::path::{Path, PathBuf};

use crate::base::images::read_upright_size;
use crate::base::units::parse_length_m;
use crate::error::{Error, Result};
use crate::scene::edit::relative_to;
use crate::scene::{Scene, ARTOOLKIT};
use crate::warning::Warning;

/// Where the camera's intrinsics come from.
#[derive(Debug, Clone, PartialEq)]
pub enum NewIntrinsics {
    /// The photo's EXIF 35 mm equivalent focal length, the principal point at the centre.
    Exif,
    /// An OpenCV calibration file (referenced from the scene; its K is read with OpenCV's pixel
    /// convention turned into umbra's: cx, cy + 0.5).
    Calibration(PathBuf),
    /// A vertical field of view, degrees.
    FovDeg(f64),
}

/// Which marker the scene stands on: `tag36h11:8`, `tag36h11` (the largest of that family),
/// `artoolkit:hiro`.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerChoice {
    pub family: String,
    pub id: Option<u32>,
    /// For `artoolkit`: "hiro", "kanji" or a `.patt` file.
    pub pattern: Option<String>,
}

impl MarkerChoice {
    /// Reads `FAMILY[:ID]` or `artoolkit:PATTERN`; the error says what was expected.
    pub fn parse(text: &str) -> std::result::Result<MarkerChoice, String> {
        let (family, rest) = match text.trim().split_once(':') {
            Some((f, r)) => (f.trim(), Some(r.trim())),
            None => (text.trim(), None),
        };
        if family == ARTOOLKIT {
            let pattern = rest.filter(|p| !p.is_empty()).ok_or_else(|| {
                format!("{text:?}: an ARToolKit marker names its pattern: artoolkit:hiro, artoolkit:kanji or artoolkit:FILE.patt")
            })?;
            return Ok(MarkerChoice { family: ARTOOLKIT.into(), id: None, pattern: Some(pattern.into()) });
        }
        let known = crate::pose::detect::family_by_name(family).ok_or_else(|| {
            let names: Vec<&str> = crate::pose::detect::families().iter().map(|f| f.name).collect();
            format!("{family:?} is not a marker family umbra reads ({}, or artoolkit:PATTERN)", names.join(", "))
        })?;
        let id = match rest {
            None | Some("") => None,
            Some(id) => Some(
                id.parse::<u32>().map_err(|_| format!("{id:?} is not a tag id (write FAMILY:ID, e.g. tag36h11:8)"))?,
            ),
        };
        Ok(MarkerChoice { family: known.name.to_string(), id, pattern: None })
    }
}

/// The object of a new scene, lengths as written (each a length with its unit).
#[derive(Debug, Clone, PartialEq)]
pub enum NewObjectSpec {
    /// Extents along x, y, z.
    Box([String; 3]),
    Cylinder {
        radius: String,
        height: String,
    },
    Sphere {
        radius: String,
    },
    Gltf(PathBuf),
}

impl NewObjectSpec {
    /// Reads `box:5cm` (a cube), `box:4cm,6cm,12cm`, `cylinder:RADIUS,HEIGHT`, `sphere:RADIUS` or
    /// the path of a `.glb` / `.gltf` model; every length needs its unit.
    pub fn parse(text: &str) -> std::result::Result<NewObjectSpec, String> {
        let t = text.trim();
        let lower = t.to_ascii_lowercase();
        if lower.ends_with(".glb") || lower.ends_with(".gltf") {
            return Ok(NewObjectSpec::Gltf(PathBuf::from(t)));
        }
        let usage = "box:5cm, box:4cm,6cm,12cm, cylinder:RADIUS,HEIGHT, sphere:RADIUS or a .glb/.gltf file";
        let (kind, rest) = t.split_once(':').ok_or_else(|| format!("{text:?}: write the object as {usage}"))?;
        let lengths: Vec<String> = rest.split(',').map(|s| s.trim().to_string()).collect();
        for l in &lengths {
            let m = parse_length_m(l)?;
            if m <= 0.0 {
                return Err(format!("{l:?}: an object's lengths are positive"));
            }
        }
        let take = |n: usize| -> std::result::Result<Vec<String>, String> {
            if lengths.len() == n {
                Ok(lengths.clone())
            } else {
                Err(format!("{text:?}: {kind} takes {n} length{} ({usage})", if n == 1 { "" } else { "s" }))
            }
        };
        match kind.trim() {
            "box" | "cube" if lengths.len() == 1 => {
                Ok(NewObjectSpec::Box([lengths[0].clone(), lengths[0].clone(), lengths[0].clone()]))
            }
            "box" => {
                let l = take(3)?;
                Ok(NewObjectSpec::Box([l[0].clone(), l[1].clone(), l[2].clone()]))
            }
            "cylinder" => {
                let l = take(2)?;
                Ok(NewObjectSpec::Cylinder { radius: l[0].clone(), height: l[1].clone() })
            }
            "sphere" => Ok(NewObjectSpec::Sphere { radius: take(1)?[0].clone() }),
            other => Err(format!("{other:?} is not an object kind: write the object as {usage}")),
        }
    }
}

/// What a new scene is made from.
#[derive(Debug, Clone, PartialEq)]
pub struct NewSceneRequest {
    /// Where the scene will be written (relative paths in it start from its folder).
    pub scene_path: PathBuf,
    /// The photo with the marker (and without the object when `frame_with_object` is given).
    pub frame: PathBuf,
    /// The same view with the real object, for the shadow from the photos (`--mask photo`).
    pub frame_with_object: Option<PathBuf>,
    /// A shadow mask of the view already made (`[inputs] mask`).
    pub mask: Option<PathBuf>,
    /// `None`: the largest marker of the default families.
    pub marker: Option<MarkerChoice>,
    /// The printed marker's side with its unit (`"5.3cm"`); `None` lists the markers and asks.
    pub size: Option<String>,
    /// `None`: a cube of the marker's side.
    pub object: Option<NewObjectSpec>,
    pub intrinsics: NewIntrinsics,
}

/// A new scene, checked: the file's text, the scene it loads as (pose solved) and what to tell
/// the user.
#[derive(Debug, Clone)]
pub struct NewSceneDraft {
    pub text: String,
    pub scene: Scene,
    /// Warnings the scene raises (a unit slip, the object outside the image, K from EXIF).
    pub warnings: Vec<Warning>,
}

/// The marker side used to detect the markers before the size is known: detection and the
/// choice of marker do not depend on it.
const PROBE_SIZE: &str = "10cm";

/// Drafts the scene `request` describes and loads it (the marker detected, the pose solved).
/// Errors name the command-line flag at fault (`--size`, `--marker`, `--frame` …); without a
/// size, the error lists the markers found.
pub fn draft_new_scene(request: &NewSceneRequest) -> Result<NewSceneDraft> {
    let flag = |name: &str, message: String| Error::input("command line", name, message);
    // The sizes from the headers: the pixels are read when the draft loads.
    let (width, height) = read_upright_size(&request.frame, "--frame")?;
    if let Some(with) = &request.frame_with_object {
        let (w, h) = read_upright_size(with, "--frame-with-object")?;
        if (w, h) != (width, height) {
            return Err(flag(
                "--frame-with-object",
                format!("{}: {w} × {h} pixels, but the frame is {width} × {height}", with.display()),
            ));
        }
    }
    if let Some(mask) = request.mask.as_ref().filter(|m| !m.is_file()) {
        return Err(flag("--mask", format!("{} does not exist", mask.display())));
    }
    match &request.intrinsics {
        NewIntrinsics::Exif if crate::base::images::exif_focal_35mm(&request.frame).is_none() => {
            return Err(flag(
                "--calibration",
                format!(
                    "{} has no EXIF focal length to take K from: give the camera's calibration (--calibration \
                     FILE, OpenCV's YAML or JSON) or its vertical field of view (--fov DEG)",
                    request.frame.display()
                ),
            ))
        }
        NewIntrinsics::FovDeg(f) if !(f.is_finite() && *f > 0.0 && *f < 180.0) => {
            return Err(flag("--fov", format!("must lie strictly between 0 and 180 degrees, not {f}")))
        }
        NewIntrinsics::Calibration(p) if !p.is_file() => {
            return Err(flag("--calibration", format!("{} does not exist", p.display())))
        }
        _ => {}
    }
    if let Some(size) = &request.size {
        let m = parse_length_m(size).map_err(|m| flag("--size", m))?;
        if !(m > 0.0) {
            return Err(flag("--size", format!("{size:?}: the marker's side is positive")));
        }
    }

    // First with the marker as asked (or any), to see what the photo holds.
    let size = request.size.clone().unwrap_or_else(|| PROBE_SIZE.to_string());
    let probe = scene_text(request, (width, height), request.marker.as_ref(), &size);
    let scene =
        crate::pipeline::scene_from_toml_str(&probe, &request.scene_path).map_err(|e| as_request_error(e, request))?;
    let report = scene.pose.clone().ok_or_else(|| flag("--frame", "no pose was solved from the marker".into()))?;
    let chosen = MarkerChoice {
        family: report.family.clone().unwrap_or_else(|| "tag36h11".into()),
        id: report.id,
        pattern: report.pattern.clone(),
    };
    let found = found_list(&report);
    if request.size.is_none() {
        return Err(flag(
            "--size",
            format!(
                "measure the side of the black square of {} on the print and give it with its unit (--size 5.3cm); \
                 found in {}: {found}",
                marker_name(&chosen),
                request.frame.display()
            ),
        ));
    }
    // Then with the marker found written out, so the scene keeps choosing it; loaded again
    // (the marker detected again) only when that changed the text.
    let (text, scene) = if request.marker.as_ref() == Some(&chosen) {
        (probe, scene)
    } else {
        let text = scene_text(request, (width, height), Some(&chosen), &size);
        let scene = crate::pipeline::scene_from_toml_str(&text, &request.scene_path)
            .map_err(|e| as_request_error(e, request))?;
        (text, scene)
    };
    let mut warnings = scene.warnings.clone();
    warnings.extend(super::object_outside_image(&scene));
    warnings.extend(super::intrinsics_warning(&scene));
    Ok(NewSceneDraft { text, scene, warnings })
}

/// An error of the drafted scene said against the request: the draft exists only in memory, so
/// its file name would point nowhere.
fn as_request_error(e: Error, request: &NewSceneRequest) -> Error {
    match e {
        Error::Input { file, field, message } if file == request.scene_path => {
            let flag = match field.as_str() {
                "inputs.frame" => "--frame",
                "inputs.frame_with_object" => "--frame-with-object",
                "inputs.mask" => "--mask",
                "marker.size" => "--size",
                f if f.starts_with("marker.") => "--marker",
                f if f.starts_with("object.") => "--object",
                f if f.starts_with("camera.") => "--calibration",
                _ => "scene",
            };
            // The draft's keys are the command's flags here.
            let message = message.replace("set [marker] family = ", "give --marker ");
            Error::input("command line", flag, message)
        }
        other => other,
    }
}

fn marker_name(m: &MarkerChoice) -> String {
    match (&m.pattern, m.id) {
        (Some(p), _) => format!("{} pattern {p}", m.family),
        (None, Some(id)) => format!("{} id {id}", m.family),
        (None, None) => m.family.clone(),
    }
}

/// "tag36h11 id 8 (the largest), tag36h11 id 3".
fn found_list(report: &crate::scene::pose_report::PoseReport) -> String {
    if report.markers_found.is_empty() {
        return match (&report.family, &report.pattern) {
            (Some(f), Some(p)) => format!("{f} pattern {p}"),
            (Some(f), None) => format!("{f} id {}", report.id.map_or("?".into(), |i| i.to_string())),
            _ => "the marker".into(),
        };
    }
    // Largest first: the default choice, and the tags a photo shows best.
    let mut found: Vec<_> = report.markers_found.iter().collect();
    found.sort_by(|a, b| b.area_px.total_cmp(&a.area_px));
    const LISTED: usize = 8;
    let mut listed: Vec<String> = found
        .iter()
        .take(LISTED)
        .map(|m| format!("{} id {} ({:.0} px)", m.family, m.id, m.area_px.max(0.0).sqrt()))
        .collect();
    if found.len() > LISTED {
        listed.push(format!("and {} more", found.len() - LISTED));
    }
    listed.join(", ")
}

/// A TOML string literal.
fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// The scene file's text: short, each key commented, paths relative to the scene's folder.
fn scene_text(
    request: &NewSceneRequest,
    (width, height): (u32, u32),
    marker: Option<&MarkerChoice>,
    size: &str,
) -> String {
    let dir = match request.scene_path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let rel = |p: &Path| quoted(&relative_to(p, &dir));
    let mut out = String::new();
    let frame_name = request
        .frame
        .file_name()
        .map_or_else(|| request.frame.display().to_string(), |n| n.to_string_lossy().into_owned());
    out += &format!(
        "# A scene written by `umbra new` from {frame_name}. Lengths are metres, or strings with\n\
         # their unit (\"5.3cm\", \"53mm\"); paths start from this file's folder. Every key: docs/formats.md.\n\n"
    );
    out += "[camera]\n";
    out += &format!(
        "image_size = [{width}, {height}]{}# the photo's width and height, upright\n",
        pad(&format!("image_size = [{width}, {height}]"))
    );
    match &request.intrinsics {
        NewIntrinsics::Exif => {
            out += "# K from the photo's EXIF focal length; a calibration is better (docs/calibration.md):\n";
            out +=
                "# calibration = \"camera.yaml\"    # OpenCV's file: its K is read with cx, cy + 0.5 (pixel centres)\n";
        }
        NewIntrinsics::Calibration(p) => {
            let line = format!("calibration = {}", rel(p));
            out += &format!("{line}{}# OpenCV's calibration: K read with cx, cy + 0.5 (pixel centres)\n", pad(&line));
        }
        NewIntrinsics::FovDeg(f) => {
            let line = format!("fov_y_deg = {f}");
            out += &format!("{line}{}# vertical field of view; the principal point at the centre\n", pad(&line));
        }
    }
    out += "# R and t are left out: the pose is solved from the marker in the frame (umbra pose).\n\n";

    out += "[marker]\n";
    let line = format!("size = {}", quoted(size.trim()));
    out += &format!("{line}{}# side of the outer black square, as measured on the print\n", pad(&line));
    if let Some(m) = marker {
        let line = format!("family = {}", quoted(&m.family));
        out += &format!("{line}{}# detect only this family\n", pad(&line));
        if let Some(p) = &m.pattern {
            let written = if p.ends_with(".patt") { relative_to(Path::new(p), &dir) } else { p.clone() };
            let line = format!("pattern = {}", quoted(&written));
            out += &format!("{line}\n");
        }
        if let Some(id) = m.id {
            let line = format!("id = {id}");
            out += &format!("{line}{}# this tag (others in view are ignored)\n", pad(&line));
        }
    }
    out += "\n[object]\n";
    let cube = [size.trim().to_string(), size.trim().to_string(), size.trim().to_string()];
    let (object_lines, note) = match request.object.as_ref() {
        None => (
            vec!["kind = \"box\"".to_string(), format!("size = [{}]", cube.map(|s| quoted(&s)).join(", "))],
            " (a cube of the marker's side: give yours)",
        ),
        Some(NewObjectSpec::Box(s)) => {
            (vec!["kind = \"box\"".to_string(), format!("size = [{}]", s.clone().map(|s| quoted(&s)).join(", "))], "")
        }
        Some(NewObjectSpec::Cylinder { radius, height }) => (
            vec![
                "kind = \"cylinder\"".to_string(),
                format!("radius = {}", quoted(radius)),
                format!("height = {}", quoted(height)),
            ],
            "",
        ),
        Some(NewObjectSpec::Sphere { radius }) => {
            (vec!["kind = \"sphere\"".to_string(), format!("radius = {}", quoted(radius))], "")
        }
        Some(NewObjectSpec::Gltf(p)) => (vec!["kind = \"gltf\"".to_string(), format!("path = {}", rel(p))], ""),
    };
    for (i, line) in object_lines.iter().enumerate() {
        if i == 0 {
            out += &format!("{line}{}# the object standing on the marker's centre{note}\n", pad(line));
        } else {
            out += &format!("{line}\n");
        }
    }
    out += "# position = [\"0cm\", \"0cm\"]       # its base centre on the marker's plane, if not the centre\n";
    out += "# yaw_deg = 0                     # its turn about the marker's z axis\n\n";

    out += "[inputs]\n";
    let line = format!("frame = {}", rel(&request.frame));
    out += &format!("{line}{}# the photo the marker is detected in\n", pad(&line));
    match &request.frame_with_object {
        Some(p) => {
            let line = format!("frame_with_object = {}", rel(p));
            out += &format!("{line}{}# the same view with the real object: the shadow comes from the photos\n", pad(&line));
        }
        None => out += "# frame_with_object = \"with_object.jpg\"  # the same view with the real object: the shadow from the photos\n",
    }
    match &request.mask {
        Some(p) => {
            let line = format!("mask = {}", rel(p));
            out += &format!("{line}{}# the shadow mask (white = shadow)\n", pad(&line));
        }
        None => {
            out += "# mask = \"mask.png\"               # a shadow estimator's mask (or umbra estimate --mask PATH)\n"
        }
    }
    out
}

/// Spaces after `line` so the comments line up in a column (at least one).
fn pad(line: &str) -> String {
    " ".repeat(34usize.saturating_sub(line.chars().count()).max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marker_choices_read_family_id_and_pattern() {
        assert_eq!(
            MarkerChoice::parse("tag36h11:8").unwrap(),
            MarkerChoice { family: "tag36h11".into(), id: Some(8), pattern: None }
        );
        assert_eq!(MarkerChoice::parse("tag25h9").unwrap().id, None);
        assert_eq!(MarkerChoice::parse("artoolkit:hiro").unwrap().pattern.as_deref(), Some("hiro"));
        assert!(MarkerChoice::parse("artoolkit").unwrap_err().contains("pattern"));
        assert!(MarkerChoice::parse("tag99h1:3").unwrap_err().contains("tag36h11"));
        assert!(MarkerChoice::parse("tag36h11:x").unwrap_err().contains("not a tag id"));
    }

    #[test]
    fn objects_read_with_their_units() {
        assert_eq!(
            NewObjectSpec::parse("box:5cm").unwrap(),
            NewObjectSpec::Box(["5cm".into(), "5cm".into(), "5cm".into()])
        );
        assert_eq!(
            NewObjectSpec::parse("cylinder:2.5cm,10cm").unwrap(),
            NewObjectSpec::Cylinder { radius: "2.5cm".into(), height: "10cm".into() }
        );
        assert_eq!(NewObjectSpec::parse("chair.GLB").unwrap(), NewObjectSpec::Gltf("chair.GLB".into()));
        assert!(NewObjectSpec::parse("box:5").unwrap_err().contains("no unit"));
        assert!(NewObjectSpec::parse("box:1cm,2cm").unwrap_err().contains("3 lengths"));
        assert!(NewObjectSpec::parse("cone:1cm").unwrap_err().contains("not an object kind"));
        assert!(NewObjectSpec::parse("sphere:-1cm").unwrap_err().contains("positive"));
    }
}
