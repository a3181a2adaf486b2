//! Phone photos: the EXIF orientation applied on reading, K from the EXIF 35 mm focal length,
//! HEIC refused with a conversion. The photos are rendered frames stored as a phone stores
//! them: JPEG, sRGB, portrait pixels kept landscape with "rotate 90°" in the EXIF.

mod common;

use std::path::Path;

use glam::{DMat3, DVec2, DVec3};
use image::RgbImage;
use umbra::render::{render_linear, FrameStyle, Scenery};
use umbra::scene::camera::Camera;
use umbra::scene::mesh::Mesh;
use umbra::synth::marker::TagPattern;

const SIZE: f64 = 0.1;

/// An upright portrait frame (`w` × `h`, h > w) of tag 9, sRGB-encoded.
fn portrait(cam: &Camera) -> RgbImage {
    let tag = TagPattern::tag36h11(9).unwrap();
    let ground = |q: DVec2| tag.color_at(q, SIZE).unwrap_or([0.4, 0.38, 0.35]);
    let scenery = Scenery { ground: &ground, object_color: [0.5; 3], shadow_factor: 0.5, sky: [0.6; 3] };
    let empty = Mesh { vertices: Vec::new(), triangles: Vec::new() };
    let style = FrameStyle { with_object: false, marker_size: SIZE, light: DVec3::Z, sun_radius_deg: None };
    render_linear(cam, &empty, style, &scenery, 2).to_srgb8()
}

/// A JPEG of `stored` with an EXIF block holding `orientation` and, if given, the 35 mm focal
/// length.
fn jpeg_with_exif(stored: &RgbImage, orientation: u16, focal_35mm: Option<u16>) -> Vec<u8> {
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95).encode_image(stored).unwrap();
    let fields: Vec<exif::Field> = [
        Some(exif::Field {
            tag: exif::Tag::Orientation,
            ifd_num: exif::In::PRIMARY,
            value: exif::Value::Short(vec![orientation]),
        }),
        focal_35mm.map(|f| exif::Field {
            tag: exif::Tag::FocalLengthIn35mmFilm,
            ifd_num: exif::In::PRIMARY,
            value: exif::Value::Short(vec![f]),
        }),
    ]
    .into_iter()
    .flatten()
    .collect();
    let mut writer = exif::experimental::Writer::new();
    for f in &fields {
        writer.push_field(f);
    }
    let mut tiff = std::io::Cursor::new(Vec::new());
    writer.write(&mut tiff, false).unwrap();
    let tiff = tiff.into_inner();
    // APP1 "Exif\0\0" + TIFF, right after the start-of-image marker.
    let mut out = jpeg[..2].to_vec();
    out.extend_from_slice(&[0xff, 0xe1]);
    out.extend_from_slice(&((tiff.len() + 8) as u16).to_be_bytes());
    out.extend_from_slice(b"Exif\0\0");
    out.extend_from_slice(&tiff);
    out.extend_from_slice(&jpeg[2..]);
    out
}

fn angle_deg(a: &DMat3, b: &DMat3) -> f64 {
    let r = *a * b.transpose();
    (((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) / 2.0).clamp(-1.0, 1.0)).acos().to_degrees()
}

