//! Drawing an AprilTag tag36h11 marker on the ground of synthetic frames, so the marker work can
//! detect it in them.
//!
//! The code tables are kornia-apriltag's (`TagFamily::tag36_h11()`: `code_data`, `bit_x`,
//! `bit_y`, `width_at_border`, `total_width`, `nbits`, `reversed_border`), read the way its
//! decoder reads them (`decoder.rs`, `decode_quad`): the black-bordered square is
//! `width_at_border` = 8 cells wide, the white ring outside it makes `total_width` = 10; bit `i`
//! of the code, most significant first, is the cell at column `bit_x[i]`, row `bit_y[i]` of the
//! 8 × 8 square (0 = its top-left black border cell), and a 1 is white. This is also AprilTag's
//! own `apriltag_to_image` layout, so the drawn tag is the tag as printed.
//!
//! In the marker frame (docs/conventions.md) the black square spans [−size/2, size/2]² and the tag is
//! drawn as printed on paper lying on the plane and seen from above with +x to the right and
//! +y up: column 0 is at x = −size/2, row 0 at y = +size/2. The paper is white and
//! [`PAPER_MARGIN_CELLS`] cells wider than the black square on each side.

use glam::{DVec2, DVec3};

use crate::{Error, Result};

/// White paper around the black square, in cells, each side. The family needs one (its
/// `total_width` ring); two keep the black border apart from a dark textured ground.
pub const PAPER_MARGIN_CELLS: f64 = 2.0;

/// Colors of the printed marker (linear RGB).
pub const TAG_BLACK: [f64; 3] = [0.04, 0.04, 0.04];
pub const TAG_WHITE: [f64; 3] = [0.93, 0.93, 0.93];

/// The family's name in scene files.
pub const FAMILY: &str = "tag36h11";

/// Ids of tag36h11: 0..587 (`code_data.len()`).
pub const TAG36H11_IDS: u32 = 587;

/// A tag36h11 tag: which of the 8 × 8 cells of the black-bordered square are white.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TagPattern {
    pub id: u32,
    /// The code word (`code_data[id]`), `nbits` bits.
    pub code: u64,
    /// Cells per side of the black-bordered square (`width_at_border`, 8).
    pub width: usize,
    /// Row-major, `width × width`, row 0 at the top of the printed tag; `true` = white.
    pub white: Vec<bool>,
}

impl TagPattern {
    /// The tag36h11 tag `id` (0..587).
    pub fn tag36h11(id: u32) -> Result<TagPattern> {
        let layout = crate::pose::tags::TagLayout::new(FAMILY, id)
            .map_err(|message| Error::input("command line", "marker id", message))?;
        Ok(TagPattern { id, code: layout.code, width: layout.width, white: layout.white })
    }

    /// Whether cell (`column`, `row`) of the black-bordered square is white.
    pub fn is_white(&self, column: usize, row: usize) -> bool {
        column < self.width && row < self.width && self.white[row * self.width + column]
    }

    /// The center of cell (`column`, `row`) on the plane for a marker of side `size`.
    pub fn cell_center(&self, size: f64, column: usize, row: usize) -> DVec2 {
        let cell = size / self.width as f64;
        DVec2::new(-size / 2.0 + (column as f64 + 0.5) * cell, size / 2.0 - (row as f64 + 0.5) * cell)
    }

    /// The marker's color at plane point `q` for a marker of side `size`: the tag, its white
    /// paper, or `None` outside the paper.
    pub fn color_at(&self, q: DVec2, size: f64) -> Option<[f64; 3]> {
        let cell = size / self.width as f64;
        let half = size / 2.0;
        let paper = half + PAPER_MARGIN_CELLS * cell;
        if q.x.abs() > paper || q.y.abs() > paper {
            return None;
        }
        if q.x.abs() >= half || q.y.abs() >= half {
            return Some(TAG_WHITE);
        }
        let index = |v: f64| ((v / cell).floor() as i64).clamp(0, self.width as i64 - 1) as usize;
        let (column, row) = (index(q.x + half), index(half - q.y));
        Some(if self.is_white(column, row) { TAG_WHITE } else { TAG_BLACK })
    }
}

/// The outer corners of the black square in the marker frame: (−, −), (+, −), (+, +), (−, +),
/// i.e. the bottom-left, bottom-right, top-right and top-left corners of the printed tag.
pub fn corners(size: f64) -> [DVec3; 4] {
    let h = size / 2.0;
    [DVec3::new(-h, -h, 0.0), DVec3::new(h, -h, 0.0), DVec3::new(h, h, 0.0), DVec3::new(-h, h, 0.0)]
}

/// Half the side of the white paper the tag is printed on.
pub fn paper_half_side(size: f64) -> f64 {
    size / 2.0 + PAPER_MARGIN_CELLS * size / 8.0
}
