//! umbra's marker detector on real photos: the AprilTag library's own outdoor test photos
//! (tests/data/apriltag: 799 × 533 JPEGs in sunlight, 47 small tag36h11 tags listed by the C
//! library's test). Every tag in them is id 0, so any other id is a false detection.

use std::path::PathBuf;

use glam::DVec2;
use umbra::base::images::{read_image, Transfer};
use umbra::pose::detect;
use umbra::pose::refine::GrayF;

const PHOTOS: [&str; 3] = ["33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c", "34139872896_defdb2f8d9_c"];

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/apriltag").join(name)
}

/// The C library's list: each tag's four corners.
fn listed(name: &str) -> Vec<[DVec2; 4]> {
    let text = std::fs::read_to_string(data(&format!("{name}.txt"))).expect("list");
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

#[test]
fn finds_the_listed_tags_with_their_corners_and_nothing_else() {
    let (mut matched, mut total) = (0, 0);
    let (mut corner_errors, mut raw_errors, mut encoded_errors) = (Vec::new(), Vec::new(), Vec::new());
    for name in PHOTOS {
        let img = read_image(&data(&format!("{name}.jpg")), "photo").expect("photo");
        let gray = img.to_luma8();
        let found = detect::detect(&gray, &GrayF::from_image(&img, Transfer::Srgb), &["tag36h11"]).expect("detector");
        // The same tags refined on the stored (sRGB-encoded) values, for comparison.
        let encoded = detect::detect(&gray, &GrayF::from_luma(&gray), &["tag36h11"]).expect("detector");
        let ids: Vec<u32> = found.iter().map(|m| m.id).collect();
        assert!(ids.iter().all(|id| *id == 0), "{name}: false detections {ids:?}");
        let list = listed(name);
        let mut here = 0;
        for corners in &list {
            let center = corners.iter().copied().sum::<DVec2>() / 4.0;
            let Some(m) =
                found.iter().find(|m| (m.corners().iter().copied().sum::<DVec2>() / 4.0).distance(center) < 3.0)
            else {
                continue;
            };
            here += 1;
            // The same corners in whatever order: each listed corner's nearest.
            let nearest = |set: &[DVec2; 4], c: DVec2| set.iter().map(|p| p.distance(c)).fold(f64::INFINITY, f64::min);
            let twin = encoded.iter().find(|e| e.raw_corners == m.raw_corners);
            for c in corners {
                corner_errors.push(nearest(&m.corners(), *c));
                raw_errors.push(nearest(&m.raw_corners, *c));
                if let Some(e) = twin {
                    encoded_errors.push(nearest(&e.corners(), *c));
                }
            }
        }
        eprintln!("{name}: {here} of {} listed tags found ({} detections in all)", list.len(), found.len());
        matched += here;
        total += list.len();
    }
    let quantiles = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[v.len() * 9 / 10])
    };
    let (median, p90) = quantiles(&mut corner_errors);
    let (raw_median, raw_p90) = quantiles(&mut raw_errors);
    let (enc_median, enc_p90) = quantiles(&mut encoded_errors);
    eprintln!(
        "{matched} of {total} found; corners against the C library's (median, 90 %): refined in linear light \
         {median:.3} / {p90:.3} px, refined on the stored values {enc_median:.3} / {enc_p90:.3} px, kornia's own \
         {raw_median:.3} / {raw_p90:.3} px"
    );
    assert_eq!(total, 47);
    // kornia with its defaults found 22; umbra's passes find 45.
    assert!(matched >= 45, "{matched} of {total}");
    // kornia's own corners are the C library's quads, edge-refined by kornia (C's list is not).
    assert!(raw_median < 0.5, "median corner difference {raw_median} px");
    // The refinement moves them by a fraction of a pixel (C's list is not refined:
    // `refine_edges = false`; neither is the truth).
    assert!(median < 1.0, "median refined corner difference {median} px");
}
