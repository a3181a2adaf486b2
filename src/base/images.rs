//! Reading images from disk (masks, frames, photos), all behind one size limit and with errors that
//! name the file and the scene field it came from.

use std::path::Path;

use image::{DynamicImage, ImageError, ImageReader};

use crate::error::{Error, Result};

/// The most pixels an image (mask or frame) or `camera.image_size` may have: 40 megapixels
/// (e.g. 8000 × 5000; an 8K UHD frame, 7680 × 4320, is 33.2 megapixels). Larger images are
/// refused from their header, before any pixel is decoded: preparing a mask costs about 40 bytes
/// a pixel (gray image, M, the scorer's prefix sums, umbra's weights), so 40 megapixels already
/// take about 1.6 GB.
pub const MAX_IMAGE_PIXELS: u64 = 40_000_000;

/// The size-limit message for a `width` × `height` image, or `None` within the limit.
pub fn image_size_error(width: u64, height: u64) -> Option<String> {
    let pixels = width.saturating_mul(height);
    (pixels > MAX_IMAGE_PIXELS).then(|| {
        format!(
            "the image is {width} × {height} = {pixels} pixels, more than umbra's limit of {MAX_IMAGE_PIXELS} \
             pixels (40 megapixels); downscale it (and K with it) or crop it"
        )
    })
}

/// Reads an image of any supported format (PNG, JPEG; guessed from the content, not the
/// extension), refusing empty images and images over [`MAX_IMAGE_PIXELS`] from the header, before
/// decoding. `field` is the scene field the path came from; errors name the file and that field.
///
/// The image comes upright: an EXIF orientation (phones store a portrait photo as a landscape
/// image with "rotate 90°" in its EXIF) is applied, so sizes, K, corners and masks all refer to
/// the image as it is shown. HEIC/HEIF files are refused with the command that converts them.
pub fn read_image(path: &Path, field: &str) -> Result<DynamicImage> {
    let format = checked_header(path, field)?.2;
    let mut reader = open_reader(path, field)?;
    // The decoder's own allocation limit, raised to what the largest allowed image needs (16-bit
    // RGBA); the pixel limit above is the one users meet.
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_IMAGE_PIXELS * 8 + (64 << 20));
    reader.limits(limits);
    let decode_err = |e| decode_error(path, field, e);
    let mut decoder = reader.into_decoder().map_err(decode_err)?;
    // An unreadable orientation tag is no reason to refuse the pixels: they are taken as stored.
    let orientation =
        image::ImageDecoder::orientation(&mut decoder).unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut image = DynamicImage::from_decoder(decoder).map_err(decode_err)?;
    image.apply_orientation(orientation);
    // The JPEG decoder fills a cut file's missing rows with gray instead of failing: refuse a
    // JPEG whose last scan has no end-of-image marker.
    if format == Some(image::ImageFormat::Jpeg) {
        let bytes = std::fs::read(path).map_err(|e| read_error(path, field, e))?;
        if jpeg_is_truncated(&bytes) {
            return Err(Error::input(path, field, "truncated JPEG file (no end-of-image marker after its last scan)"));
        }
    }
    Ok(image)
}

/// An image's width and height as it is shown (its EXIF orientation applied), from its header
/// alone, with [`read_image`]'s checks and messages: for what needs the size but not the pixels.
pub fn read_upright_size(path: &Path, field: &str) -> Result<(u32, u32)> {
    let (width, height, _) = checked_header(path, field)?;
    Ok(if stored_orientation(path).is_some_and(swaps_sides) { (height, width) } else { (width, height) })
}

/// The stored width, height and format from the header only, checked: not empty, within the
/// size limit. No limit applies to reading the header (the decoder's own would refuse a huge
/// size with a bare "Memory limit exceeded"); ours says it plainly.
fn checked_header(path: &Path, field: &str) -> Result<(u32, u32, Option<image::ImageFormat>)> {
    let mut header = open_reader(path, field)?;
    header.no_limits();
    let format = header.format();
    let (width, height) = header.into_dimensions().map_err(|e| decode_error(path, field, e))?;
    if width == 0 || height == 0 {
        return Err(Error::input(path, field, format!("the image is empty ({width} × {height} pixels)")));
    }
    if let Some(message) = image_size_error(u64::from(width), u64::from(height)) {
        return Err(Error::input(path, field, message));
    }
    Ok((width, height, format))
}

