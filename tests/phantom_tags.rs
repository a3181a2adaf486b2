//! Phantom tags: a family with few bits "found" in the squares of tags of a larger family
//! (issue "The first hour with your own photo", item 6: `family = "tag16h5"` on a tag36h11
//! sheet found 7 tag16h5 tags on the tag36h11 squares). The detector drops a read of a family
//! that lies on the square of a tag of a family with more bits, asked for or not, and families
//! of fewer than 25 bits (tag16h5, tagCircle21h7) take only exact codes (`detect::detect_all`).

mod common;

use glam::DVec2;
use image::GrayImage;
use umbra::pose::detect::{self, Detected};
use umbra::pose::refine::GrayF;
use umbra::pose::tags::TagLayout;

/// Two tag36h11 tags whose squares, read on tag16h5's coarser grid of 6 cells, give a tag16h5
/// code with no wrong bit (found by reading all 587 tag36h11 tags drawn at 10 and 14 px a
/// cell): tag36h11 117 reads as tag16h5 25, tag36h11 543 as tag16h5 5. The exact-code rule does
/// not stop these; only the phantom check does.
const EXACT_PHANTOMS: [(u32, u32); 2] = [(117, 25), (543, 5)];

/// A gray sheet of white paper (225) with tags drawn in black (30): each `(family, id, x, y,
/// cell)` at its top-left corner `(x, y)` with cells of `cell` pixels; blurred by σ 0.8 px.
fn sheet(tags: &[(&str, u32, u32, u32, u32)], w: u32, h: u32) -> GrayImage {
    let layouts: Vec<(TagLayout, u32, u32, u32)> =
        tags.iter().map(|&(f, id, x, y, c)| (TagLayout::new(f, id).expect("layout"), x, y, c)).collect();
    let img = GrayImage::from_fn(w, h, |x, y| {
        for (t, x0, y0, c) in &layouts {
            let side = t.width as u32 * c;
            if x >= *x0 && y >= *y0 && x < x0 + side && y < y0 + side {
                let white = t.is_white(((x - x0) / c) as usize, ((y - y0) / c) as usize);
                return image::Luma([if white { 225 } else { 30 }]);
            }
        }
        image::Luma([225])
    });
    image::imageops::blur(&img, 0.8)
}

/// Twelve tag36h11 tags, 4 × 3, `cell` pixels a cell, on a 640 × 480 sheet.
fn tag36h11_sheet(ids: &[u32], cell: u32) -> GrayImage {
    let tags: Vec<(&str, u32, u32, u32, u32)> = ids
        .iter()
        .enumerate()
        .map(|(k, &id)| ("tag36h11", id, 20 + (k as u32 % 4) * 150, 20 + (k as u32 / 4) * 150, cell))
        .collect();
    sheet(&tags, 640, 480)
}

fn detect_all(img: &GrayImage, families: &[&str]) -> detect::Detections {
    detect::detect_all(img, &GrayF::from_luma(img), families).expect("detector")
}

fn ids(found: &[Detected]) -> Vec<(String, u32, u8)> {
    found.iter().map(|m| (m.family.clone(), m.id, m.hamming)).collect()
}

#[test]
fn tag36h11_sheets_searched_as_tag16h5_report_nothing() {
    // Every tag36h11 id, twelve to a sheet, at two sizes.
    let (mut sheets, mut phantoms) = (0, Vec::new());
    for cell in [10, 14] {
        let all: Vec<u32> = (0..587).collect();
        for chunk in all.chunks(12) {
            let found = detect_all(&tag36h11_sheet(chunk, cell), &["tag16h5"]);
            assert!(found.found.is_empty(), "cell {cell}, ids {chunk:?}: {:?}", ids(&found.found));
            assert!(found.cut.is_empty(), "cell {cell}, ids {chunk:?}: cut {:?}", ids(&found.cut));
            phantoms.extend(found.phantoms.iter().map(|p| (cell, p.id, p.within)));
            sheets += 1;
        }
    }
    eprintln!("{sheets} sheets of tag36h11 searched as tag16h5: nothing reported; dropped as phantoms: {phantoms:?}");
    // The exact phantoms were read and dropped by the check (not missed by the read), at both
    // sizes: the test would fail without it.
    for cell in [10, 14] {
        for (tag36h11, tag16h5) in EXACT_PHANTOMS {
            assert!(phantoms.contains(&(cell, tag16h5, ("tag36h11", tag36h11))), "cell {cell}: {phantoms:?}");
        }
    }
}

