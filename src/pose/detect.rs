//! Marker detection: umbra's quad finder gives the candidates ([`super::quads`]), its read
//! decodes them ([`super::decode`]: cell means against the ring's and border's planes, and a
//! fitted read for tiny cells), and each tag's corners are then refined by [`super::refine`]
//! (the quad-fit corners are good to a few tenths of a pixel, on the stored values). A marker
//! seen in the last video frame is found again in a window around it by [`track`].
//!
//! The read returns the printed tag's corners (top-left, top-right, bottom-right, bottom-left:
//! row 0 of the layout at the top, as AprilTag's `apriltag_to_image`). umbra's marker frame has
//! +y toward the printed tag's top (`synth::marker`), so the marker-frame corners (−, −),
//! (+, −), (+, +), (−, +) are the printed bottom-left, bottom-right, top-right and top-left.
//! The quads' corners are in umbra's pixel convention (pixel centres at i + 0.5) already.

use glam::DVec2;
use kornia_apriltag::family::{TagFamily, TagFamilyKind};

use super::decode::{decode_quad, DecodedTag};
use super::quads::{LocalRange, QuadCandidate, QuadSearch};
use super::refine::{refine_corners, EdgeLine, GrayF, Refined};
use rayon::prelude::*;

/// A family umbra can detect: its name in scene files, kornia's kind, the bits of its codes and
/// whether its border is reversed (light inside a dark ring), known without building its code
/// table (the phantom check below weighs families against each other; a table of the large
/// families takes milliseconds to build).
pub struct FamilyInfo {
    pub name: &'static str,
    pub kind: TagFamilyKind,
    /// Bits of a code (the table's `nbits`: the 36 of "tag36h11").
    pub bits: usize,
    /// The table's `reversed_border`: the family's quads are light inside, dark around.
    pub reversed_border: bool,
}