/// A reader of the image file, its format guessed from the content (whatever the extension
/// says: a phone's HEIC renamed to .jpg), refused when it is not one umbra reads.
fn open_reader(path: &Path, field: &str) -> Result<ImageReader<std::io::BufReader<std::fs::File>>> {
    let reader = ImageReader::open(path)
        .map_err(|e| read_error(path, field, e))?
        .with_guessed_format()
        .map_err(|e| read_error(path, field, e))?;
    if let Some(message) = heif_message(path) {
        return Err(Error::input(path, field, message));
    }
    if reader.format().is_none() {
        return Err(Error::input(path, field, "not an image in a supported format (PNG or JPEG)"));
    }
    Ok(reader)
}

fn read_error(path: &Path, field: &str, source: std::io::Error) -> Error {
    Error::input(path, field, format!("cannot read: {source}"))
}

fn decode_error(path: &Path, field: &str, e: ImageError) -> Error {
    match e {
        ImageError::IoError(source) if source.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::input(path, field, "truncated image file (unexpected end of file)")
        }
        ImageError::IoError(source) => read_error(path, field, source),
        other => Error::input(path, field, format!("cannot decode the image: {other}")),
    }
}

/// The EXIF orientation of an image file, if it has one that turns or flips it.
pub fn stored_orientation(path: &Path) -> Option<image::metadata::Orientation> {
    let reader = ImageReader::open(path).ok()?.with_guessed_format().ok()?;
    let mut decoder = reader.into_decoder().ok()?;
    let o = image::ImageDecoder::orientation(&mut decoder).ok()?;
    (o != image::metadata::Orientation::NoTransforms).then_some(o)
}

/// Whether an orientation swaps width and height (a quarter turn).
pub fn swaps_sides(o: image::metadata::Orientation) -> bool {
    use image::metadata::Orientation::*;
    matches!(o, Rotate90 | Rotate270 | Rotate90FlipH | Rotate270FlipH)
}

/// A sentence for a size mismatch: when `frame` is stored turned (EXIF) and `w` × `h` is the
/// upright `width` × `height` with its sides swapped, the image was made from the frame's
/// stored pixels, before its orientation was applied. Empty otherwise.
pub fn unrotated_hint(frame: Option<&Path>, w: u32, h: u32, width: u32, height: u32) -> String {
    let turned = frame.and_then(stored_orientation).is_some_and(swaps_sides);
    if turned && (w, h) == (height, width) {
        format!(
            " ({w} × {h} is the frame before its EXIF orientation is applied: umbra shows {} upright, \
             {width} × {height}; turn this image the same way)",
            frame.map(|f| f.display().to_string()).unwrap_or_default()
        )
    } else {
        String::new()
    }
}

/// The refusal for a HEIC/HEIF file (an ISO-BMFF `ftyp` box with a HEIF brand), `None` for
/// anything else.
fn heif_message(path: &Path) -> Option<String> {
    use std::io::Read;
    let mut head = [0u8; 12];
    std::fs::File::open(path).ok()?.read_exact(&mut head).ok()?;
    let brand = &head[8..12];
    let heif = &head[4..8] == b"ftyp"
        && [b"heic", b"heix", b"hevc", b"hevx", b"heim", b"heis", b"mif1", b"msf1", b"avif"]
            .iter()
            .any(|b| brand == *b);
    heif.then(|| {
        "a HEIC/HEIF photo, which umbra cannot read: convert it to JPEG first, keeping its EXIF, e.g. \
         `heif-convert photo.heic photo.jpg` (Debian/Ubuntu package libheif-examples) or `magick photo.heic \
         photo.jpg`; on an iPhone, Settings → Camera → Formats → Most Compatible takes JPEGs"
            .to_string()
    })
}

/// The focal length in 35 mm film equivalent (EXIF FocalLengthIn35mmFilm, millimetres) of an
/// image file, if its EXIF gives one.
pub fn exif_focal_35mm(path: &Path) -> Option<f64> {
    let file = std::fs::File::open(path).ok()?;
    let exif = exif::Reader::new().read_from_container(&mut std::io::BufReader::new(file)).ok()?;
    let field = exif.get_field(exif::Tag::FocalLengthIn35mmFilm, exif::In::PRIMARY)?;
    let mm = f64::from(field.value.get_uint(0)?);
    (mm > 0.0).then_some(mm)
}

