//! Marker detection: kornia-apriltag (pure Rust, AprilTag 3's pipeline) finds and decodes the
//! tags; each tag's corners are then refined by [`super::refine`] (kornia's own corners are
//! quad-fit corners, good to a few tenths of a pixel).
//!
//! kornia keeps a tag's quad corners in the order it found them and applies the decoded rotation
//! to the quad's homography only (tag coordinates in [−1, 1]², x right, y down, as AprilTag's
//! own `apriltag_detection.p`). umbra's marker frame has +y toward the printed tag's top
//! (`synth::marker`), so the marker-frame corners (−, −), (+, −), (+, +), (−, +) are the
//! homography's images of (−1, 1), (1, 1), (1, −1), (−1, −1) — bottom-left, bottom-right,
//! top-right, top-left of the printed tag. kornia's gradient positions already carry the + 0.5
//! of pixel centers (`quad.rs`), so its corners are in umbra's convention: measured on rendered
//! frames (tests/pose.rs) they sit 0.07 px from the true corners in the median, with no offset.

use glam::DVec2;
use kornia_apriltag::family::{TagFamily, TagFamilyKind};
use kornia_apriltag::{AprilTagDecoder, DecodeTagsConfig};
use kornia_image::{Image, ImageSize};

use super::refine::{refine_corners, EdgeLine, GrayF, Refined};

/// A family umbra can detect: its name in scene files, kornia's kind, and whether its outer
/// square is a black border on white (which the edge refinement measures).
pub struct FamilyInfo {
    pub name: &'static str,
    pub kind: TagFamilyKind,
}

/// Families by scene-file name (AprilTag's own names).
pub fn families() -> Vec<FamilyInfo> {
    vec![
        FamilyInfo { name: "tag36h11", kind: TagFamilyKind::Tag36H11 },
        FamilyInfo { name: "tag36h10", kind: TagFamilyKind::Tag36H10 },
        FamilyInfo { name: "tag25h9", kind: TagFamilyKind::Tag25H9 },
        FamilyInfo { name: "tag16h5", kind: TagFamilyKind::Tag16H5 },
        FamilyInfo { name: "tagCircle21h7", kind: TagFamilyKind::TagCircle21H7 },
        FamilyInfo { name: "tagCircle49h12", kind: TagFamilyKind::TagCircle49H12 },
        FamilyInfo { name: "tagCustom48h12", kind: TagFamilyKind::TagCustom48H12 },
        FamilyInfo { name: "tagStandard41h12", kind: TagFamilyKind::TagStandard41H12 },
        FamilyInfo { name: "tagStandard52h13", kind: TagFamilyKind::TagStandard52H13 },
    ]
}

/// Families searched when the scene names none: the classic square families with a black outer
/// border (tag16h5 is left out: its short codes give false detections in textured scenes).
pub const DEFAULT_FAMILIES: &[&str] = &["tag36h11", "tag36h10", "tag25h9"];

/// The family named `name` (case and underscores ignored: "tag36_h11" = "tag36h11").
pub fn family_by_name(name: &str) -> Option<FamilyInfo> {
    let key = |s: &str| s.to_ascii_lowercase().replace(['_', '-'], "");
    families().into_iter().find(|f| key(f.name) == key(name))
}

/// Added to kornia's pixel coordinates to get umbra's (pixel centers at i + 0.5): none, measured.
pub const KORNIA_OFFSET: f64 = 0.0;

/// One decoded marker.
#[derive(Debug, Clone, PartialEq)]
pub struct Detected {
    pub family: String,
    pub id: u32,
    pub hamming: u8,
    pub decision_margin: f32,
    /// kornia's corners, marker-frame order, umbra's pixel convention.
    pub raw_corners: [DVec2; 4],
    /// Refined corners (`None` when the refinement could not measure every edge, or the family
    /// has no black outer border on white).
    pub refined: Option<[DVec2; 4]>,
    /// RMS distance of the edge points to the fitted lines, pixels.
    pub edge_rms_px: Option<f64>,
    /// The refinement's edge lines with their uncertainties.
    pub lines: Option<[EdgeLine; 4]>,
    /// Area of the corners' quadrilateral, square pixels.
    pub area_px: f64,
}

impl Detected {
    /// A marker found with its detector's corners `raw` (marker-frame order) and what the edge
    /// refinement made of them.
    pub fn new(
        family: &str,
        id: u32,
        hamming: u8,
        decision_margin: f32,
        raw: [DVec2; 4],
        refined: Option<Refined>,
    ) -> Detected {
        let corners = refined.map_or(raw, |r| r.corners);
        Detected {
            family: family.to_string(),
            id,
            hamming,
            decision_margin,
            raw_corners: raw,
            refined: refined.map(|r| r.corners),
            edge_rms_px: refined.map(|r| r.edge_rms_px),
            lines: refined.map(|r| r.lines),
            area_px: quad_area(&corners),
        }
    }

    /// The corners a pose should use: refined when available.
    pub fn corners(&self) -> [DVec2; 4] {
        self.refined.unwrap_or(self.raw_corners)
    }
}

/// The smallest Hamming distance between a family's codes: the N of its name's "hN".
fn min_distance(family: &str) -> u32 {
    family.rsplit('h').next().and_then(|n| n.parse().ok()).unwrap_or(0)
}

