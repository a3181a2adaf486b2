//! umbra's marker detector on real photos: the AprilTag library's own outdoor test photos
//! (`../shared/data/apriltag`, read in place: 799 × 533 JPEGs in sunlight, 47 small tag36h11 tags listed by the C
//! library's test). Every tag in them is id 0, so any other id is a false detection.

mod common;

use std::path::Path;

use glam::DVec2;
use umbra::base::images::{read_image, Transfer};
use umbra::pose::detect;
use umbra::pose::refine::GrayF;

const PHOTOS: [&str; 3] = ["33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c", "34139872896_defdb2f8d9_c"];

/// A list of the C library's: each tag's four corners. `NAME.txt` is its test's list
/// (`refine_edges = false`), `NAME.refined.txt` its output with its default `refine_edges`.
fn listed(dir: &Path, file: &str) -> Vec<[DVec2; 4]> {
    let text = std::fs::read_to_string(dir.join(file)).expect("list");
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let numbers: Vec<f64> = l
                .split(|c: char| c == ',' || c == '(' || c == ')' || c.is_whitespace())
                .filter(|s| !s.is_empty())
                .map(|s| s.parse().expect("number"))
                .collect();
            assert_eq!(numbers.len(), 9, "{l}");
            std::array::from_fn(|i| DVec2::new(numbers[1 + 2 * i], numbers[2 + 2 * i]))
        })
        .collect()
}

fn center(corners: &[DVec2; 4]) -> DVec2 {
    corners.iter().copied().sum::<DVec2>() / 4.0
}

/// For each listed corner, the distance to the nearest of `set`'s corners (the orders differ).
fn corner_distances(set: &[DVec2; 4], listed: &[DVec2; 4]) -> [f64; 4] {
    listed.map(|c| set.iter().map(|p| p.distance(c)).fold(f64::INFINITY, f64::min))
}

/// Median and 90th percentile.
fn quantiles(mut v: Vec<f64>) -> (f64, f64) {
    assert!(!v.is_empty());
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[v.len() * 9 / 10])
}

#[test]
fn finds_every_tag_the_c_library_finds_with_its_corners_and_no_false_ids() {
    let (mut matched, mut total, mut detections, mut listed_refined) = (0, 0, 0, 0);
    let (mut quad_errors, mut linear_errors, mut encoded_errors) = (Vec::new(), Vec::new(), Vec::new());
    let Some(dir) = common::shared_data("apriltag") else { return };
    for name in PHOTOS {
        let img = read_image(&dir.join(format!("{name}.jpg")), "photo").expect("photo");
        let gray = img.to_luma8();
        let found = detect::detect(&gray, &GrayF::from_image(&img, Transfer::Srgb), &["tag36h11"]).expect("detector");
        // The same tags refined on the stored (sRGB-encoded) values, as the C library refines.
        let encoded = detect::detect(&gray, &GrayF::from_luma(&gray), &["tag36h11"]).expect("detector");
        let ids: Vec<u32> = found.iter().map(|m| m.id).collect();
        assert!(ids.iter().all(|id| *id == 0), "{name}: false detections {ids:?}");
        // Every detection is a tag of its own: the photos' cubes carry many more tags than the
        // C library finds, and none is reported twice.
        for (i, a) in found.iter().enumerate() {
            for b in &found[i + 1..] {
                let apart = center(&a.raw_corners).distance(center(&b.raw_corners));
                assert!(apart > 0.5 * a.area_px.sqrt().min(b.area_px.sqrt()), "{name}: one tag twice ({apart:.1} px)");
            }
        }
        let near = |corners: &[DVec2; 4]| found.iter().find(|m| center(&m.raw_corners).distance(center(corners)) < 3.0);
        // The test's list (quad corners, unrefined): found, with the quad's corners.
        let list = listed(&dir, &format!("{name}.txt"));
        let mut here = 0;
        for corners in &list {
            if let Some(m) = near(corners) {
                here += 1;
                quad_errors.extend(corner_distances(&m.raw_corners, corners));
            }
        }
        // The C library's default output (edges refined on the stored values): umbra's refined
        // corners against its refined ones.
        let refined = listed(&dir, &format!("{name}.refined.txt"));
        for corners in &refined {
            let m =
                near(corners).unwrap_or_else(|| panic!("{name}: C's refined tag at {:?} not found", center(corners)));
            linear_errors.extend(corner_distances(&m.corners(), corners));
            if let Some(e) = encoded.iter().find(|e| e.raw_corners == m.raw_corners) {
                encoded_errors.extend(corner_distances(&e.corners(), corners));
            }
        }
        eprintln!("{name}: {here} of {} listed tags found; {} detections in all", list.len(), found.len());
        matched += here;
        total += list.len();
        detections += found.len();
        listed_refined += refined.len();
    }
    let (quad_median, quad_p90) = quantiles(quad_errors);
    let (linear_median, linear_p90) = quantiles(linear_errors);
    let (encoded_median, encoded_p90) = quantiles(encoded_errors);
    eprintln!(
        "{matched} of {total} listed tags found, {detections} tags in all. Corners (median / 90 %): quads against \
         the test's list {quad_median:.3} / {quad_p90:.3} px; refined on the stored values against C's refined \
         {encoded_median:.3} / {encoded_p90:.3} px; refined in linear light against C's refined {linear_median:.3} / \
         {linear_p90:.3} px"
    );
    assert_eq!((matched, total), (47, 47), "every tag of the C library's test list");
    assert_eq!(listed_refined, 46, "C's default settings miss the 13-pixel tag");
    assert!(detections > total, "{detections} tags in all");
    // umbra's quads (its own fit, before any edge refinement) lie within half a pixel of the
    // C library's quads in the median and 90 % of the time.
    assert!(quad_median < 0.3 && quad_p90 < 0.5, "quads {quad_median} / {quad_p90} px");
    // Refined on the same values as C, the corners agree with C's refined ones to a fraction
    // of a pixel; refined in linear light they move by the gamma bias of the edges.
    assert!(encoded_median < 0.35 && encoded_p90 < 1.0, "refined {encoded_median} / {encoded_p90} px");
    assert!(linear_median < 0.5 && linear_p90 < 1.0, "refined in linear light {linear_median} / {linear_p90} px");
}
