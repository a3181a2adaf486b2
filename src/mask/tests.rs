use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use image::{GrayImage, Luma};

use super::*;

const FILE: &str = "scene.toml";
const FIELD: &str = "inputs.mask";

fn run(gray: &GrayImage, polarity: Polarity) -> (ShadowMask, PreprocessReport) {
    match preprocess(gray, polarity, Path::new(FILE), FIELD) {
        Ok(r) => r,
        Err(e) => panic!("preprocess failed: {e}"),
    }
}

/// Paint the half-open rectangle [x0, x1) × [y0, y1) with `v`.
fn rect(img: &mut GrayImage, (x0, y0, x1, y1): (u32, u32, u32, u32), v: u8) {
    for y in y0..y1 {
        for x in x0..x1 {
            img.put_pixel(x, y, Luma([v]));
        }
    }
}

fn mask_of(w: u32, h: u32, f: impl Fn(u32, u32) -> bool) -> ShadowMask {
    let pixels = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| f(x, y)).collect();
    ShadowMask { width: w, height: h, pixels }
}

fn in_rect((x0, y0, x1, y1): (u32, u32, u32, u32), x: u32, y: u32) -> bool {
    x >= x0 && x < x1 && y >= y0 && y < y1
}

#[test]
fn brighter_of_two_blobs_is_kept() {
    let mut img = GrayImage::new(40, 30);
    let dim = (2, 3, 12, 20);
    let bright = (20, 5, 35, 25);
    rect(&mut img, dim, 180);
    rect(&mut img, bright, 250);
    let (m, report) = run(&img, Polarity::White);
    assert_eq!(m, mask_of(40, 30, |x, y| in_rect(bright, x, y)));
    assert_eq!(report.contours, 2);
    assert_eq!(report.chosen_contour_mean, 250.0);
    assert_eq!(report.shadow_pixels, 15 * 20);
    assert_eq!(m.count(), 15 * 20);
    assert!(m.get(25, 10) && !m.get(5, 5));
}

#[test]
fn equal_means_keep_the_larger_contour_not_the_first() {
    let mut img = GrayImage::new(30, 30);
    rect(&mut img, (15, 2, 25, 8), 200); // first in row-major order, 60 px
    rect(&mut img, (2, 12, 12, 28), 200); // 160 px
    let (m, _) = run(&img, Polarity::White);
    assert_eq!(m, mask_of(30, 30, |x, y| in_rect((2, 12, 12, 28), x, y)));
}

#[test]
fn equal_means_and_sizes_keep_the_first_contour() {
    let mut img = GrayImage::new(30, 30);
    rect(&mut img, (15, 2, 25, 8), 200);
    rect(&mut img, (2, 12, 12, 18), 200);
    let (m, _) = run(&img, Polarity::White);
    assert_eq!(m, mask_of(30, 30, |x, y| in_rect((15, 2, 25, 8), x, y)));
}

#[test]
fn ring_hole_is_filled() {
    let mut img = GrayImage::new(32, 32);
    rect(&mut img, (4, 6, 28, 26), 255);
    rect(&mut img, (10, 12, 20, 20), 0);
    let (m, report) = run(&img, Polarity::White);
    assert_eq!(m, mask_of(32, 32, |x, y| in_rect((4, 6, 28, 26), x, y)));
    assert_eq!(report.contours, 1);
    // The hole's black pixels count in the mean, as they would in the filled OpenCV contour.
    let (ring, hole) = (24.0 * 20.0, 10.0 * 8.0);
    assert!((report.chosen_contour_mean - 255.0 * (ring - hole) / ring).abs() < 1e-9);
}

#[test]
fn black_polarity_marks_dark_shadow() {
    let mut img = GrayImage::from_pixel(30, 20, Luma([255]));
    rect(&mut img, (5, 5, 15, 15), 0); // the shadow: darkest
    rect(&mut img, (20, 2, 27, 9), 90); // dark, but less so
    let (m, report) = run(&img, Polarity::Black);
    assert_eq!(m, mask_of(30, 20, |x, y| in_rect((5, 5, 15, 15), x, y)));
    assert_eq!(report.chosen_contour_mean, 255.0);
    // The same image read as white-is-shadow has its white background as the one region.
    let (white, _) = run(&img, Polarity::White);
    assert!(white.get(0, 0) && white.get(29, 19));
}

