//! The overlay PNG: the visible shadow of a light compared with M over the frame, colored as
//! thesis figure 5: TP red, FN green, FP blue.

use image::{imageops, Rgb, RgbImage};

use crate::mask::ShadowMask;
use crate::scene::Scene;
use crate::{Error, Result};

pub const TP_COLOR: [u8; 3] = [230, 40, 40];
pub const FN_COLOR: [u8; 3] = [40, 200, 60];
pub const FP_COLOR: [u8; 3] = [50, 90, 240];

/// The background in the mask's pixels: the scene's frame (cropped to `mask_region` and
/// resampled to the mask's size), or the gray mask itself, dimmed, when there is no frame.
pub fn background(scene: &Scene, mask: &ShadowMask) -> Result<RgbImage> {
    let (w, h) = (mask.width, mask.height);
    let Some(frame_path) = &scene.inputs.frame else {
        let mut img = RgbImage::new(w, h);
        for (x, y, p) in img.enumerate_pixels_mut() {
            let v = if mask.get(x, y) { 110 } else { 40 };
            *p = Rgb([v, v, v]);
        }
        return Ok(img);
    };
    let frame = crate::base::images::read_image(frame_path, "inputs.frame")?.to_rgb8();
    let cam = &scene.camera;
    if frame.dimensions() != (cam.width, cam.height) {
        return Err(Error::input(
            frame_path,
            "inputs.frame",
            format!(
                "the frame is {} × {} but camera.image_size is {} × {}",
                frame.width(),
                frame.height(),
                cam.width,
                cam.height
            ),
        ));
    }
    Ok(match scene.inputs.mask_region {
        None => frame,
        Some([x, y, rw, rh]) => {
            let (x0, y0) = (x.max(0.0).floor() as u32, y.max(0.0).floor() as u32);
            let cw = (rw.round() as u32).min(frame.width().saturating_sub(x0)).max(1);
            let ch = (rh.round() as u32).min(frame.height().saturating_sub(y0)).max(1);
            let crop = imageops::crop_imm(&frame, x0, y0, cw, ch).to_image();
            imageops::resize(&crop, w, h, imageops::FilterType::Triangle)
        }
    })
}

/// TP / FN / FP of a light's visible shadow (`shadow`, row-major in the mask's pixels) against
/// M, blended over `background` (mask-sized).
pub fn overlay(shadow: &[bool], mask: &ShadowMask, mut background: RgbImage) -> RgbImage {
    let w = mask.width as usize;
    for (i, (&s, &m)) in shadow.iter().zip(&mask.pixels).enumerate() {
        let color = match (s, m) {
            (true, true) => TP_COLOR,
            (false, true) => FN_COLOR,
            (true, false) => FP_COLOR,
            (false, false) => continue,
        };
        let p = background.get_pixel_mut((i % w) as u32, (i / w) as u32);
        for c in 0..3 {
            p.0[c] = ((p.0[c] as u16 * 2 + color[c] as u16 * 3) / 5) as u8;
        }
    }
    background
}

/// Encodes a gray image as PNG bytes.
pub fn png_bytes_gray(img: &image::GrayImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| Error::Write { path: "mask.png".into(), error: std::io::Error::other(e) })?;
    Ok(out.into_inner())
}

/// Encodes an RGB image as PNG bytes.
pub fn png_bytes(img: &RgbImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| Error::Write { path: "overlay.png".into(), error: std::io::Error::other(e) })?;
    Ok(out.into_inner())
}