fn write_scene(dir: &Path, camera_lines: &str) -> std::path::PathBuf {
    let text = format!(
        "[camera]\n{camera_lines}\n\n[marker]\nsize = {SIZE}\nfamily = \"tag36h11\"\n\n\
         [object]\nkind = \"box\"\nsize = [0.04, 0.04, 0.05]\n\n[inputs]\nmask = \"mask.png\"\nframe = \"frame.jpg\"\n"
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn portrait_camera() -> Camera {
    let (w, h) = (480, 640);
    let eye = common::light(200.0, 55.0) * 0.6;
    Camera::look_at(eye, DVec3::ZERO, Camera::k_from_fov_y(60.0, w, h), w, h)
}

#[test]
fn a_portrait_photo_stored_turned_is_read_upright() {
    let cam = portrait_camera();
    let upright = portrait(&cam);
    // Orientation 6: "rotate 90° clockwise to show", so the pixels are stored turned the other way.
    let stored = image::imageops::rotate270(&upright);
    assert_eq!(stored.dimensions(), (640, 480));
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("frame.jpg"), jpeg_with_exif(&stored, 6, None)).unwrap();
    let k = umbra::base::mat3_rows(cam.k);
    let path = write_scene(dir.path(), &format!("image_size = [480, 640]\nK = {k:?}"));
    let read = umbra::base::images::read_image(&dir.path().join("frame.jpg"), "inputs.frame").unwrap();
    assert_eq!((read.width(), read.height()), (480, 640));
    let scene = umbra::pipeline::load_scene(&path).expect("the pose from the upright frame");
    let rotation = angle_deg(&scene.camera.r, &cam.r);
    assert!(rotation < 0.3, "rotation off by {rotation}°");
    assert!((scene.camera.t - cam.t).length() / cam.t.length() < 0.005);

    // A mask made from the stored pixels (640 × 480) is named as such.
    image::GrayImage::new(640, 480).save(dir.path().join("mask.png")).unwrap();
    match umbra::pipeline::prepare(scene, None) {
        Err(umbra::Error::Input { field, message, .. }) => {
            assert_eq!(field, "inputs.mask");
            assert!(message.contains("before its EXIF orientation"), "{message}");
        }
        Err(e) => panic!("expected an input error, got {e}"),
        Ok(_) => panic!("a mask of the stored size was accepted"),
    }

    // image_size given as the stored size: the error says the frame is read upright.
    let path = write_scene(dir.path(), &format!("image_size = [640, 480]\nK = {k:?}"));
    match umbra::pipeline::load_scene(&path) {
        Err(umbra::Error::Input { field, message, .. }) => {
            assert_eq!(field, "inputs.frame");
            assert!(message.contains("upright"), "{message}");
        }
        Err(e) => panic!("expected an input error, got {e}"),
        Ok(_) => panic!("a turned image_size was accepted"),
    }
}

#[test]
fn without_intrinsics_the_exif_focal_length_gives_k() {
    let cam = portrait_camera();
    let upright = portrait(&cam);
    // The 35 mm equivalent of the camera's focal length, rounded to a millimetre as phones do.
    let diagonal = 480f64.hypot(640.0);
    let f35 = (cam.k.x_axis.x * 36f64.hypot(24.0) / diagonal).round();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("frame.jpg"), jpeg_with_exif(&upright, 1, Some(f35 as u16))).unwrap();
    let path = write_scene(dir.path(), "image_size = [480, 640]");
    let scene = umbra::pipeline::load_scene(&path).expect("K from EXIF");
    assert_eq!(scene.intrinsics, umbra::pose::IntrinsicsSource::Exif);
    let f = scene.camera.k.x_axis.x;
    assert!((f / cam.k.x_axis.x - 1.0).abs() < 0.02, "f {f} px, truth {}", cam.k.x_axis.x);
    assert_eq!(scene.pose.as_ref().unwrap().intrinsics, umbra::pose::IntrinsicsSource::Exif);
    let rotation = angle_deg(&scene.camera.r, &cam.r);
    assert!(rotation < 1.0, "rotation off by {rotation}°");
    // The estimate warns that a calibration is better.
    let mask = image::GrayImage::from_fn(480, 640, |x, y| {
        image::Luma([if (200..260).contains(&x) && (400..440).contains(&y) { 255 } else { 0 }])
    });
    mask.save(dir.path().join("mask.png")).unwrap();
    let prepared = umbra::pipeline::prepare(scene, None).expect("prepared");
    assert!(
        prepared.warnings.iter().any(|w| w.code == umbra::warning::code::INTRINSICS_FROM_EXIF),
        "{:?}",
        prepared.warnings
    );

    // No EXIF focal length and no K: the error names camera.K and the frame.
    std::fs::write(dir.path().join("frame.jpg"), jpeg_with_exif(&upright, 1, None)).unwrap();
    match umbra::pipeline::load_scene(&path) {
        Err(umbra::Error::Input { field, message, .. }) => {
            assert_eq!(field, "camera.K");
            assert!(message.contains("EXIF") && message.contains("frame.jpg"), "{message}");
        }
        Err(e) => panic!("expected an input error, got {e}"),
        Ok(_) => panic!("a scene without intrinsics loaded"),
    }
}

#[test]
fn heic_photos_are_refused_with_a_conversion() {
    let dir = tempfile::tempdir().unwrap();
    // The start of an iPhone HEIC file: an ISO-BMFF `ftyp` box of brand heic.
    let mut bytes = vec![0, 0, 0, 24];
    bytes.extend_from_slice(b"ftypheic\0\0\0\0mif1heic");
    bytes.extend_from_slice(&[0u8; 64]);
    std::fs::write(dir.path().join("frame.jpg"), bytes).unwrap();
    let path = write_scene(dir.path(), "image_size = [480, 640]\nfov_y_deg = 60");
    match umbra::pipeline::load_scene(&path) {
        Err(umbra::Error::Input { field, message, .. }) => {
            assert_eq!(field, "inputs.frame");
            assert!(message.contains("HEIC") && message.contains("heif-convert"), "{message}");
        }
        Err(e) => panic!("expected an input error, got {e}"),
        Ok(_) => panic!("a HEIC file loaded"),
    }
}