/// A soft blob: 255 at `c`, falling linearly to 0 at radius `r`.
fn soft_blob(img: &mut GrayImage, c: (f64, f64), r: f64, peak: f64) {
    for (x, y, p) in img.enumerate_pixels_mut() {
        let d = ((x as f64 + 0.5 - c.0).powi(2) + (y as f64 + 0.5 - c.1).powi(2)).sqrt();
        let v = (peak * (1.0 - d / r)).max(0.0).round() as u8;
        p.0[0] = p.0[0].max(v);
    }
}

#[test]
fn soft_gray_blob_keeps_its_core() {
    let mut img = GrayImage::new(80, 60);
    soft_blob(&mut img, (25.0, 30.0), 20.0, 255.0);
    soft_blob(&mut img, (65.0, 15.0), 10.0, 160.0); // a weaker, smaller detection
    let (m, report) = run(&img, Polarity::White);
    let level = report.otsu_level;
    assert!(level > 20 && level < 200, "level {level}");
    // M is exactly the strong blob's above-threshold disc: its core in, its faint rim out.
    let expected = mask_of(80, 60, |x, y| x < 50 && img.get_pixel(x, y).0[0] > level);
    assert_eq!(m, expected);
    assert!(m.get(25, 30) && m.get(30, 30));
    assert!(!m.get(25, 49) && !m.get(65, 15));
    let disc = |r: f64| std::f64::consts::PI * r * r;
    let r_level = 20.0 * (1.0 - level as f64 / 255.0);
    assert!((m.count() as f64 - disc(r_level)).abs() < 0.1 * disc(r_level));
}

#[test]
fn no_shadow_is_an_input_error_naming_the_field() {
    let file = PathBuf::from("scenes/a.toml");
    for (img, polarity) in
        [(GrayImage::new(16, 12), Polarity::White), (GrayImage::from_pixel(16, 12, Luma([255])), Polarity::Black)]
    {
        let err = preprocess(&img, polarity, &file, "inputs.masks.rotated").unwrap_err();
        assert!(err.is_input_error());
        match &err {
            Error::Input { file: f, field, message } => {
                assert_eq!(f, &file);
                assert_eq!(field, "inputs.masks.rotated");
                assert!(message.contains("no shadow pixels"), "{message}");
            }
            other => panic!("unexpected error {other:?}"),
        }
        let text = err.to_string();
        assert!(text.starts_with("scenes/a.toml: inputs.masks.rotated: "), "{text}");
    }
}

#[test]
fn one_gray_value_is_all_shadow_unless_black() {
    let img = GrayImage::from_pixel(7, 5, Luma([40]));
    let (m, report) = run(&img, Polarity::White);
    assert_eq!(report.otsu_level, 0);
    assert_eq!(m.count(), 35);
}

#[test]
fn regions_touching_the_image_border_are_filled() {
    // A frame around the whole image: the hole is enclosed only with the image edges as walls.
    let mut img = GrayImage::from_pixel(20, 16, Luma([255]));
    rect(&mut img, (3, 3, 17, 13), 0);
    let (m, report) = run(&img, Polarity::White);
    assert_eq!(report.contours, 1);
    assert_eq!(m.count(), 20 * 16);

    // A U open at the left edge, with a hole, touching top and left; plus a dimmer blob.
    let mut img = GrayImage::new(24, 18);
    rect(&mut img, (0, 0, 10, 12), 255);
    rect(&mut img, (3, 3, 7, 8), 0);
    rect(&mut img, (14, 10, 24, 18), 200); // bottom-right corner, dimmer
    let (m, _) = run(&img, Polarity::White);
    assert_eq!(m, mask_of(24, 18, |x, y| in_rect((0, 0, 10, 12), x, y)));

    // The same, but the corner blob is the brighter one.
    rect(&mut img, (14, 10, 24, 18), 255);
    rect(&mut img, (18, 14, 20, 16), 0);
    let (m, _) = run(&img, Polarity::White);
    assert_eq!(m, mask_of(24, 18, |x, y| in_rect((14, 10, 24, 18), x, y)));

    // A one-pixel-wide column along the left edge.
    let mut img = GrayImage::new(10, 10);
    rect(&mut img, (0, 2, 1, 9), 255);
    let (m, _) = run(&img, Polarity::White);
    assert_eq!(m, mask_of(10, 10, |x, y| in_rect((0, 2, 1, 9), x, y)));
}