#[test]
fn a_tag16h5_beside_tag36h11s_is_found_with_its_id_and_no_phantom() {
    // tag16h5 id 3 among four tag36h11s, two of which read exactly as tag16h5 on their square.
    let tags = [
        ("tag36h11", 117, 20, 20, 14),
        ("tag36h11", 543, 170, 20, 14),
        ("tag36h11", 0, 320, 20, 12),
        ("tag36h11", 7, 20, 200, 12),
        ("tag16h5", 3, 220, 220, 16),
    ];
    let img = sheet(&tags, 480, 360);
    for families in [&["tag16h5"][..], &["tag36h11", "tag16h5"], &["tag16h5", "tag36h11", "tag36h10", "tag25h9"]] {
        let found = detect_all(&img, families);
        let small: Vec<_> = found.found.iter().filter(|m| m.family == "tag16h5").map(|m| (m.id, m.hamming)).collect();
        assert_eq!(small, vec![(3, 0)], "{families:?}: {:?}", ids(&found.found));
        let centre = detect::centre(&found.found.iter().find(|m| m.family == "tag16h5").unwrap().raw_corners);
        assert!(centre.distance(DVec2::new(220.0 + 48.0, 220.0 + 48.0)) < 1.0, "{centre}");
        if families.contains(&"tag36h11") {
            let mut big: Vec<u32> = found.found.iter().filter(|m| m.family == "tag36h11").map(|m| m.id).collect();
            big.sort();
            assert_eq!(big, vec![0, 7, 117, 543], "{families:?}");
        }
        // The two exact phantoms were dropped, on the squares of the tag36h11s they belong to.
        let mut dropped: Vec<_> = found.phantoms.iter().map(|p| (p.id, p.within)).collect();
        dropped.sort();
        assert_eq!(dropped, vec![(5, ("tag36h11", 543)), (25, ("tag36h11", 117))], "{families:?}");
    }
}

