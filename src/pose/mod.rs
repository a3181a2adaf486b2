//! Stage 0b: the AR system of thesis 4.1.1 — the camera pose from the marker in the frame.
//!
//! `quads` finds the candidate squares, `decode` reads AprilTags from them and `pattern` matches
//! ARToolKit patterns, `detect` runs them (and tracks a marker in video), `refine` moves corners to
//! lines fitted to the outer square's edges; `solve` turns four corners into R, t (homography,
//! IPPE's two-fold ambiguity, Levenberg–Marquardt). [`resolve`] gives a parsed scene its pose
//! (the pipeline's `load_scene` calls it); [`pose_from_corners`] is what the app calls with four
//! clicked corners.

pub mod decode;
pub mod detect;
pub mod pattern;
pub mod quads;
pub mod refine;
pub mod solve;
pub mod tags;
pub mod uncertainty;

use std::path::Path;

use glam::{DMat3, DVec2};

use crate::scene::lens::Distortion;
pub use crate::scene::pose_report::{FoundMarker, IntrinsicsSource, PoseReport, PoseSource};
use crate::scene::{ParsedScene, Scene};
use refine::GrayF;
pub use solve::{SolveError, SquarePose};

use crate::warning::{code, Warning};
use crate::{Error, Result};

/// The pose of a marker of side `size` from four corners seen in the frame (marker-frame order
/// (−, −), (+, −), (+, +), (−, +), umbra's pixel convention), for a camera with intrinsics `k`
/// and, if declared, lens distortion (removed from the corners first). The app calls this with
/// four clicked corners.
pub fn pose_from_corners(
    k: &DMat3,
    distortion: Option<&Distortion>,
    size: f64,
    corners: &[[f64; 2]; 4],
) -> std::result::Result<SquarePose, SolveError> {
    let seen = corners.map(DVec2::from_array);
    solve::check_corners(&seen, 2.0)?;
    let pinhole = match distortion {
        Some(d) => seen.map(|c| d.undistort_pixel(k, c)),
        None => seen,
    };
    solve::solve_square(k, size, &pinhole)
}

/// The scene with its camera pose resolved: R and t from the file when it gives them, else
/// solved from `[marker] corners`, else from the marker detected in `inputs.frame`.
pub fn resolve(parsed: ParsedScene) -> Result<Scene> {
    if let Some((r, t)) = parsed.given_pose {
        return parsed.with_pose(r, t, None, "camera.t");
    }
    let frame_field = if parsed.inputs.frame.is_some() { "inputs.frame" } else { "inputs.frame_with_object" };
    let frame = parsed.inputs.frame.as_deref().or(parsed.inputs.frame_with_object.as_deref());
    if let (Some(frame), None) = (frame, &parsed.marker.corners) {
        crate::scene::check_input_exists(&parsed.path, &parsed.dir, frame, frame_field)?;
    }
    let (report, warnings) = solve_scene_pose_with_warnings(&PoseInputs {
        scene_file: &parsed.path,
        scene_dir: &parsed.dir,
        k: parsed.k,
        intrinsics: parsed.intrinsics,
        transfer: parsed.transfer,
        width: parsed.width,
        height: parsed.height,
        distortion: parsed.distortion.as_ref(),
        marker: &parsed.marker,
        // A scene of one photo (the photo mask's single route) shows the marker in it.
        frame,
        frame_field,
    })?;
    let field = match report.source {
        PoseSource::Corners => "marker.corners",
        PoseSource::Detected if parsed.inputs.frame.is_some() => "inputs.frame",
        PoseSource::Detected => "inputs.frame_with_object",
    };
    let (r, t) = (report.rotation(), report.translation());
    let mut scene = parsed.with_pose(r, t, Some(report), field)?;
    scene.warnings.extend(warnings);
    Ok(scene)
}