// ---- Independent reference: connected-component labeling and hole filling by brute force. ----

use crate::base::SplitMix64 as Rng;

/// Uniform in 0..n, as image coordinates.
fn below(rng: &mut Rng, n: u32) -> u32 {
    rng.below(u64::from(n)) as u32
}

/// M by brute force: 8-connected components of `v > level` in row-major order of their first
/// pixel; each component's filled region is everything not 4-connected to outside the image
/// through non-component pixels; the highest exact mean wins, ties to the larger, then the first.
fn reference_mask(gray: &GrayImage, level: u8) -> Option<ShadowMask> {
    let (w, h) = (gray.width() as i64, gray.height() as i64);
    let idx = |x: i64, y: i64| (y * w + x) as usize;
    let fg: Vec<bool> = gray.as_raw().iter().map(|&v| v > level).collect();
    let mut label = vec![usize::MAX; fg.len()];
    let mut components: Vec<Vec<usize>> = Vec::new();
    for start in 0..fg.len() {
        if !fg[start] || label[start] != usize::MAX {
            continue;
        }
        let id = components.len();
        let mut members = vec![];
        let mut queue = VecDeque::from([start]);
        label[start] = id;
        while let Some(i) = queue.pop_front() {
            members.push(i);
            let (x, y) = (i as i64 % w, i as i64 / w);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && nx < w && ny < h {
                        let j = idx(nx, ny);
                        if fg[j] && label[j] == usize::MAX {
                            label[j] = id;
                            queue.push_back(j);
                        }
                    }
                }
            }
        }
        components.push(members);
    }
    let mut best: Option<(Vec<bool>, u64, u64)> = None;
    for (id, _) in components.iter().enumerate() {
        let wall: Vec<bool> = label.iter().map(|&l| l == id).collect();
        let mut outside = vec![false; fg.len()];
        let mut queue = VecDeque::new();
        for y in 0..h {
            for x in 0..w {
                let edge = x == 0 || y == 0 || x == w - 1 || y == h - 1;
                if edge && !wall[idx(x, y)] {
                    outside[idx(x, y)] = true;
                    queue.push_back((x, y));
                }
            }
        }
        while let Some((x, y)) = queue.pop_front() {
            for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                let (nx, ny) = (x + dx, y + dy);
                if nx >= 0 && ny >= 0 && nx < w && ny < h {
                    let j = idx(nx, ny);
                    if !wall[j] && !outside[j] {
                        outside[j] = true;
                        queue.push_back((nx, ny));
                    }
                }
            }
        }
        let filled: Vec<bool> = outside.iter().map(|&o| !o).collect();
        let (mut sum, mut count) = (0u64, 0u64);
        for (i, &f) in filled.iter().enumerate() {
            if f {
                sum += gray.as_raw()[i] as u64;
                count += 1;
            }
        }
        let better = match &best {
            None => true,
            Some((_, bs, bc)) => {
                let (lhs, rhs) = ((sum as u128) * (*bc as u128), (*bs as u128) * (count as u128));
                lhs > rhs || (lhs == rhs && count > *bc)
            }
        };
        if better {
            best = Some((filled, sum, count));
        }
    }
    best.map(|(pixels, _, _)| ShadowMask { width: w as u32, height: h as u32, pixels })
}

