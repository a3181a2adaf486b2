//! Every family umbra detects, read from AprilRobotics' official tag images
//! (`../shared/data/apriltag_imgs`, read in place): each one enlarged to 16 px a cell on white paper, blurred by
//! σ 1 px, must read as its id with no wrong bit. (kornia-apriltag 0.2's tagCircle49h12 layout
//! had two bits misplaced, so every such tag read 2 bits wrong; `detect::family_table` corrects
//! it.)

mod common;

use umbra::pose::detect;
use umbra::pose::refine::GrayF;

#[test]
fn official_images_of_every_family_read_with_no_wrong_bit() {
    let Some(dir) = common::shared_data("apriltag_imgs") else { return };
    for (file, family, id) in [
        ("tag36_11_00042.png", "tag36h11", 42),
        ("tag41_12_00007.png", "tagStandard41h12", 7),
        ("tag52_13_00011.png", "tagStandard52h13", 11),
        ("tag21_07_00005.png", "tagCircle21h7", 5),
        ("tag49_12_00003.png", "tagCircle49h12", 3),
        ("tag48_12_00002.png", "tagCustom48h12", 2),
    ] {
        let tag = image::open(dir.join(file)).expect("image").to_luma8();
        let (w, h) = tag.dimensions();
        let (scale, pad) = (16u32, 32u32);
        let frame = image::GrayImage::from_fn(w * scale + 2 * pad, h * scale + 2 * pad, |x, y| {
            let inside = x >= pad && y >= pad && x < w * scale + pad && y < h * scale + pad;
            let white = !inside || tag.get_pixel((x - pad) / scale, (y - pad) / scale).0[0] > 128;
            image::Luma([if white { 230 } else { 25 }])
        });
        let frame = image::imageops::blur(&frame, 1.0);
        let found = detect::detect(&frame, &GrayF::from_luma(&frame), &[family]).expect("detector");
        let read: Vec<(u32, u8)> = found.iter().map(|m| (m.id, m.hamming)).collect();
        assert_eq!(read, vec![(id, 0)], "{family}");
    }
}
