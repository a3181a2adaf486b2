//! The printed layout of an AprilTag: which cells of its black-bordered square are white.
//!
//! The code tables are kornia-apriltag's (`TagFamily`: `code_data`, `bit_x`, `bit_y`,
//! `width_at_border`, `total_width`, `nbits`, `reversed_border`), read the way its decoder
//! reads them (`decoder.rs`, `decode_quad`): the black-bordered square is `width_at_border`
//! cells wide (8 for tag36h11), the white ring outside it makes `total_width`; bit `i` of the
//! code, most significant first, is the cell at column `bit_x[i]`, row `bit_y[i]` of that square
//! (0 = its top-left black border cell), and a 1 is white. This is AprilTag's own
//! `apriltag_to_image` layout, so the layout is the official tag image (AprilRobotics'
//! published PNGs) as printed: row 0 at the top. The marker frame has x toward the image's
//! right and y toward its top (`docs/conventions.md`).

use super::detect::{families, family_by_name, family_table};

/// One tag of a black-bordered family.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TagLayout {
    /// The family's name (AprilTag's: "tag36h11").
    pub family: String,
    pub id: u32,
    /// The code word (`code_data[id]`), `nbits` bits.
    pub code: u64,
    /// Cells per side of the black-bordered square (`width_at_border`).
    pub width: usize,
    /// Row-major, `width × width`, row 0 at the top of the printed tag; `true` = white.
    pub white: Vec<bool>,
}

impl TagLayout {
    /// The tag `id` of `family` (a name [`family_by_name`] knows). Families whose layout is
    /// not a black square on white (reversed borders, circles) are refused: umbra neither draws
    /// nor refines them.
    pub fn new(family: &str, id: u32) -> Result<TagLayout, String> {
        let info = family_by_name(family).ok_or_else(|| {
            let known: Vec<&str> = families().iter().map(|f| f.name).collect();
            format!("unknown marker family {family:?} (known: {})", known.join(", "))
        })?;
        let table = family_table(&info.kind).map_err(|e| format!("cannot build {}: {e}", info.name))?;
        let count = table.code_data.len();
        let code = *table
            .code_data
            .get(id as usize)
            .ok_or_else(|| format!("{} has ids 0..{}, not {id}", info.name, count.saturating_sub(1)))?
            as u64;
        if table.reversed_border {
            return Err(format!("{} has no black border on white (its border is reversed)", info.name));
        }
        let width = table.width_at_border;
        let mut white = vec![false; width * width];
        for i in 0..table.nbits {
            let (x, y) = (table.bit_x[i], table.bit_y[i]);
            if x < 0 || y < 0 || x as usize >= width || y as usize >= width {
                return Err(format!("{}: bit {i} lies outside the black border", info.name));
            }
            white[y as usize * width + x as usize] = (code >> (table.nbits - 1 - i)) & 1 == 1;
        }
        Ok(TagLayout { family: info.name.to_string(), id, code, width, white })
    }

    /// Whether cell (`column`, `row`) of the black-bordered square is white.
    pub fn is_white(&self, column: usize, row: usize) -> bool {
        column < self.width && row < self.width && self.white[row * self.width + column]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The layouts decode: a frame of the tag drawn from its layout is found by the detector
    /// with the same id, for each black-bordered family.
    #[test]
    fn drawn_layouts_decode_to_their_ids() {
        for (family, id) in [("tag36h11", 0), ("tag36h11", 586), ("tag25h9", 7), ("tag36h10", 100), ("tag16h5", 3)] {
            let tag = TagLayout::new(family, id).expect("layout");
            let cell = 12u32;
            let margin = 3 * cell;
            let side = tag.width as u32 * cell + 2 * margin;
            let img = image::GrayImage::from_fn(side, side, |x, y| {
                let inside = |v: u32| v >= margin && v < side - margin;
                let white = !(inside(x) && inside(y))
                    || tag.is_white(((x - margin) / cell) as usize, ((y - margin) / cell) as usize);
                image::Luma([if white { 230 } else { 20 }])
            });
            let linear = crate::pose::refine::GrayF::from_luma(&img);
            let found = crate::pose::detect::detect(&img, &linear, &[family]).expect("detector");
            assert!(
                found.iter().any(|m| m.id == id),
                "{family} {id}: found {:?}",
                found.iter().map(|m| m.id).collect::<Vec<_>>()
            );
        }
        assert!(TagLayout::new("tag36h11", 587).unwrap_err().contains("0..586"));
        assert!(TagLayout::new("tagStandard41h12", 0).is_err());
        assert!(TagLayout::new("aruco", 0).unwrap_err().contains("unknown"));
    }
}