/// Random scenes of filled and hollow rectangles (nested, overlapping, touching the border and
/// each other diagonally) over sparse low-level noise.
fn random_scene(rng: &mut Rng) -> GrayImage {
    let (w, h) = (20 + below(rng, 40), 16 + below(rng, 32));
    let mut img = GrayImage::new(w, h);
    for p in img.pixels_mut() {
        if below(rng, 6) == 0 {
            p.0[0] = below(rng, 60) as u8;
        }
    }
    for _ in 0..1 + below(rng, 8) {
        let (x0, y0) = (below(rng, w), below(rng, h));
        let (x1, y1) = ((x0 + 1 + below(rng, w / 2)).min(w), (y0 + 1 + below(rng, h / 2)).min(h));
        let v = 100 + below(rng, 156) as u8;
        rect(&mut img, (x0, y0, x1, y1), v);
        if below(rng, 2) == 0 && x1 - x0 > 2 && y1 - y0 > 2 {
            let t = 1 + below(rng, 2);
            let inner = (x0 + t, y0 + t, x1.saturating_sub(t), y1.saturating_sub(t));
            if inner.0 < inner.2 && inner.1 < inner.3 {
                rect(&mut img, inner, below(rng, 40) as u8);
            }
        }
    }
    img
}

#[test]
fn kept_region_matches_brute_force() {
    let mut rng = Rng::new(0x9E37_79B9_7F4A_7C15);
    let mut checked = 0;
    for _ in 0..300 {
        let img = random_scene(&mut rng);
        let level = imageproc::contrast::otsu_level(&img);
        let expected = reference_mask(&img, level);
        let got = preprocess(&img, Polarity::White, Path::new(FILE), FIELD);
        match (expected, got) {
            (Some(e), Ok((m, report))) => {
                assert_eq!(report.otsu_level, level);
                assert_eq!(m, e);
                assert_eq!(report.shadow_pixels, m.count());
                // Black polarity on the inverted image is the same mask.
                let mut inverted = img.clone();
                inverted.pixels_mut().for_each(|p| p.0[0] = 255 - p.0[0]);
                assert_eq!(run(&inverted, Polarity::Black).0, m);
                checked += 1;
            }
            (None, Err(e)) => assert!(e.is_input_error()),
            (e, g) => panic!("reference {:?} vs preprocess {:?}", e.is_some(), g.is_ok()),
        }
    }
    assert!(checked > 250, "only {checked} scenes had shadow");
}

#[test]
fn otsu_matches_imageproc() {
    let mut rng = Rng::new(12345);
    for case in 0..200 {
        let (w, h) = (1 + below(&mut rng, 50), 1 + below(&mut rng, 50));
        let spread = [1, 2, 3, 16, 256][case % 5];
        let base = below(&mut rng, 256 - spread + 1);
        let mut img = GrayImage::new(w, h);
        for p in img.pixels_mut() {
            p.0[0] = (base + below(&mut rng, spread)) as u8;
        }
        assert_eq!(otsu_level(&img), imageproc::contrast::otsu_level(&img), "case {case}");
    }
}

#[test]
fn fill_of_a_diagonal_loop_encloses_its_inside() {
    // A diamond traced through 8-neighbors: the 4-flood must not leak through diagonal steps.
    let pts = [(2, 0), (3, 1), (4, 2), (3, 3), (2, 4), (1, 3), (0, 2), (1, 1)];
    let region = fill::FilledRegion::new(&pts).unwrap();
    let filled: Vec<(u32, u32)> = region.pixels().collect();
    assert_eq!(filled.len(), 8 + 5);
    for p in [(2, 1), (1, 2), (2, 2), (3, 2), (2, 3)] {
        assert!(filled.contains(&p));
    }
    assert!(!filled.contains(&(0, 0)) && !filled.contains(&(4, 4)));
}

// ---- Loading ----