/// What [`solve_scene_pose`] needs of a scene (the intrinsics are resolved, the pose is not).
pub struct PoseInputs<'a> {
    /// The scene file, named in errors.
    pub scene_file: &'a Path,
    /// Its folder (a `.patt` file's path starts there).
    pub scene_dir: &'a Path,
    pub k: DMat3,
    /// Where `k` came from (reported).
    pub intrinsics: IntrinsicsSource,
    /// How the frame's values relate to light (the edges are located in linear light).
    pub transfer: crate::base::images::Transfer,
    pub width: u32,
    pub height: u32,
    pub distortion: Option<&'a Distortion>,
    pub marker: &'a crate::scene::Marker,
    pub frame: Option<&'a Path>,
    /// The frame's field, named in errors.
    pub frame_field: &'static str,
}

/// Standard deviation, pixels per coordinate, assumed for corners clicked by hand (as for
/// clicked edges, `annotate::edge`).
pub const CLICK_SIGMA_PX: f64 = 1.0;

/// Margin, pixels, a marker's corners must keep from the frame's edge.
pub const EDGE_MARGIN_PX: f64 = 1.0;

/// Solves the scene's camera pose: from `[marker] corners` when given, else by detecting the
/// marker in `frame` (the scene's `id` if given, else the largest marker).
pub fn solve_scene_pose(p: &PoseInputs) -> Result<PoseReport> {
    Ok(solve_scene_pose_with_warnings(p)?.0)
}

