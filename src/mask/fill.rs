//! Filling a closed contour: the contour and everything it encloses.

use image::GrayImage;

/// A contour's filled region, computed inside the contour's bounding box only.
///
/// OpenCV's `drawContours(..., thickness = -1)`, which the thesis's pipeline uses, paints the
/// contour and every pixel it encloses, holes and islands inside holes included. We get the same
/// set without polygon rasterization: an outer border of an 8-connected region is a closed
/// 8-connected pixel path, and a 4-connected path cannot cross it without stepping on one of its
/// pixels (the (8, 4) digital Jordan property). So, in a copy of the bounding box padded by one
/// pixel, the contour pixels are walls, a 4-connected flood starts in the padding (which is
/// outside by construction), and every pixel the flood does not reach is filled. The work is
/// O(bounding-box area), so thousands of small noise contours on a large mask stay cheap.
pub struct FilledRegion {
    /// Bounding box of the contour in image pixels, inclusive.
    x0: u32,
    y0: u32,
    w: u32,
    /// Row-major over the bounding box: `true` = filled.
    inside: Vec<bool>,
}

impl FilledRegion {
    /// Fill the closed contour through `points` (image pixel coordinates, each inside the image).
    /// Returns `None` for an empty point list.
    pub fn new(points: &[(u32, u32)]) -> Option<Self> {
        let &(fx, fy) = points.first()?;
        let (mut x0, mut y0, mut x1, mut y1) = (fx, fy, fx, fy);
        for &(x, y) in points {
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
        let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
        // Padded grid: bbox pixel (x, y) is at (x - x0 + 1, y - y0 + 1).
        let (pw, ph) = (w as usize + 2, h as usize + 2);
        const OPEN: u8 = 0;
        const WALL: u8 = 1;
        const OUTSIDE: u8 = 2;
        let mut grid = vec![OPEN; pw * ph];
        for &(x, y) in points {
            grid[(y - y0 + 1) as usize * pw + (x - x0 + 1) as usize] = WALL;
        }
        // The padding ring is 4-connected and open, so one seed in a corner reaches all of it.
        let mut stack = vec![0usize];
        grid[0] = OUTSIDE;
        while let Some(i) = stack.pop() {
            let (cx, cy) = (i % pw, i / pw);
            let mut visit = |j: usize| {
                if grid[j] == OPEN {
                    grid[j] = OUTSIDE;
                    stack.push(j);
                }
            };
            if cx > 0 {
                visit(i - 1);
            }
            if cx + 1 < pw {
                visit(i + 1);
            }
            if cy > 0 {
                visit(i - pw);
            }
            if cy + 1 < ph {
                visit(i + pw);
            }
        }
        let mut inside = Vec::with_capacity(w as usize * h as usize);
        for row in grid.chunks_exact(pw).skip(1).take(h as usize) {
            inside.extend(row[1..pw - 1].iter().map(|&g| g != OUTSIDE));
        }
        Some(FilledRegion { x0, y0, w, inside })
    }

    /// The filled pixels, in row-major order, as image coordinates.
    pub fn pixels(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.inside.iter().enumerate().filter(|(_, &f)| f).map(move |(i, _)| {
            let i = i as u32;
            (self.x0 + i % self.w, self.y0 + i / self.w)
        })
    }

    /// (sum of `gray` over the filled pixels, number of filled pixels).
    pub fn intensity(&self, gray: &GrayImage) -> (u64, u64) {
        let mut sum = 0u64;
        let mut count = 0u64;
        let width = gray.width() as usize;
        let raw = gray.as_raw();
        for (row_index, row) in self.inside.chunks_exact(self.w as usize).enumerate() {
            let start = (self.y0 as usize + row_index) * width + self.x0 as usize;
            let values = &raw[start..start + self.w as usize];
            for (&filled, &v) in row.iter().zip(values) {
                if filled {
                    sum += v as u64;
                    count += 1;
                }
            }
        }
        (sum, count)
    }
}