#[test]
fn loads_16_bit_gray_alpha_rgb_and_rgba() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name);

    let g16 =
        image::ImageBuffer::<Luma<u16>, Vec<u16>>::from_fn(4, 3, |x, _| Luma([[0, 257 * 128, 65535, 300][x as usize]]));
    g16.save(path("g16.png")).unwrap();
    let g = load_gray(&path("g16.png"), FIELD).unwrap();
    assert_eq!(g.dimensions(), (4, 3));
    assert_eq!(g.get_pixel(0, 0).0, [0]);
    assert_eq!(g.get_pixel(1, 2).0, [128]);
    assert_eq!(g.get_pixel(2, 1).0, [255]);
    assert_eq!(g.get_pixel(3, 0).0, [1]); // 300 / 257 rounds to 1

    let rgb = image::RgbImage::from_fn(3, 2, |x, _| image::Rgb([[255, 255, 255], [0, 0, 0], [0, 255, 0]][x as usize]));
    rgb.save(path("rgb.png")).unwrap();
    let g = load_gray(&path("rgb.png"), FIELD).unwrap();
    assert_eq!(g.get_pixel(0, 1).0, [255]);
    assert_eq!(g.get_pixel(1, 1).0, [0]);
    assert_eq!(g.get_pixel(2, 0).0, [182]); // 0.7152 · 255, Rec. 709 luma

    let rgba = image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 200, 200, 0]));
    rgba.save(path("rgba.png")).unwrap();
    assert_eq!(load_gray(&path("rgba.png"), FIELD).unwrap().get_pixel(1, 1).0, [200]);

    let la = image::GrayAlphaImage::from_pixel(2, 2, image::LumaA([77, 10]));
    la.save(path("la.png")).unwrap();
    assert_eq!(load_gray(&path("la.png"), FIELD).unwrap().get_pixel(0, 0).0, [77]);

    // An 8-bit gray JPEG saved under a misleading extension still loads by content.
    let mut jpeg = GrayImage::new(16, 16);
    rect(&mut jpeg, (4, 4, 12, 12), 255);
    jpeg.save_with_format(path("mask.png.jpg"), image::ImageFormat::Jpeg).unwrap();
    std::fs::rename(path("mask.png.jpg"), path("mask_really_jpeg.png")).unwrap();
    let g = load_gray(&path("mask_really_jpeg.png"), FIELD).unwrap();
    assert!(g.get_pixel(8, 8).0[0] > 200 && g.get_pixel(0, 0).0[0] < 50);
    let (m, _) = run(&g, Polarity::White);
    assert!(m.get(8, 8) && !m.get(1, 1));
}

#[test]
fn load_errors_name_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.png");
    match load_gray(&missing, FIELD) {
        Err(Error::Input { file, field, message }) => {
            assert_eq!(file, missing);
            assert_eq!(field, FIELD);
            assert!(message.contains("cannot read"), "{message}");
        }
        other => panic!("expected an input error naming the field, got {other:?}"),
    }

    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"this is not an image").unwrap();
    match load_gray(&junk, "inputs.masks.gt") {
        Err(Error::Input { file, field, .. }) => {
            assert_eq!(file, junk);
            assert_eq!(field, "inputs.masks.gt");
        }
        other => panic!("expected an input error, got {other:?}"),
    }

    // A truncated PNG: recognized, but undecodable.
    let good = dir.path().join("good.png");
    GrayImage::new(64, 64).save(&good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.path().join("cut.png");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let err = load_gray(&cut, FIELD).unwrap_err();
    assert!(err.is_input_error());
    assert!(err.to_string().contains("cut.png"), "{err}");
}

#[test]
fn polarity_reads_lowercase() {
    #[derive(serde::Deserialize)]
    struct S {
        p: Polarity,
    }
    let s: S = toml::from_str("p = \"black\"").unwrap();
    assert_eq!(s.p, Polarity::Black);
    assert!(toml::from_str::<S>("p = \"Black\"").is_err());
    assert_eq!(Polarity::default(), Polarity::White);
}

// ---------------------------------------------------------------------------------------------
// The object rule

/// An object region: the rectangle `r` as the object's image, no separate footprint.
fn object_at(w: u32, h: u32, r: (u32, u32, u32, u32)) -> ObjectRegion {
    let pixels: Vec<bool> = (0..w * h).map(|i| in_rect(r, i % w, i / w)).collect();
    ObjectRegion::new(w, h, &pixels, &vec![false; pixels.len()])
}

fn run_near(gray: &GrayImage, object: &ObjectRegion) -> Preprocessed {
    match preprocess_near(gray, Polarity::White, Some(object), Path::new(FILE), FIELD) {
        Ok(r) => r,
        Err(e) => panic!("preprocess failed: {e}"),
    }
}

