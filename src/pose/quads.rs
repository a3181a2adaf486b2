//! Quad candidates: the dark squares with a light surround (or the reverse) in a gray frame,
//! found by kornia-apriltag's stages (AprilTag 3's adaptive threshold, connected components,
//! gradient clusters and quad fit). Both marker detectors start here: AprilTags are decoded
//! from these quads by [`super::decode`], ARToolKit patterns matched by [`super::pattern`].

use glam::DVec2;
use kornia_apriltag::decoder::decode_tags;
use kornia_apriltag::segmentation::{find_connected_components, find_gradient_clusters_cached};
use kornia_apriltag::threshold::{adaptive_threshold_with_split, TileMinMax};
use kornia_apriltag::union_find::UnionFind;
use kornia_apriltag::utils::Pixel;
use kornia_apriltag::DecodeTagsConfig;
use kornia_image::{Image, ImageSize};

/// One quad: four corners clockwise in the image (y down), the first one the corner the quad
/// fit put first; `reversed` when it is light inside and dark outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadCandidate {
    pub corners: [DVec2; 4],
    pub reversed: bool,
}

/// The quads of `gray` thresholded at `split` of each tile's range (AprilTag's own threshold
/// is the middle, 0.5), with the quad-fit settings of `config` (which borders it looks for,
/// the smallest tag). kornia's corners are already in umbra's pixel convention (its gradient
/// positions carry the + 0.5 of pixel centers).
///
/// With `snap_edges`, each quad's edges are then moved onto the strongest gradient across them
/// (AprilTag's `refine_edges`, run by kornia's `decode_tags` with no family to decode); the C
/// library does this by default, its own test photos' list is made without it.
pub fn quad_candidates(
    gray: &Image<u8, 1>,
    config: &DecodeTagsConfig,
    split: f32,
    snap_edges: bool,
) -> Result<Vec<QuadCandidate>, String> {
    let size = gray.size();
    let mut bin = Image::<Pixel, 1>::from_size_val(size, Pixel::Skip).map_err(|e| e.to_string())?;
    let mut tiles = TileMinMax::new(size, 4);
    adaptive_threshold_with_split(gray, &mut bin, &mut tiles, config.min_white_black_difference, split)
        .map_err(|e| e.to_string())?;
    let mut sets = UnionFind::new(size.width * size.height);
    find_connected_components(&bin, &mut sets).map_err(|e| e.to_string())?;
    let clusters = find_gradient_clusters_cached(&bin, &mut sets);
    let mut quads = kornia_apriltag::quad::fit_quads(&bin, &clusters, config);
    if snap_edges {
        // No family: `decode_tags` only refines each quad's edges (and its homography).
        decode_tags(gray, &mut quads, &[], true, config.decode_sharpening, config.downscale_factor as f32 + 1.0);
    }
    Ok(quads
        .iter()
        .map(|q| QuadCandidate {
            corners: q.corners.map(|c| DVec2::new(f64::from(c.x), f64::from(c.y))),
            reversed: q.reversed_border,
        })
        .collect())
}

/// `gray` as kornia's image type.
pub fn kornia_image(gray: &image::GrayImage) -> Result<Image<u8, 1>, String> {
    let size = ImageSize { width: gray.width() as usize, height: gray.height() as usize };
    Image::<u8, 1>::new(size, gray.as_raw().clone()).map_err(|e| e.to_string())
}