/// Area of a quadrilateral (shoelace).
pub fn quad_area(c: &[DVec2; 4]) -> f64 {
    (0..4).map(|i| c[i].perp_dot(c[(i + 1) % 4])).sum::<f64>().abs() / 2.0
}

/// Where each pass puts a tile's threshold between its darkest and brightest value. AprilTag
/// uses the middle (kornia's default, 0.33, splits nearer the dark). On AprilTag's three outdoor
/// test photos (`tests/apriltag_photos.rs`: 47 listed tags), kornia's defaults find 22, the
/// middle alone at full resolution 42 (with the linear image), and these three splits 45, every
/// detection a true one; a tag whose border is half in sun and half in shade is cut right at
/// one split and not at another.
pub const THRESHOLD_SPLITS: [f32; 3] = [0.5, 0.45, 0.6];

/// Detects every marker of `family_names` in `gray` (the frame's stored values) and in `linear`
/// (the same frame in linear light, [`GrayF::from_image`]); the corners of black-bordered
/// families are refined on `linear`. Errors carry kornia's message.
///
/// The detector thresholds and decodes both images at each of [`THRESHOLD_SPLITS`] and the
/// lists are merged: on
/// sRGB-encoded frames with noise, kornia misses some small, blurred tags that it finds in the
/// linear image (4 of 60 frames of `tests/pose.rs`'s sweep with 5 gray levels of noise), and a
/// tag in deep shade is clearer in the encoded values.
pub fn detect(gray: &image::GrayImage, linear: &GrayF, family_names: &[&str]) -> Result<Vec<Detected>, String> {
    let infos: Vec<FamilyInfo> = family_names
        .iter()
        .map(|n| family_by_name(n).ok_or_else(|| format!("unknown marker family {n:?}")))
        .collect::<Result<_, _>>()?;
    let mut config =
        DecodeTagsConfig::new(infos.iter().map(|f| f.kind.clone()).collect()).map_err(|e| e.to_string())?;
    // The full image, as AprilTag's own test runs it (kornia's default halves it).
    config.downscale_factor = 1;
    let size = ImageSize { width: gray.width() as usize, height: gray.height() as usize };
    let linear8: Vec<u8> = linear.data.iter().map(|v| v.round().clamp(0.0, 255.0) as u8).collect();
    // The families' layouts (border width, polarity), for the refinement.
    let tables: Vec<TagFamily> =
        infos.iter().map(|f| TagFamily::try_from(&f.kind).map_err(|e| e.to_string())).collect::<Result<_, _>>()?;
    let mut out: Vec<Detected> = Vec::new();
    let images =
        [gray.as_raw().clone(), linear8].map(|pixels| Image::<u8, 1>::new(size, pixels).map_err(|e| e.to_string()));
    let images: Vec<Image<u8, 1>> = images.into_iter().collect::<Result<_, _>>()?;
    // Every pass's detections in pass order (split by split, the stored image first).
    let mut decoded = Vec::new();
    for split in THRESHOLD_SPLITS {
        let mut config = config.clone();
        config.threshold_split = split;
        let mut decoder = AprilTagDecoder::new(config, size).map_err(|e| e.to_string())?;
        for image in &images {
            decoded.extend(decoder.decode(image).map_err(|e| e.to_string())?.into_iter().map(|d| (split, d)));
            decoder.clear();
        }
    }
    for (split, d) in decoded {
        let Some(i) = infos.iter().position(|f| f.kind == d.tag_family_kind) else { continue };
        let (info, family) = (&infos[i], &tables[i]);
        // Each extra pass is another chance for a texture to pass for a code within the
        // corrected bits: the extra splits keep only families whose codes lie at least 11
        // bits apart (tag36h11 and the larger ones; a tag25h9 was read on a textured floor).
        if split != THRESHOLD_SPLITS[0] && min_distance(info.name) < 11 {
            continue;
        }
        let raw = [(-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)].map(|(x, y)| {
            let c = d.quad.homography_project(x, y);
            DVec2::new(f64::from(c.x) + KORNIA_OFFSET, f64::from(c.y) + KORNIA_OFFSET)
        });
        let id = u32::from(d.id);
        let center = raw.iter().copied().sum::<DVec2>() / 4.0;
        let seen = out.iter().any(|m| {
            let other = m.raw_corners.iter().copied().sum::<DVec2>() / 4.0;
            m.family == info.name && m.id == id && other.distance(center) < 0.25 * m.area_px.sqrt()
        });
        if seen {
            continue;
        }
        let refined = if family.reversed_border { None } else { refine_corners(linear, raw, family.width_at_border) };
        out.push(Detected::new(info.name, id, d.hamming, d.decision_margin, raw, refined));
    }
    Ok(out)
}

/// A copy of `gray` with `pad` pixels of edge replication on every side, so a tag cut by the
/// frame's edge can still be found (and reported as partly out of the frame).
pub fn padded(gray: &image::GrayImage, pad: u32) -> image::GrayImage {
    let (w, h) = gray.dimensions();
    image::GrayImage::from_fn(w + 2 * pad, h + 2 * pad, |x, y| {
        let sx = (x as i64 - pad as i64).clamp(0, w as i64 - 1) as u32;
        let sy = (y as i64 - pad as i64).clamp(0, h as i64 - 1) as u32;
        *gray.get_pixel(sx, sy)
    })
}