/// Focal length in pixels for an image of `width` × `height` from its 35 mm equivalent: the
/// equivalence is by the diagonal (CIPA DC-008, as EXIF defines FocalLengthIn35mmFilm), so
/// f_px = f35 × diagonal_px / 43.27 mm, the diagonal of the 36 × 24 mm frame.
pub fn focal_px_from_35mm(f35_mm: f64, width: u32, height: u32) -> f64 {
    let diagonal_px = f64::from(width).hypot(f64::from(height));
    f35_mm * diagonal_px / 36f64.hypot(24.0)
}

/// True when a JPEG has no EOI marker (FF D9) after its last start-of-scan (FF DA). Inside
/// entropy-coded data FF is always followed by 00 or a restart marker, so an FF D9 there is the
/// end of the image; an embedded thumbnail's own scan and EOI come before the main image's.
fn jpeg_is_truncated(bytes: &[u8]) -> bool {
    let last_scan = bytes.windows(2).rposition(|w| w == [0xff, 0xda]);
    match last_scan {
        None => true,
        Some(at) => !bytes[at..].windows(2).any(|w| w == [0xff, 0xd9]),
    }
}

/// How a frame's pixel values relate to light (`[camera] transfer`): sRGB-encoded, as cameras and
/// most image files write them, or linear.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transfer {
    #[default]
    Srgb,
    Linear,
}

impl Transfer {
    /// The light a stored value in [0, 1] stands for, in [0, 1].
    pub fn to_linear(self, v: f32) -> f32 {
        match self {
            Transfer::Linear => v,
            // IEC 61966-2-1.
            Transfer::Srgb if v <= 0.04045 => v / 12.92,
            Transfer::Srgb => ((v + 0.055) / 1.055).powf(2.4),
        }
    }
}

/// The sRGB encoding (IEC 61966-2-1) of a linear value, clipped to [0, 1]: the inverse of
/// [`Transfer::to_linear`] for `Srgb`.
pub fn srgb_encode(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// A frame in linear light: RGB per pixel, row-major, in [0, 1].
#[derive(Debug, Clone)]
pub struct LinearImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
}

impl LinearImage {
    /// Decodes an image's values with `transfer` (8- and 16-bit alike: the image crate scales both
    /// to [0, 1] first; alpha is ignored).
    pub fn from_image(image: &DynamicImage, transfer: Transfer) -> LinearImage {
        // 8-bit images take a table: 256 values instead of a power per pixel and channel.
        if image.color().bytes_per_pixel() / image.color().channel_count() == 1 {
            return LinearImage::from_rgb(&image.to_rgb8(), transfer);
        }
        let rgb = image.to_rgb32f();
        let pixels = rgb.pixels().map(|p| p.0.map(|v| transfer.to_linear(v))).collect();
        LinearImage { width: rgb.width(), height: rgb.height(), pixels }
    }

    /// An 8-bit RGB image (a video's frame) decoded with `transfer`, through a table of the 256
    /// values.
    pub fn from_rgb(image: &image::RgbImage, transfer: Transfer) -> LinearImage {
        let table: Vec<f32> = (0..256).map(|i| transfer.to_linear(i as f32 / 255.0)).collect();
        let pixels = image.pixels().map(|p| p.0.map(|v| table[v as usize])).collect();
        LinearImage { width: image.width(), height: image.height(), pixels }
    }

    /// Reads an image file (see [`read_image`]) and decodes it with `transfer`.
    pub fn read(path: &Path, field: &str, transfer: Transfer) -> Result<LinearImage> {
        Ok(LinearImage::from_image(&read_image(path, field)?, transfer))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_decoding_matches_the_standard_and_bit_depths_agree() {
        assert!((Transfer::Srgb.to_linear(0.5) - 0.214_041).abs() < 1e-5);
        assert_eq!(Transfer::Linear.to_linear(0.5), 0.5);
        let eight = DynamicImage::ImageRgb8(image::RgbImage::from_pixel(2, 1, image::Rgb([128, 64, 255])));
        let sixteen =
            DynamicImage::ImageRgb16(image::ImageBuffer::from_pixel(2, 1, image::Rgb([128 * 257u16, 64 * 257, 65535])));
        let (a, b) =
            (LinearImage::from_image(&eight, Transfer::Srgb), LinearImage::from_image(&sixteen, Transfer::Srgb));
        for (x, y) in a.pixels[0].iter().zip(b.pixels[0]) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
        assert!((a.pixels[0][2] - 1.0).abs() < 1e-6);
    }
}