/// A 120 × 90 mask: the object's image at (40..60, 30..60), its shadow a 30 × 12 bar leaving
/// its right side.
const OBJECT: (u32, u32, u32, u32) = (40, 30, 60, 60);
const SHADOW: (u32, u32, u32, u32) = (60, 45, 90, 57);

fn shadow_mask() -> GrayImage {
    let mut img = GrayImage::new(120, 90);
    rect(&mut img, SHADOW, 255);
    img
}

#[test]
fn a_speck_first_in_scan_order_no_longer_wins() {
    let mut img = shadow_mask();
    rect(&mut img, (10, 2, 13, 5), 255); // 3 × 3, far, first in row-major order
    let object = object_at(120, 90, OBJECT);
    // Without the object rule the tie goes to the larger region already...
    assert_eq!(run(&img, Polarity::White).0, mask_of(120, 90, |x, y| in_rect(SHADOW, x, y)));
    // ...and with it the speck is dropped outright and reported.
    let p = run_near(&img, &object);
    assert_eq!(p.mask, mask_of(120, 90, |x, y| in_rect(SHADOW, x, y)));
    assert_eq!(p.report.dropped, vec![9]);
    assert!(p.report.survivors.is_empty() && !p.report.fallback_largest);
}

#[test]
fn a_brighter_far_blob_loses_to_the_shadow_touching_the_object() {
    let mut img = GrayImage::new(120, 90);
    rect(&mut img, SHADOW, 200);
    rect(&mut img, (95, 5, 115, 25), 255); // brighter and larger, far from the object
    let p = run_near(&img, &object_at(120, 90, OBJECT));
    assert_eq!(p.mask, mask_of(120, 90, |x, y| in_rect(SHADOW, x, y)));
    assert_eq!(p.report.dropped, vec![400]);
    // The thesis's rule alone would have kept the blob.
    assert!(run(&img, Polarity::White).0.get(100, 10));
}

#[test]
fn a_shadow_piece_beyond_the_object_survives_and_umbra_keeps_it() {
    let mut img = shadow_mask();
    rect(&mut img, (20, 40, 40, 50), 255); // the part on the object's other side, 200 px
    let p = run_near(&img, &object_at(120, 90, OBJECT));
    assert_eq!(p.report.survivors, vec![200]);
    assert!(p.report.dropped.is_empty());
    let (umbra, sel) = p.umbra_mask(SIZEABLE_FRACTION);
    assert!(umbra[45 * 120 + 25] && umbra[50 * 120 + 70]);
    assert_eq!(sel.kept, vec![360, 200]);
    assert_eq!(p.thesis_selection().kept, vec![360]);
    assert_eq!(p.thesis_selection().dropped, vec![200]);
}

#[test]
fn a_bright_speck_touching_the_object_loses_to_the_dimmer_shadow() {
    // Anti-aliasing specks of a difference mask sit on the object's outline, brighter than the
    // shadow's soft mean.
    let mut img = GrayImage::new(120, 90);
    rect(&mut img, SHADOW, 200);
    rect(&mut img, (45, 28, 47, 30), 255); // 4 px on the object's top edge
    let object = object_at(120, 90, OBJECT);
    assert!(object.speck_px > 4);
    let p = run_near(&img, &object);
    assert_eq!(p.mask, mask_of(120, 90, |x, y| in_rect(SHADOW, x, y)));
    assert_eq!(p.report.dropped, vec![4]);
}

#[test]
fn nothing_near_the_object_keeps_the_largest_and_says_so() {
    let mut img = GrayImage::new(120, 90);
    rect(&mut img, (90, 5, 100, 10), 255); // 50 px, brighter
    rect(&mut img, (2, 70, 30, 85), 200); // 420 px
    let p = run_near(&img, &object_at(120, 90, OBJECT));
    assert!(p.report.fallback_largest);
    assert_eq!(p.report.shadow_pixels, 420);
    assert_eq!(p.report.dropped, vec![50]);
    let warnings = checks::mask_warnings(&p.report, Polarity::White, "mask");
    assert_eq!(warnings.iter().map(|w| w.code).collect::<Vec<_>>(), vec![crate::warning::code::MASK_FAR_FROM_OBJECT]);
}