/// [`solve_scene_pose`], with the warnings about the marker it chose
/// ([`code::MARKER_FAMILY_AMBIGUOUS`]; [`resolve`] adds them to the scene's).
pub fn solve_scene_pose_with_warnings(p: &PoseInputs) -> Result<(PoseReport, Vec<Warning>)> {
    let file = p.scene_file;
    let size = p.marker.size;
    let to_report = |pose: &SquarePose| {
        (crate::base::mat3_rows(pose.r), pose.t.to_array(), pose.reprojection_error_px, pose.alternative_error_px)
    };
    let in_frame = |c: &DVec2| {
        c.x >= EDGE_MARGIN_PX
            && c.y >= EDGE_MARGIN_PX
            && c.x <= f64::from(p.width) - EDGE_MARGIN_PX
            && c.y <= f64::from(p.height) - EDGE_MARGIN_PX
    };

    if let Some(corners) = p.marker.corners {
        if let Some((i, c)) = corners.iter().enumerate().find(|(_, c)| !in_frame(&DVec2::from_array(**c))) {
            return Err(Error::input(
                file,
                "marker.corners",
                format!(
                    "corner {} at [{}, {}] lies outside the {} × {} frame: the marker is partly out of the frame",
                    i + 1,
                    c[0],
                    c[1],
                    p.width,
                    p.height
                ),
            ));
        }
        let pose = pose_from_corners(&p.k, p.distortion, size, &corners)
            .map_err(|e| Error::input(file, "marker.corners", e.to_string()))?;
        let (r, t, err, alt) = to_report(&pose);
        let sigma = uncertainty::from_clicks(&p.k, p.distortion, size, &corners, CLICK_SIGMA_PX);
        let report = PoseReport {
            source: PoseSource::Corners,
            r,
            t,
            reprojection_error_px: err,
            alternative_error_px: alt,
            family: p.marker.family.clone(),
            id: p.marker.id,
            corners,
            detector_corners: None,
            edge_rms_px: None,
            chosen_by: "scene corners".into(),
            markers_found: Vec::new(),
            rotation_sigma_deg: sigma.map(|s| s.rotation_sigma_deg),
            translation_sigma: sigma.map(|s| s.translation_sigma),
            corner_sigma_px: sigma.map(|s| s.corner_sigma_px),
            intrinsics: p.intrinsics,
            pattern: p.marker.pattern.as_ref().map(|s| s.name.clone()),
            pattern_confidence: None,
        };
        return Ok((report, Vec::new()));
    }

    let frame = p.frame.ok_or_else(|| {
        Error::input(
            file,
            "camera.R",
            "no camera pose: give R and t, [marker] corners, or inputs.frame to detect the marker in",
        )
    })?;
    let img = crate::base::images::read_image(frame, p.frame_field)?;
    let gray = img.to_luma8();
    if gray.dimensions() != (p.width, p.height) {
        let upright = if crate::base::images::stored_orientation(frame).is_some() {
            " (upright, after its EXIF orientation: camera.image_size is the upright size)"
        } else {
            ""
        };
        return Err(Error::input(
            file,
            p.frame_field,
            format!(
                "the frame is {} × {} pixels{upright} but camera.image_size is {} × {}",
                gray.width(),
                gray.height(),
                p.width,
                p.height
            ),
        ));
    }
    let linear = GrayF::from_image(&img, p.transfer);
    let frame_name = frame.display().to_string();
    let (found, phantoms) = match &p.marker.pattern {
        Some(spec) => {
            let pattern = pattern::Pattern::named(&spec.name, p.scene_dir)
                .map_err(|m| Error::input(file, "marker.pattern", m))?;
            let found = pattern::detect_pattern(&img.to_rgb8(), &gray, &linear, &pattern, spec.ratio)
                .map_err(|e| Error::input(file, p.frame_field, e))?;
            if found.is_empty() {
                return Err(Error::input(
                    file,
                    p.frame_field,
                    format!(
                        "{frame_name}: no {} pattern marker found (confidence {} needed); if it is in the frame, \
                         click its corners ([marker] corners)",
                        spec.name,
                        pattern::MIN_CONFIDENCE
                    ),
                ));
            }
            (found, Vec::new())
        }
        None => detect_tags(p, &gray, &linear, &frame_name)?,
    };
    let markers_found: Vec<FoundMarker> =
        found.iter().map(|m| FoundMarker { family: m.family.clone(), id: m.id, area_px: m.area_px }).collect();
    let list = || markers_found.iter().map(|m| format!("{} id {}", m.family, m.id)).collect::<Vec<_>>().join(", ");
    let (chosen, chosen_by) = match p.marker.id {
        Some(id) => {
            let m = found.iter().filter(|m| m.id == id).max_by(|a, b| a.area_px.total_cmp(&b.area_px)).ok_or_else(
                || {
                    let hint = family_hint(p, &gray, &linear, &phantoms);
                    let message = format!("{frame_name}: no marker with id {id} (found: {}){hint}", list());
                    Error::input(file, "marker.id", message)
                },
            )?;
            (m, "scene id".to_string())
        }
        None => {
            let m = found
                .iter()
                .max_by(|a, b| a.area_px.total_cmp(&b.area_px))
                .ok_or_else(|| Error::input(file, p.frame_field, format!("{frame_name}: no marker found")))?;
            (m, if found.len() == 1 { "only marker".to_string() } else { format!("largest of {}", found.len()) })
        }
    };
    let report = detected_pose(p, chosen, chosen_by, markers_found, &frame_name)?;
    // Only where the scene named no family: a named family was searched alone, so no other
    // family's read can share the chosen square.
    let warnings: Vec<Warning> = match (&p.marker.family, &p.marker.pattern) {
        (None, None) => family_ambiguity(chosen, &found, detect::DEFAULT_FAMILIES).into_iter().collect(),
        _ => Vec::new(),
    };
    Ok((report, warnings))
}