#[test]
fn a_printed_tag16h5_alone_on_white_paper_is_found() {
    // The printable marker `umbra marker` writes (5 cm at 300 dpi), scaled down to a few sizes.
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("tag16h5.png");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_umbra"))
        .args(["marker", "tag16h5:3", "--size", "5cm", "--out"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let print = image::open(&png).unwrap().to_luma8();
    for side in [60u32, 120, 240] {
        let scale = f64::from(side) / f64::from(print.width());
        let small = image::imageops::resize(
            &print,
            side,
            (f64::from(print.height()) * scale).round() as u32,
            image::imageops::FilterType::Triangle,
        );
        let mut frame = GrayImage::from_pixel(side + 80, small.height() + 80, image::Luma([200]));
        image::imageops::overlay(&mut frame, &small, 40, 40);
        let found = detect_all(&frame, &["tag16h5"]);
        assert_eq!(ids(&found.found), vec![("tag16h5".to_string(), 3, 0)], "{side} px print");
        assert!(found.phantoms.is_empty(), "{side} px print: {:?}", found.phantoms);
    }
}

#[test]
fn families_of_few_bits_take_only_exact_codes() {
    // One data cell of each tag turned: tag36h11 (36 bits, 2 corrected) still reads, with one
    // wrong bit; tag16h5 (16 bits) does not.
    for (family, id, reads) in [("tag36h11", 42, true), ("tag25h9", 7, true), ("tag16h5", 3, false)] {
        let clean = sheet(&[(family, id, 40, 40, 16)], 240, 240);
        assert_eq!(ids(&detect_all(&clean, &[family]).found), vec![(family.to_string(), id, 0)], "{family}");
        // The second data cell of the first data row: turned from black to white or back.
        let cell = 16u32;
        let mut flipped = clean.clone();
        for y in 40 + cell..40 + 2 * cell {
            for x in 40 + 2 * cell..40 + 3 * cell {
                let v = clean.get_pixel(x, y).0[0];
                flipped.put_pixel(x, y, image::Luma([255 - v]));
            }
        }
        let flipped = image::imageops::blur(&flipped, 0.5);
        let found = ids(&detect_all(&flipped, &[family]).found);
        if reads {
            assert_eq!(found, vec![(family.to_string(), id, 1)], "{family}");
        } else {
            assert!(found.is_empty(), "{family}: {found:?}");
        }
    }
}

/// AprilTag's test photos (`../shared/data/apriltag`, tag36h11 id 0 tags only): searched as
/// tag16h5, no tag16h5 lies on a tag36h11's square; searched with the default families, no
/// tag25h9 does; and the tag36h11s are found as before. Before this check and the exact-code
/// rule, tag16h5 "found" 33 tags in the three photos (5, 23 and 5; 26 of them on the tag36h11s
/// found) and the default families a tag25h9 (id 26, 2 wrong bits) on a tag36h11 in the second.
#[test]
fn shared_photos_searched_as_tag16h5_show_no_tag16h5_inside_a_tag36h11() {
    use umbra::base::images::{read_image, Transfer};
    let Some(dir) = common::shared_data("apriltag") else { return };
    for name in ["33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c", "34139872896_defdb2f8d9_c"] {
        let img = read_image(&dir.join(format!("{name}.jpg")), "photo").expect("photo");
        let (gray, linear) = (img.to_luma8(), GrayF::from_image(&img, Transfer::Srgb));
        let run = |families: &[&str]| detect::detect_all(&gray, &linear, families).expect("detector");
        let tag36h11 = run(&["tag36h11"]).found;
        let on_a_tag36h11 =
            |m: &Detected| tag36h11.iter().any(|t| detect::shares_square(&t.raw_corners, &m.raw_corners));
        let mut line = format!("{name}: {} tag36h11", tag36h11.len());
        for families in [&["tag16h5"][..], &["tag36h11", "tag16h5"], detect::DEFAULT_FAMILIES] {
            let found = run(families);
            let others: Vec<&Detected> = found.found.iter().filter(|m| m.family != "tag36h11").collect();
            let inside: Vec<_> = others.iter().filter(|m| on_a_tag36h11(m)).map(|m| (&m.family, m.id)).collect();
            assert!(inside.is_empty(), "{name} {families:?}: on a tag36h11's square: {inside:?}");
            if families.contains(&"tag36h11") {
                // The tag36h11s are the same with the other families searched beside them.
                let mut a: Vec<_> =
                    found.found.iter().filter(|m| m.family == "tag36h11").map(|m| m.raw_corners[0].x).collect();
                let mut b: Vec<_> = tag36h11.iter().map(|m| m.raw_corners[0].x).collect();
                a.sort_by(f64::total_cmp);
                b.sort_by(f64::total_cmp);
                assert_eq!(a, b, "{name} {families:?}");
            }
            line += &format!(
                "; {families:?}: {} other-family tags ({} on a tag36h11), {} dropped as phantoms",
                others.len(),
                inside.len(),
                found.phantoms.len()
            );
        }
        eprintln!("{line}");
    }
}

/// Small tag16h5 tags, turned and blurred: read with no corrected bit, every one of the 30 ids
/// is still found from 1.8 px a cell (10.8 px tags), with its id and no wrong one; below, the
/// counts are printed (12 and 25 of 30 at 1.4 and 1.6 px; with 2 corrected bits 17 and 27,
/// and 2 wrong ids).
#[test]
fn small_turned_tag16h5s_are_found_with_exact_codes() {
    let mut line = String::new();
    for cell in [1.4f64, 1.6, 1.8, 2.0, 2.6, 3.0] {
        let mut found = 0;
        for id in 0..30u32 {
            let big = sheet(&[("tag16h5", id, 64, 64, 16)], 224, 224);
            let turned = imageproc::geometric_transformations::rotate_about_center(
                &big,
                0.35 + id as f32 * 0.05,
                imageproc::geometric_transformations::Interpolation::Bilinear,
                imageproc::geometric_transformations::Border::Constant(image::Luma([225])),
            );
            let side = (224.0 * cell / 16.0).round() as u32;
            let small = image::imageops::resize(&turned, side, side, image::imageops::FilterType::Triangle);
            let mut frame = GrayImage::from_pixel(side + 40, side + 40, image::Luma([225]));
            image::imageops::overlay(&mut frame, &small, 20, 20);
            let frame = image::imageops::blur(&frame, 0.7);
            let read = detect_all(&frame, &["tag16h5"]).found;
            assert!(read.iter().all(|m| m.id == id && m.hamming == 0), "{cell} px, id {id}: {:?}", ids(&read));
            found += usize::from(!read.is_empty());
        }
        if cell >= 1.8 {
            assert_eq!(found, 30, "{cell} px a cell");
        }
        line += &format!(" {cell} px: {found}/30;");
    }
    eprintln!("tag16h5 turned and blurred, found per cell size:{line}");
}