/// Families by scene-file name (AprilTag's own names).
pub fn families() -> Vec<FamilyInfo> {
    let family = |name, kind, bits, reversed_border| FamilyInfo { name, kind, bits, reversed_border };
    vec![
        family("tag36h11", TagFamilyKind::Tag36H11, 36, false),
        family("tag36h10", TagFamilyKind::Tag36H10, 36, false),
        family("tag25h9", TagFamilyKind::Tag25H9, 25, false),
        family("tag16h5", TagFamilyKind::Tag16H5, 16, false),
        family("tagCircle21h7", TagFamilyKind::TagCircle21H7, 21, true),
        family("tagCircle49h12", TagFamilyKind::TagCircle49H12, 49, true),
        family("tagCustom48h12", TagFamilyKind::TagCustom48H12, 48, true),
        family("tagStandard41h12", TagFamilyKind::TagStandard41H12, 41, true),
        family("tagStandard52h13", TagFamilyKind::TagStandard52H13, 52, true),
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

/// One decoded marker.
#[derive(Debug, Clone, PartialEq)]
pub struct Detected {
    pub family: String,
    pub id: u32,
    pub hamming: u8,
    pub decision_margin: f32,
    /// The quad's corners, marker-frame order, umbra's pixel convention.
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

/// kornia's code table of a family, with its known errata corrected: in kornia-apriltag 0.2,
/// tagCircle49h12's bit layout has 50 entries for 49 bits and places bits 46 and 48 at (−2, 3)
/// and (1, 2) instead of the C library's (1, 3) and (2, 2), so every such tag read 2 bits wrong
/// (its official images, `tests/tag_families.rs`). The other families' layouts match the C
/// library's.
pub fn family_table(kind: &TagFamilyKind) -> Result<&'static TagFamily, String> {
    // Built once per family and kept: a table holds its quick-decode map of every code within
    // the corrected bits (some 390 000 entries for tag36h11), which took a few milliseconds to
    // build, more than tracking a marker costs.
    static TABLES: std::sync::OnceLock<std::sync::Mutex<Vec<(TagFamilyKind, &'static TagFamily)>>> =
        std::sync::OnceLock::new();
    let tables = TABLES.get_or_init(Default::default);
    let mut tables = tables.lock().map_err(|_| "the tag tables' lock was poisoned".to_string())?;
    if let Some((_, table)) = tables.iter().find(|(k, _)| k == kind) {
        return Ok(table);
    }
    let mut table = TagFamily::try_from(kind).map_err(|e| e.to_string())?;
    if *kind == TagFamilyKind::TagCircle49H12 && table.bit_x.len() == 50 && table.bit_x[46] == -2 {
        (table.bit_x[46], table.bit_y[46]) = (1, 3);
        (table.bit_x[48], table.bit_y[48]) = (2, 2);
        table.bit_x.truncate(table.nbits);
        table.bit_y.truncate(table.nbits);
    }
    // A few tables for the life of the process (one per family used, nine at most).
    let table: &'static TagFamily = Box::leak(Box::new(table));
    tables.push((kind.clone(), table));
    Ok(table)
}

/// Families of fewer bits than this take only exact codes: no wrong bit is corrected.
///
/// A read corrects up to the table's 2 wrong bits, so a pattern of random cells passes for a
/// code with a chance of (codes × 4 rotations × the patterns within 2 bits of one) / 2^bits.
/// That is 0.002 % for tag36h11 (587 × 4 × 667 / 2³⁶), 0.009 % for tag36h10 and 0.14 % for
/// tag25h9, but 1.7 % for tagCircle21h7 (38 × 4 × 232 / 2²¹) and 25 % for tag16h5
/// (30 × 4 × 137 / 2¹⁶): a quarter of any dark square's textures, and of the cells of a larger
/// tag's square, read as a tag16h5 (its codes are only 5 bits apart; AprilTag's authors advise
/// using it with no corrected bit). Exact, the chances are 0.007 % and 0.18 %.
const EXACT_BELOW_BITS: usize = 25;

/// The wrong bits a read of `info`'s family may correct (see [`EXACT_BELOW_BITS`]).
fn corrected_bits(info: &FamilyInfo, family: &TagFamily) -> u32 {
    if info.bits < EXACT_BELOW_BITS {
        0
    } else {
        u32::from(family.quick_decode.max_hamming())
    }
}

/// The smallest Hamming distance between a family's codes: the N of its name's "hN".
fn min_distance(family: &str) -> u32 {
    family.rsplit('h').next().and_then(|n| n.parse().ok()).unwrap_or(0)
}

/// The mean of a quadrilateral's corners.
pub fn centre(c: &[DVec2; 4]) -> DVec2 {
    c.iter().copied().sum::<DVec2>() / 4.0
}

/// Whether `corners` lie on the tag `known` was read from: their centres closer than a quarter
/// of its side. A later read there is the same tag again, so such a quad is neither read nor
/// kept twice.
fn on_tag(known: &[DVec2; 4], corners: &[DVec2; 4]) -> bool {
    centre(known).distance(centre(corners)) < 0.25 * quad_area(known).sqrt()
}

/// Whether `p` lies inside the convex quadrilateral `c` (its edge included), in either winding;
/// never for a point or corner that is not finite.
fn inside(c: &[DVec2; 4], p: DVec2) -> bool {
    if !p.is_finite() || !c.iter().all(|v| v.is_finite()) {
        return false;
    }
    let sides = (0..4).map(|i| (c[(i + 1) % 4] - c[i]).perp_dot(p - c[i]));
    let (mut left, mut right) = (false, false);
    for s in sides {
        left |= s > 0.0;
        right |= s < 0.0;
    }
    !(left && right)
}

/// Whether the square `outer` holds the tag `inner`: `inner`'s centre lies inside it and it is
/// not much smaller (at least 0.8 of its area: the same square fitted at another split, or by
/// another family's read, is a few per cent larger or smaller).
fn holds(outer: &[DVec2; 4], inner: &[DVec2; 4]) -> bool {
    inside(outer, centre(inner)) && quad_area(outer) >= 0.8 * quad_area(inner)
}

/// Whether two markers' corners lie on one printed square: the centre of either lies inside
/// the other's quadrilateral. Two true tags never do; a tag and a misread of its cells as
/// another family's code do.
pub fn shares_square(a: &[DVec2; 4], b: &[DVec2; 4]) -> bool {
    inside(a, centre(b)) || inside(b, centre(a))
}

/// The mean length of a quadrilateral's four sides.
pub fn mean_side(c: &[DVec2; 4]) -> f64 {
    (0..4).map(|i| c[i].distance(c[(i + 1) % 4])).sum::<f64>() / 4.0
}

/// Area of a quadrilateral (shoelace).
pub fn quad_area(c: &[DVec2; 4]) -> f64 {
    (0..4).map(|i| c[i].perp_dot(c[(i + 1) % 4])).sum::<f64>().abs() / 2.0
}

/// Where each pass puts a tile's threshold between its darkest and brightest value, on the
/// frame's stored values. AprilTag uses the middle. A tag whose border is half in sun and half
/// in shade, or blurred thin, is cut right at one split and not at another, so the detector
/// runs three. The higher two stand in for thresholding the frame in linear light: the sRGB
/// curve is monotonic, so the middle of a tile's range in linear light is a threshold on the
/// stored values too, about three quarters of the way up a tile that spans black to white
/// (0.5 in linear light is 0.735 on the sRGB curve). Measured on AprilTag's three outdoor test
/// photos (`tests/apriltag_photos.rs`: 47 listed tags, many more on the cubes; every detection
/// a true one): the middle alone finds 46 tags and misses 2 of the listed ones; 0.5 and 0.62
/// find 54; 0.5, 0.62 and 0.78 find 80, as many as the six passes this replaced (0.5, 0.45 and
/// 0.6 on both the stored and the linear values) at half their cost.
pub const THRESHOLD_SPLITS: [f32; 3] = [0.5, 0.62, 0.78];

/// Detects every marker of `family_names` in `gray` (the frame's stored values) and `linear`
/// (the same frame in linear light, [`GrayF::from_image`]); the corners of black-bordered
/// families are refined on `linear`. Errors name an unknown family.
///
/// The detector thresholds the stored values at each of [`THRESHOLD_SPLITS`] (three passes, in
/// parallel) and reads each quad's cells on the stored values, then, where that finds no tag,
/// on the linear ones; the lists are merged. A tag in deep shade reads only on the stored
/// values (its dark half is crushed in linear light), and some small, blurred tags only on the
/// linear ones (a lens blurs light, so their cells mix linearly).
///
/// A tag of a family with few bits read on the square of a tag of a family with more is not
/// reported ([`Detections::phantoms`]).
pub fn detect(gray: &image::GrayImage, linear: &GrayF, family_names: &[&str]) -> Result<Vec<Detected>, String> {
    Ok(detect_all(gray, linear, family_names)?.found)
}

/// [`detect`]'s markers, and beside them the markers it left out because they are cut by the
/// frame's edge (their white ring leaves the frame; their corners may not be the tag's).
pub fn detect_with_cut(
    gray: &image::GrayImage,
    linear: &GrayF,
    family_names: &[&str],
) -> Result<(Vec<Detected>, Vec<Detected>), String> {
    let all = detect_all(gray, linear, family_names)?;
    Ok((all.found, all.cut))
}

/// What [`detect_all`] found.
#[derive(Debug, Clone, Default)]
pub struct Detections {
    /// The markers ([`detect`]).
    pub found: Vec<Detected>,
    /// The markers cut by the frame's edge ([`detect_with_cut`]).
    pub cut: Vec<Detected>,
    /// The reads dropped as phantoms: a tag of a family with few bits read on the square of a
    /// tag of a family with more bits (asked for or not), which is that tag's cells.
    pub phantoms: Vec<Phantom>,
}

/// A read dropped as a phantom, and the tag whose square it lay on.
#[derive(Debug, Clone, PartialEq)]
pub struct Phantom {
    pub family: &'static str,
    pub id: u32,
    pub centre: DVec2,
    /// The family and id of the tag whose square holds it.
    pub within: (&'static str, u32),
}

/// [`detect_with_cut`]'s markers and the phantoms it dropped.
///
/// Phantoms: the cells of a tag's square, read on a grid of fewer cells (its whole square) or
/// inside its border (a dark patch of its code), can pass for a code of a family with fewer
/// bits: with 2 corrected bits, tag16h5 "found" 3 tags on a rendered sheet of 12 tag36h11s and
/// 33 on AprilTag's three test photos (26 of them on the tag36h11s found there), and exact codes
/// still read on tag36h11 ids 117 and 543 (`tests/phantom_tags.rs`). A true tag never lies on
/// another tag's square, so a read of a family is dropped when a tag of a family with more bits
/// (and the same polarity) holds it: one found, or one read from a quad that holds it, with the
/// larger family's own table whether or not it was asked for. The check costs nothing where no
/// family with fewer bits than another is found (tag36h11 alone, or tag36h11 and tag36h10).
pub fn detect_all(gray: &image::GrayImage, linear: &GrayF, family_names: &[&str]) -> Result<Detections, String> {
    let infos: Vec<FamilyInfo> = family_names
        .iter()
        .map(|n| family_by_name(n).ok_or_else(|| format!("unknown marker family {n:?}")))
        .collect::<Result<_, _>>()?;
    if (linear.width, linear.height) != (gray.width() as usize, gray.height() as usize) {
        return Err("linear image of another size".into());
    }
    // The families' code tables and layouts (border width, polarity).
    let tables: Vec<&TagFamily> = infos.iter().map(|f| family_table(&f.kind)).collect::<Result<_, _>>()?;
    let search = quad_search(&tables);
    let range = LocalRange::new(gray);
    let stored = GrayF::from_luma(gray);
    // A frame stored in linear light is its own linear image (but for the rounding of the
    // luminance's weights, a level at most): its cells are read once.
    let linear_differs = linear.data.iter().zip(gray.as_raw()).any(|(a, &b)| (a - f32::from(b)).abs() > 1.5);
    let read = |quad: &QuadCandidate, info: &FamilyInfo, family: &TagFamily, split: f32| {
        read_quad(&stored, quad, info, family, split)
            .or_else(|| linear_differs.then(|| read_quad(linear, quad, info, family, split)).flatten())
    };
    // Each pass thresholds the frame at one split and finds its quads; the passes run in
    // parallel.
    let quads: Vec<Vec<QuadCandidate>> =
        THRESHOLD_SPLITS.par_iter().map(|&split| range.quads(split, &search)).collect();
    // Then the quads are read split by split (each split's quads in parallel), and the reads
    // merged in a fixed order, so the result does not depend on the threads. A quad of a later
    // split on a tag already read is not read again: most tags are found at every split, and
    // reading a small tag's cells (the fitted read above all) costs more than finding it.
    let (mut whole, mut cut): (Vec<(usize, DecodedTag, [DVec2; 4])>, Vec<Detected>) = (Vec::new(), Vec::new());
    for (&split, quads) in THRESHOLD_SPLITS.iter().zip(&quads) {
        let reads: Vec<Vec<(usize, DecodedTag, [DVec2; 4])>> = quads
            .par_iter()
            .filter(|quad| !whole.iter().any(|(_, _, known)| on_tag(known, &quad.corners)))
            .map(|quad| {
                let tags = infos.iter().zip(&tables).enumerate();
                tags.filter_map(|(f, (info, &family))| read(quad, info, family, split).map(|(t, raw)| (f, t, raw)))
                    .collect()
            })
            .collect();
        for (f, tag, raw) in reads.into_iter().flatten() {
            let (info, family) = (&infos[f], tables[f]);
            if reaches_frame_edge(&raw, family.width_at_border, gray.dimensions()) {
                if !cut.iter().any(|m| m.family == info.name && m.id == tag.id) {
                    let margin = tag.decision_margin as f32;
                    cut.push(Detected::new(info.name, tag.id, tag.hamming as u8, margin, raw, None));
                }
                continue;
            }
            let seen = whole.iter().any(|(g, other, known)| *g == f && other.id == tag.id && on_tag(known, &raw));
            if !seen {
                whole.push((f, tag, raw));
            }
        }
    }
    // The phantoms dropped, whole or cut.
    let mut phantoms = Vec::new();
    let holders = |f: usize| -> Vec<FamilyInfo> {
        let small = &infos[f];
        families().into_iter().filter(|g| g.bits > small.bits && g.reversed_border == small.reversed_border).collect()
    };
    let larger: Vec<Vec<FamilyInfo>> = (0..infos.len()).map(holders).collect();
    let known: Vec<(&FamilyInfo, u32, [DVec2; 4])> = whole
        .iter()
        .map(|(f, tag, raw)| (&infos[*f], tag.id, *raw))
        .chain(cut.iter().filter_map(|m| {
            let f = infos.iter().position(|i| i.name == m.family)?;
            Some((&infos[f], m.id, m.raw_corners))
        }))
        .collect();
    let mut phantom_of = |f: usize, id: u32, raw: &[DVec2; 4]| -> Result<bool, String> {
        if larger[f].is_empty() {
            return Ok(false);
        }
        let within = holding_tag(&infos[f], raw, &larger[f], &known, &quads, &read)?;
        if let Some(within) = within {
            phantoms.push(Phantom { family: infos[f].name, id, centre: centre(raw), within });
        }
        Ok(within.is_some())
    };
    let mut kept = Vec::with_capacity(whole.len());
    for entry in whole {
        if !phantom_of(entry.0, entry.1.id, &entry.2)? {
            kept.push(entry);
        }
    }
    let mut kept_cut = Vec::with_capacity(cut.len());
    for m in cut {
        let f = infos.iter().position(|i| i.name == m.family);
        if !f.map_or(Ok(false), |f| phantom_of(f, m.id, &m.raw_corners))? {
            kept_cut.push(m);
        }
    }
    let (whole, mut cut) = (kept, kept_cut);
    // The tags' corners refined, the tags in parallel.
    let out: Vec<Detected> =
        whole.par_iter().map(|(f, tag, raw)| finish(linear, &infos[*f], tables[*f], tag, *raw)).collect();
    // A cut marker also found whole (another quad of it) is not cut.
    cut.retain(|c| !out.iter().any(|m| m.family == c.family && m.id == c.id));
    Ok(Detections { found: out, cut, phantoms })
}

/// A read of a quad as a family at a split: [`read_quad`] on the stored values, else on the linear.
type QuadRead<'a> = dyn Fn(&QuadCandidate, &FamilyInfo, &TagFamily, f32) -> Option<(DecodedTag, [DVec2; 4])> + 'a;

/// The tag of a family of `larger` (more bits than `small`, the same polarity) whose square
/// holds `small`'s read at `raw`: first among the tags found (`known`), then read from each quad
/// of every split that holds it, the read's own quad included (the larger tag's border is the
/// same square where the smaller family's grid was laid over its whole). `None` when no such
/// tag is there: the read stands.
fn holding_tag(
    small: &FamilyInfo,
    raw: &[DVec2; 4],
    larger: &[FamilyInfo],
    known: &[(&FamilyInfo, u32, [DVec2; 4])],
    quads: &[Vec<QuadCandidate>],
    read: &QuadRead,
) -> Result<Option<(&'static str, u32)>, String> {
    let found = known.iter().find(|(info, _, corners)| {
        info.bits > small.bits && info.reversed_border == small.reversed_border && holds(corners, raw)
    });
    if let Some((info, id, _)) = found {
        return Ok(Some((info.name, *id)));
    }
    for (&split, quads) in THRESHOLD_SPLITS.iter().zip(quads) {
        for quad in quads.iter().filter(|q| q.reversed == small.reversed_border && holds(&q.corners, raw)) {
            for info in larger {
                let table = family_table(&info.kind)?;
                if let Some((tag, _)) = read(quad, info, table, split) {
                    return Ok(Some((info.name, tag.id)));
                }
            }
        }
    }
    Ok(None)
}

/// The quads the families of `tables` need: the smallest family's square and the borders they
/// have.
fn quad_search(tables: &[&TagFamily]) -> QuadSearch {
    QuadSearch {
        min_width_cells: tables.iter().map(|t| t.width_at_border).min().unwrap_or(3),
        normal: tables.iter().any(|t| !t.reversed_border),
        reversed: tables.iter().any(|t| t.reversed_border),
    }
}

/// `family`'s code read from `quad` on `values`, with the tag's corners in marker-frame order;
/// `None` when the quad's polarity is not the family's, no id is near enough, or the read is
/// not sure enough.
fn read_quad(
    values: &GrayF,
    quad: &QuadCandidate,
    info: &FamilyInfo,
    family: &TagFamily,
    split: f32,
) -> Option<(DecodedTag, [DVec2; 4])> {
    if family.reversed_border != quad.reversed {
        return None;
    }
    // Each extra pass is another chance for a texture to pass for a code within the corrected
    // bits: the extra splits keep only families whose codes lie at least 11 bits apart
    // (tag36h11 and the larger ones; a tag25h9 was read on a textured floor).
    if split != THRESHOLD_SPLITS[0] && min_distance(info.name) < 11 {
        return None;
    }
    let tag = decode_quad(values, family, quad.corners, corrected_bits(info, family), SHARPENING)?;
    if tag.decision_margin < MIN_DECISION_MARGIN {
        return None;
    }
    let [tl, tr, br, bl] = tag.printed;
    Some((tag, [bl, br, tr, tl]))
}

/// The detection of a decoded tag: its corners refined on `linear` where the family has a
/// black border on white.
fn finish(linear: &GrayF, info: &FamilyInfo, family: &TagFamily, tag: &DecodedTag, raw: [DVec2; 4]) -> Detected {
    let refined = if family.reversed_border { None } else { refine_corners(linear, raw, family.width_at_border) };
    Detected::new(info.name, tag.id, tag.hamming as u8, tag.decision_margin as f32, raw, refined)
}

/// The pixel window `[x0, x1) × [y0, y1)` around `corners`: their box widened by `fraction` of
/// their mean side plus `pad` pixels on every side, within the frame.
fn window_around(corners: &[DVec2; 4], fraction: f64, pad: f64, (w, h): (u32, u32)) -> [u32; 4] {
    let reach = fraction * mean_side(corners) + pad;
    let (lo, hi) = corners
        .iter()
        .fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |(a, b), c| (a.min(*c), b.max(*c)));
    let x0 = (lo.x - reach).floor().clamp(0.0, f64::from(w.saturating_sub(1))) as u32;
    let y0 = (lo.y - reach).floor().clamp(0.0, f64::from(h.saturating_sub(1))) as u32;
    let x1 = (hi.x + reach).ceil().clamp(f64::from(x0 + 1), f64::from(w)) as u32;
    let y1 = (hi.y + reach).ceil().clamp(f64::from(y0 + 1), f64::from(h)) as u32;
    [x0, y0, x1, y1]
}

/// The marker `family_name` `id` found again near `previous` (its corners in the last frame,
/// marker-frame order): only a window around them is thresholded and searched, so a tracked
/// marker costs a small fraction of a whole frame's detection. The window reaches half the
/// marker's side (plus 8 px) beyond its corners, room for the motion between two video frames
/// and for the white ring. `None` when the marker is not found whole inside the window (it
/// moved further, left the frame or is covered): the caller then detects in the whole frame.
pub fn track(
    gray: &image::GrayImage,
    linear: &GrayF,
    family_name: &str,
    id: u32,
    previous: &[DVec2; 4],
) -> Result<Option<Detected>, String> {
    let info = family_by_name(family_name).ok_or_else(|| format!("unknown marker family {family_name:?}"))?;
    let family = family_table(&info.kind)?;
    let search = quad_search(&[family]);
    let (w, h) = gray.dimensions();
    if !previous.iter().all(|c| c.is_finite()) || w == 0 || h == 0 {
        return Ok(None);
    }
    let [x0, y0, x1, y1] = window_around(previous, 0.5, 8.0, (w, h));
    // The window's rows copied whole (the image crate's crop copies pixel by pixel, a tenth of
    // a tracked marker's time at 1280 × 960).
    let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    for row in gray.as_raw().chunks_exact(w as usize).take(y1 as usize).skip(y0 as usize) {
        pixels.extend_from_slice(&row[x0 as usize..x1 as usize]);
    }
    let window = image::GrayImage::from_raw(x1 - x0, y1 - y0, pixels).ok_or("a tracking window outside the frame")?;
    let offset = DVec2::new(f64::from(x0), f64::from(y0));
    let (range, values) = (LocalRange::new(&window), GrayF::from_luma(&window));
    let predicted = centre(previous);
    // The splits in turn, the next only when the last did not find the marker.
    for split in THRESHOLD_SPLITS {
        let found = range
            .quads(split, &search)
            .iter()
            .filter_map(|quad| read_quad(&values, quad, &info, family, split))
            .filter(|(tag, _)| tag.id == id)
            .map(|(tag, raw)| (tag, raw.map(|c| c + offset)))
            .filter(|(_, raw)| !reaches_frame_edge(raw, family.width_at_border, (w, h)))
            .min_by(|a, b| {
                let d = |raw: &[DVec2; 4]| centre(raw).distance(predicted);
                d(&a.1).total_cmp(&d(&b.1))
            });
        if let Some((tag, raw)) = found {
            return Ok(Some(finish(linear, &info, family, &tag, raw)));
        }
    }
    Ok(None)
}

/// Whether a tag's white ring (one cell outside its black border) leaves the frame: such a tag
/// is cut by the frame's edge, and its quad may have been fitted to the edge instead of the
/// tag's border (a code can still read within the corrected bits from such a quad). Reported apart
/// ([`detect_with_cut`]), as partly out of the frame.
fn reaches_frame_edge(corners: &[DVec2; 4], width_at_border: usize, (w, h): (u32, u32)) -> bool {
    let cell = mean_side(corners) / width_at_border as f64;
    corners.iter().any(|c| c.x < cell || c.y < cell || c.x > f64::from(w) - cell || c.y > f64::from(h) - cell)
}

/// The least decision margin a read must have (gray levels of the image read: the smaller of
/// the white and the black bits' mean distance from the threshold). The C library accepts any
/// margin above 0 and leaves the cut to its users. On the rendered sweeps and AprilTag's test
/// photos every true tag read at 29 or more; a 9-pixel quad on the sweep's textured floor read
/// as tag36h11 id 314 within 2 bits at 4.5. A tag too dark for this on the linear values is
/// still read on the stored ones.
const MIN_DECISION_MARGIN: f64 = 15.0;

/// AprilTag's `decode_sharpening` (its default).
const SHARPENING: f64 = 0.25;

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

#[cfg(test)]
mod tests {
    use super::*;

    /// The bits and polarity each family is listed with are its table's (the phantom check
    /// weighs families by them without building the tables).
    #[test]
    fn listed_bits_and_polarity_are_the_tables() {
        for info in families() {
            let table = family_table(&info.kind).expect("table");
            assert_eq!((info.bits, info.reversed_border), (table.nbits, table.reversed_border), "{}", info.name);
        }
    }

    #[test]
    fn only_families_of_few_bits_read_exact_codes() {
        let exact: Vec<&str> = families()
            .iter()
            .filter(|f| corrected_bits(f, family_table(&f.kind).unwrap()) == 0)
            .map(|f| f.name)
            .collect();
        assert_eq!(exact, vec!["tag16h5", "tagCircle21h7"]);
        let tag36h11 = family_by_name("tag36h11").unwrap();
        assert_eq!(corrected_bits(&tag36h11, family_table(&tag36h11.kind).unwrap()), 2);
    }

    #[test]
    fn squares_held_and_shared() {
        let square = |x: f64, y: f64, side: f64| {
            [DVec2::new(x, y), DVec2::new(x + side, y), DVec2::new(x + side, y + side), DVec2::new(x, y + side)]
        };
        let big = square(0.0, 0.0, 80.0);
        // Wound the other way (marker-frame order runs counter-clockwise on the screen).
        let mut reversed = big;
        reversed.reverse();
        for outer in [big, reversed] {
            assert!(holds(&outer, &square(30.0, 30.0, 20.0)), "a patch inside its border");
            assert!(holds(&outer, &square(1.0, 1.0, 79.0)), "the same square fitted again");
            assert!(!holds(&outer, &square(70.0, 70.0, 30.0)), "centre outside");
            assert!(!holds(&square(30.0, 30.0, 20.0), &outer), "a smaller quad does not hold it");
        }
        assert!(shares_square(&big, &square(30.0, 30.0, 20.0)) && shares_square(&square(30.0, 30.0, 20.0), &big));
        assert!(!shares_square(&big, &square(100.0, 0.0, 80.0)), "two tags side by side");
    }
}