/// The pose report of the marker `chosen` among those found in the frame `frame_name` (how it
/// was chosen, and the markers found, reported as given): its corners in the scene's marker
/// orientation, the pose solved from them and its uncertainty from the refined edges. A video's
/// tracker calls this for every frame.
pub fn detected_pose(
    p: &PoseInputs,
    chosen: &detect::Detected,
    chosen_by: String,
    markers_found: Vec<FoundMarker>,
    frame_name: &str,
) -> Result<PoseReport> {
    let file = p.scene_file;
    let size = p.marker.size;
    let in_frame = |c: &DVec2| {
        c.x >= EDGE_MARGIN_PX
            && c.y >= EDGE_MARGIN_PX
            && c.x <= f64::from(p.width) - EDGE_MARGIN_PX
            && c.y <= f64::from(p.height) - EDGE_MARGIN_PX
    };
    let corners = chosen.corners();
    let label = match &p.marker.pattern {
        Some(spec) => format!("{} pattern {}", chosen.family, spec.name),
        None => format!("{} id {}", chosen.family, chosen.id),
    };
    if let Some((i, c)) = corners.iter().enumerate().find(|(_, c)| !in_frame(c)) {
        return Err(Error::input(
            file,
            p.frame_field,
            format!(
                "{frame_name}: marker {label} is partly out of the frame (corner {} at [{:.1}, {:.1}])",
                i + 1,
                c.x,
                c.y
            ),
        ));
    }
    // A tag printed from OpenCV's image is the official one turned by 180°: its frame's corner
    // (−, −) is the official (+, +), and so on around.
    let turn = match p.marker.orientation {
        crate::scene::MarkerOrientation::AprilTag => 0,
        crate::scene::MarkerOrientation::OpenCv => 2,
    };
    let corners: [[f64; 2]; 4] = std::array::from_fn(|i| corners[(i + turn) % 4].to_array());
    let raw_corners: [[f64; 2]; 4] = std::array::from_fn(|i| chosen.raw_corners[(i + turn) % 4].to_array());
    let lines = chosen.lines.map(|l| -> [refine::EdgeLine; 4] { std::array::from_fn(|i| l[(i + turn) % 4]) });
    let pose = pose_from_corners(&p.k, p.distortion, size, &corners)
        .map_err(|e| Error::input(file, p.frame_field, format!("{frame_name}: marker {label}: {e}")))?;
    let (r, t, err, alt) =
        (crate::base::mat3_rows(pose.r), pose.t.to_array(), pose.reprojection_error_px, pose.alternative_error_px);
    let sigma = lines.as_ref().and_then(|lines| uncertainty::from_lines(&p.k, p.distortion, size, lines));
    let report = PoseReport {
        source: PoseSource::Detected,
        r,
        t,
        reprojection_error_px: err,
        alternative_error_px: alt,
        family: Some(chosen.family.clone()),
        id: p.marker.pattern.is_none().then_some(chosen.id),
        corners,
        detector_corners: Some(raw_corners),
        edge_rms_px: chosen.edge_rms_px,
        chosen_by,
        markers_found,
        rotation_sigma_deg: sigma.map(|s| s.rotation_sigma_deg),
        translation_sigma: sigma.map(|s| s.translation_sigma),
        corner_sigma_px: sigma.map(|s| s.corner_sigma_px),
        intrinsics: p.intrinsics,
        pattern: p.marker.pattern.as_ref().map(|s| s.name.clone()),
        pattern_confidence: p.marker.pattern.as_ref().map(|_| f64::from(chosen.decision_margin)),
    };
    Ok(report)
}

/// [`code::MARKER_FAMILY_AMBIGUOUS`] when a tag of another family than `chosen`'s was read on
/// `chosen`'s square (`searched`: the families searched, none named by the scene). Two true
/// tags never share a square, so one of the reads is a misread of the other's cells, and which
/// is the print cannot be told from the codes: only the scene can say which family was
/// printed. (Reads of a family with fewer bits on the square of one with more are already
/// dropped by the detector, `detect::detect_all`; what is left is two families of as many bits,
/// tag36h11 and tag36h10, whose codes come within 4 bits of each other, or a worn print.)
fn family_ambiguity(chosen: &detect::Detected, found: &[detect::Detected], searched: &[&str]) -> Option<Warning> {
    let others: Vec<String> = found
        .iter()
        .filter(|m| m.family != chosen.family && detect::shares_square(&m.raw_corners, &chosen.raw_corners))
        .map(|m| format!("{} id {}", m.family, m.id))
        .collect();
    if others.is_empty() {
        return None;
    }
    Some(Warning::new(
        code::MARKER_FAMILY_AMBIGUOUS,
        format!(
            "the pose uses {} id {}, but {} was also read on its square; the scene names no [marker] family, so {} \
             were searched, and one read is a misread of the other's cells: set [marker] family to the family printed",
            chosen.family,
            chosen.id,
            others.join(" and "),
            searched.join(", ")
        ),
    ))
}

