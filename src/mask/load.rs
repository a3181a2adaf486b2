//! Reading a mask image from disk as 8-bit gray.

use std::path::Path;

use image::{GrayImage, ImageError, ImageReader};

use crate::error::{Error, Result};

/// Load a mask image as 8-bit gray.
///
/// Accepts whatever the enabled decoders (PNG, JPEG) produce: 8/16-bit gray, gray + alpha, RGB,
/// RGBA. Color is converted to luma with the sRGB (Rec. 709) weights and 16-bit samples are scaled
/// to 8 bits with rounding (both are the `image` crate's own conversions, so a tool that writes a
/// mask with `image` reads back what it wrote). Alpha is ignored: shadow estimators write the
/// confidence into the color channels, and a transparent-but-white pixel is still a white pixel.
///
/// The format is guessed from the file's content, not its extension, so a PNG saved as `.jpg`
/// still loads. `field` is the scene field the path came from (e.g. `inputs.mask` or
/// `inputs.masks.rotated`); errors name the file path and that field.
pub fn load_gray(path: &Path, field: &str) -> Result<GrayImage> {
    // Named by field too: a missing mask is a scene error as much as an I/O one.
    let read_err = |source: std::io::Error| Error::input(path, field, format!("cannot read: {source}"));
    let reader = ImageReader::open(path).map_err(read_err)?.with_guessed_format().map_err(read_err)?;
    if reader.format().is_none() {
        return Err(Error::input(path, field, "not an image in a supported format (PNG or JPEG)"));
    }
    let image = reader.decode().map_err(|e| match e {
        ImageError::IoError(source) => read_err(source),
        other => Error::input(path, field, format!("cannot decode the mask image: {other}")),
    })?;
    if image.width() == 0 || image.height() == 0 {
        return Err(Error::input(path, field, "the mask image is empty (0 pixels)"));
    }
    Ok(image.into_luma8())
}
