//! Reading a mask file as 8-bit gray.

use std::path::Path;

use image::GrayImage;

use crate::base::images::read_image;
use crate::error::Result;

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
/// `inputs.masks.rotated`); errors name the file path and that field. Images over
/// [`crate::base::images::MAX_IMAGE_PIXELS`] are refused before decoding.
pub fn load_gray(path: &Path, field: &str) -> Result<GrayImage> {
    Ok(read_image(path, field)?.into_luma8())
}