/// A sentence for the errors of a frame where the scene's family found no marker (or not its
/// id), naming the family the frame's markers seem to be of: the tags whose squares held reads
/// dropped as phantoms, else, where the scene named a family, the tags of the other default
/// families in the frame (detected for this message only: a user who set the wrong family is
/// told which one the print is). Empty where there is nothing to name.
fn family_hint(p: &PoseInputs, gray: &image::GrayImage, linear: &GrayF, phantoms: &[detect::Phantom]) -> String {
    let mut seen: Vec<(String, u32)> = phantoms.iter().map(|m| (m.within.0.to_string(), m.within.1)).collect();
    if seen.is_empty() {
        let Some(searched) = p.marker.family.as_deref().and_then(detect::family_by_name) else { return String::new() };
        let others: Vec<&str> = detect::DEFAULT_FAMILIES.iter().copied().filter(|f| *f != searched.name).collect();
        let found = detect::detect(gray, linear, &others).unwrap_or_default();
        seen = found.into_iter().map(|m| (m.family, m.id)).collect();
    }
    seen.dedup();
    let Some((family, _)) = seen.first() else { return String::new() };
    let tags: Vec<String> = seen.iter().map(|(f, id)| format!("{f} id {id}")).collect();
    let dropped = match phantoms.first() {
        Some(m) => format!(
            " ({} read(s) of {} on their squares were dropped as misreads of their cells)",
            phantoms.len(),
            m.family
        ),
        None => String::new(),
    };
    format!("; the frame shows {}{dropped}: if that is the marker, set [marker] family = \"{family}\"", tags.join(", "))
}

/// The AprilTags of the scene's family (or the default families) in the frame; an error when
/// none is found, saying whether one is cut by the frame's edge.
/// Also returns the reads dropped as phantoms (`detect::Detections::phantoms`), which the errors
/// name.
fn detect_tags(
    p: &PoseInputs,
    gray: &image::GrayImage,
    linear: &GrayF,
    frame_name: &str,
) -> Result<(Vec<detect::Detected>, Vec<detect::Phantom>)> {
    let file = p.scene_file;
    let family_names: Vec<&str> = match &p.marker.family {
        Some(name) => {
            let info = detect::family_by_name(name).ok_or_else(|| {
                let known: Vec<&str> = detect::families().iter().map(|f| f.name).collect();
                Error::input(
                    file,
                    "marker.family",
                    format!("unknown family {name:?} (known: {}, and {})", known.join(", "), crate::scene::ARTOOLKIT),
                )
            })?;
            vec![info.name]
        }
        None => detect::DEFAULT_FAMILIES.to_vec(),
    };
    let detect::Detections { found, cut, phantoms } =
        detect::detect_all(gray, linear, &family_names).map_err(|e| Error::input(file, p.frame_field, e))?;
    if found.is_empty() {
        // A marker cut by the frame's edge is often decoded but set apart; when it is not, a
        // copy with replicated edges may decode it, which tells the two failures apart.
        let cut = if cut.is_empty() {
            let pad = (p.width.max(p.height) / 8).max(16);
            let padded = detect::padded(gray, pad);
            detect::detect(&padded, &GrayF::from_luma(&padded), &family_names).unwrap_or_default()
        } else {
            cut
        };
        if let Some(m) = cut.first() {
            return Err(Error::input(
                file,
                p.frame_field,
                format!("{frame_name}: marker {} id {} is partly out of the frame", m.family, m.id),
            ));
        }
        return Err(Error::input(
            file,
            p.frame_field,
            format!(
                "{frame_name}: no marker found (families searched: {}){}; if no detector can find it, click its \
                 corners ([marker] corners)",
                family_names.join(", "),
                family_hint(p, gray, linear, &phantoms)
            ),
        ));
    }
    Ok((found, phantoms))
}