#[test]
fn inverted_all_white_and_photo_like_masks_are_flagged_and_soft_masks_are_not() {
    use crate::warning::code;
    let object = object_at(120, 90, OBJECT);
    let codes = |img: &GrayImage| {
        let p = run_near(img, &object);
        checks::mask_warnings(&p.report, Polarity::White, "mask").iter().map(|w| w.code).collect::<Vec<_>>()
    };
    assert!(codes(&shadow_mask()).is_empty());
    let mut inverted = shadow_mask();
    inverted.pixels_mut().for_each(|p| p.0[0] = 255 - p.0[0]);
    assert_eq!(codes(&inverted), vec![code::MASK_INVERTED]);
    assert_eq!(codes(&GrayImage::from_pixel(120, 90, Luma([255]))), vec![code::MASK_INVERTED]);
    // A photo: mid-gray ground with texture, a dark marker.
    let photo = GrayImage::from_fn(120, 90, |x, y| {
        Luma([if in_rect((30, 50, 70, 80), x, y) { 20 } else { 120 + ((x * 7 + y * 13) % 40) as u8 }])
    });
    assert!(codes(&photo).contains(&code::MASK_LOOKS_LIKE_PHOTO));
    // A soft confidence map: the shadow blurred, noise of a few levels.
    let mut soft = GrayImage::new(120, 90);
    soft_blob(&mut soft, (67.0, 45.0), 14.0, 240.0); // its core starts at the object's side
    assert!(codes(&soft).is_empty(), "{:?}", codes(&soft));
}

#[test]
fn auto_polarity_picks_the_class_that_touches_the_object_and_covers_less() {
    let object = object_at(120, 90, OBJECT);
    let mut inverted = shadow_mask();
    inverted.pixels_mut().for_each(|p| p.0[0] = 255 - p.0[0]);
    assert_eq!(checks::choose_polarity(&inverted, &object).0, Polarity::Black);
    assert_eq!(checks::choose_polarity(&shadow_mask(), &object).0, Polarity::White);
    // All white: black has no shadow class at all.
    assert_eq!(checks::choose_polarity(&GrayImage::from_pixel(120, 90, Luma([255])), &object).0, Polarity::White);
    // White's class lies far from the object, black's (the lit ground) touches it.
    let mut far = GrayImage::new(120, 90);
    rect(&mut far, (100, 2, 118, 12), 255);
    let (choice, looks) = checks::choose_polarity(&far, &object);
    assert_eq!(choice, Polarity::Black);
    assert!(!looks[0].touches_object && looks[1].touches_object);
}

#[test]
fn salt_bumps_on_the_shadow_go_only_where_the_mask_shows_salt() {
    let object = object_at(120, 90, OBJECT);
    let mut bumped = shadow_mask();
    bumped.put_pixel(75, 44, Luma([255])); // a one-pixel bump on the shadow's top edge
    bumped.put_pixel(60, 44, Luma([255])); // a bump touching the object's image: kept
                                           // Without salt elsewhere, a single pixel is signal: kept.
    let p = run_near(&bumped, &object);
    assert_eq!(p.report.shadow_pixels, 360 + 2);
    assert!(!p.report.salt_cleanup);
    // With salt far away (five specks), the bump away from the object is salt too.
    let mut salted = bumped.clone();
    for k in 0..5 {
        salted.put_pixel(5 + 20 * k, 85, Luma([255]));
    }
    let p = run_near(&salted, &object);
    assert!(p.report.salt_cleanup);
    assert_eq!(p.report.shadow_pixels, 360 + 1);
    assert!(p.mask.get(60, 44) && !p.mask.get(75, 44));
    assert!(p.report.rule.starts_with("salt noise seen"));
    // The shadow's own corners and edges are untouched.
    assert!(p.mask.get(60, 45) && p.mask.get(89, 56) && p.mask.get(89, 45));
}
