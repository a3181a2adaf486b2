//! A printable marker (`umbra marker FAMILY:ID --size 10cm --out tag.svg|tag.png`): the tag's
//! black square at its exact size, a white quiet zone around it, and below that a scale bar to
//! check the print with a ruler.
//!
//! Layout, in millimetres: the black square of side S (`width` cells of S / width), a quiet
//! zone of [`QUIET_CELLS`] cells on every side (AprilTag needs one cell of white; two keep a
//! dark table from touching the border), then the scale bar and, in the SVG, a caption with the
//! lines a scene file needs. The tag is drawn as the official image: row 0 at the top, so the
//! marker frame's x points to the sheet's right and y to its top.

use crate::pose::tags::TagLayout;

/// White cells around the black square, each side.
pub const QUIET_CELLS: f64 = 2.0;

/// Height of the strip below the quiet zone holding the scale bar and caption, mm.
const STRIP_MM: f64 = 16.0;

/// A marker sheet: the tag and its printed size.
pub struct MarkerSheet {
    pub tag: TagLayout,
    /// Side of the black square, millimetres.
    pub side_mm: f64,
}

impl MarkerSheet {
    fn cell_mm(&self) -> f64 {
        self.side_mm / self.tag.width as f64
    }
    fn quiet_mm(&self) -> f64 {
        QUIET_CELLS * self.cell_mm()
    }
    /// The sheet's width and height, mm.
    pub fn extent_mm(&self) -> (f64, f64) {
        let w = self.side_mm + 2.0 * self.quiet_mm();
        (w, w + STRIP_MM)
    }
    /// The scale bar's length, mm: the longest round length that fits under the tag.
    pub fn bar_mm(&self) -> f64 {
        let width = self.extent_mm().0 - 4.0;
        [200.0, 100.0, 50.0, 20.0, 10.0, 5.0, 2.0, 1.0].into_iter().find(|l| *l <= width).unwrap_or(1.0)
    }
    /// The bar's ticks: every 10 mm (every 1 mm for bars under 20 mm).
    fn tick_mm(&self) -> f64 {
        if self.bar_mm() >= 20.0 {
            10.0
        } else {
            1.0
        }
    }
    /// The bar's top-left corner and height, mm.
    fn bar_box(&self) -> (f64, f64, f64) {
        let (w, _) = self.extent_mm();
        let y = w + 3.0;
        ((w - self.bar_mm()) / 2.0, y, 2.0)
    }

    /// Whether the point (x, y) mm from the sheet's top-left is black.
    pub fn is_black(&self, x: f64, y: f64) -> bool {
        let q = self.quiet_mm();
        let (u, v) = (x - q, y - q);
        if u >= 0.0 && v >= 0.0 && u < self.side_mm && v < self.side_mm {
            let cell = self.cell_mm();
            let (column, row) = ((u / cell) as usize, (v / cell) as usize);
            return !self.tag.is_white(column.min(self.tag.width - 1), row.min(self.tag.width - 1));
        }
        let (bx, by, bh) = self.bar_box();
        let bar = self.bar_mm();
        if x >= bx && x <= bx + bar {
            // The bar itself, and ticks of 1.5 mm below it (0.3 mm wide).
            if y >= by && y < by + bh {
                return true;
            }
            let t = self.tick_mm();
            let along = x - bx;
            let near_tick = (along / t - (along / t).round()).abs() * t < 0.15;
            if near_tick && y >= by + bh && y < by + bh + 1.5 {
                return true;
            }
        }
        false
    }

    /// The caption: what the sheet is and the scene lines for it.
    pub fn caption(&self) -> [String; 2] {
        [
            format!(
                "{} id {} · black square {} mm · bar {} mm: print at 100 %, then measure",
                self.tag.family,
                self.tag.id,
                trim(self.side_mm),
                trim(self.bar_mm())
            ),
            format!(
                "[marker] family = \"{}\", id = {}, size = {} (metres)",
                self.tag.family,
                self.tag.id,
                trim(self.side_mm / 1000.0)
            ),
        ]
    }

    /// The sheet as SVG, in millimetres.
    pub fn svg(&self) -> String {
        let (w, h) = self.extent_mm();
        let mut out = format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" \
             width=\"{w}mm\" height=\"{h}mm\" viewBox=\"0 0 {w} {h}\" shape-rendering=\"crispEdges\">\n\
             <rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" fill=\"#ffffff\"/>\n"
        );
        let (q, cell, n) = (self.quiet_mm(), self.cell_mm(), self.tag.width);
        for row in 0..n {
            // Runs of black cells in the row, one rectangle each.
            let mut column = 0;
            while column < n {
                if self.tag.is_white(column, row) {
                    column += 1;
                    continue;
                }
                let start = column;
                while column < n && !self.tag.is_white(column, row) {
                    column += 1;
                }
                out += &format!(
                    "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{cell}\" fill=\"#000000\"/>\n",
                    q + start as f64 * cell,
                    q + row as f64 * cell,
                    (column - start) as f64 * cell
                );
            }
        }
        let (bx, by, bh) = self.bar_box();
        let bar = self.bar_mm();
        out += &format!("<rect x=\"{bx}\" y=\"{by}\" width=\"{bar}\" height=\"{bh}\" fill=\"#000000\"/>\n");
        let ticks = (bar / self.tick_mm()).round() as usize;
        for i in 0..=ticks {
            let x = (bx + i as f64 * self.tick_mm() - 0.15).clamp(bx, bx + bar - 0.3);
            out += &format!("<rect x=\"{x}\" y=\"{}\" width=\"0.3\" height=\"1.5\" fill=\"#000000\"/>\n", by + bh);
        }
        for (i, line) in self.caption().iter().enumerate() {
            out += &format!(
                "<text x=\"{}\" y=\"{}\" font-family=\"sans-serif\" font-size=\"2.6\" text-anchor=\"middle\">{}</text>\n",
                w / 2.0,
                by + bh + 5.0 + 3.4 * i as f64,
                escape(line)
            );
        }
        out + "</svg>\n"
    }

    /// The sheet as a grayscale PNG at `dpi`, with its resolution in the file (pHYs), so a
    /// printer's "actual size" prints it at `side_mm`. Each pixel takes the colour at its centre.
    pub fn png(&self, dpi: f64) -> Result<Vec<u8>, String> {
        let per_mm = dpi / 25.4;
        let (w, h) = self.extent_mm();
        let (pw, ph) = ((w * per_mm).round() as u32, (h * per_mm).round() as u32);
        if u64::from(pw) * u64::from(ph) > 400_000_000 {
            return Err(format!("{pw} × {ph} pixels at {dpi} dpi is too large: lower --dpi"));
        }
        let mut pixels = vec![255u8; pw as usize * ph as usize];
        for y in 0..ph {
            for x in 0..pw {
                let (mx, my) = ((f64::from(x) + 0.5) / per_mm, (f64::from(y) + 0.5) / per_mm);
                if self.is_black(mx, my) {
                    pixels[(y * pw + x) as usize] = 0;
                }
            }
        }
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, pw, ph);
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(png::BitDepth::Eight);
        let per_metre = (per_mm * 1000.0).round() as u32;
        encoder.set_pixel_dims(Some(png::PixelDimensions { xppu: per_metre, yppu: per_metre, unit: png::Unit::Meter }));
        let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(&pixels).map_err(|e| e.to_string())?;
        writer.finish().map_err(|e| e.to_string())?;
        Ok(bytes)
    }
}

/// A length as written: no trailing zeros.
fn trim(v: f64) -> String {
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A length with its unit ("10cm", "100 mm", "0.1m", "4in") in millimetres, between the 5 mm
/// and 2 m a printed marker can have.
pub fn parse_length_mm(text: &str) -> Result<f64, String> {
    let mm = crate::base::units::parse_length_m(text)? * 1000.0;
    if !(mm >= 5.0 && mm <= 2000.0) {
        return Err(format!("{text:?}: the black square must be between 5 mm and 2 m"));
    }
    Ok(mm)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sheet() -> MarkerSheet {
        MarkerSheet { tag: TagLayout::new("tag36h11", 0).unwrap(), side_mm: 100.0 }
    }

    #[test]
    fn lengths_parse_with_units() {
        assert_eq!(parse_length_mm("10cm").unwrap(), 100.0);
        assert_eq!(parse_length_mm(" 80 mm").unwrap(), 80.0);
        assert_eq!(parse_length_mm("0.1m").unwrap(), 100.0);
        assert!((parse_length_mm("4in").unwrap() - 101.6).abs() < 1e-9);
        assert!(parse_length_mm("10").unwrap_err().contains("no unit"));
        assert!(parse_length_mm("10ft").unwrap_err().contains("unknown unit"));
        assert!(parse_length_mm("1mm").is_err());
    }

    /// The PNG at 300 dpi: its black square spans 100 mm (1181 px) to a pixel, the quiet zone
    /// is white, the file says 300 dpi, and the tag detects with its id.
    #[test]
    fn png_has_the_exact_size_and_decodes() {
        let s = sheet();
        let bytes = s.png(300.0).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
        let reader = decoder.read_info().unwrap();
        let dims = reader.info().pixel_dims.expect("pHYs");
        assert_eq!((dims.xppu, dims.unit), ((300.0 / 0.0254f64).round() as u32, png::Unit::Meter));
        let img = image::load_from_memory(&bytes).unwrap().to_luma8();
        let row = img.height() / 2;
        let black: Vec<u32> = (0..img.width()).filter(|x| img.get_pixel(*x, row).0[0] == 0).collect();
        let span = black.last().unwrap() - black.first().unwrap() + 1;
        let expected = 100.0 * 300.0 / 25.4;
        assert!((f64::from(span) - expected).abs() <= 1.0, "black square {span} px, expected {expected:.1}");
        let quiet = (s.quiet_mm() * 300.0 / 25.4) as u32;
        assert!((0..quiet - 1).all(|x| img.get_pixel(x, row).0[0] == 255));
        let small =
            image::imageops::resize(&img, img.width() / 4, img.height() / 4, image::imageops::FilterType::Triangle);
        let linear = crate::pose::refine::GrayF::from_luma(&small);
        let found = crate::pose::detect::detect(&small, &linear, &["tag36h11"]).unwrap();
        assert_eq!(found.iter().map(|m| m.id).collect::<Vec<_>>(), vec![0]);
    }

    /// The SVG is in millimetres, draws every black cell of the layout and names the scene lines.
    #[test]
    fn svg_draws_the_layout_in_millimetres() {
        let s = sheet();
        let svg = s.svg();
        let (w, h) = s.extent_mm();
        assert!(svg.contains(&format!("width=\"{w}mm\" height=\"{h}mm\"")));
        // Every black cell is covered by exactly one rectangle of the tag.
        let cell = s.cell_mm();
        let q = s.quiet_mm();
        let rects: Vec<(f64, f64, f64)> = svg
            .lines()
            .filter(|l| l.starts_with("<rect") && l.contains(&format!("height=\"{cell}\"")))
            .map(|l| {
                let attr = |name: &str| -> f64 {
                    let at = l.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
                    l[at..].split('"').next().unwrap().parse().unwrap()
                };
                (attr("x"), attr("y"), attr("width"))
            })
            .collect();
        for row in 0..s.tag.width {
            for column in 0..s.tag.width {
                let (x, y) = (q + (column as f64 + 0.5) * cell, q + (row as f64 + 0.5) * cell);
                let covered = rects
                    .iter()
                    .filter(|(rx, ry, rw)| x > *rx && x < rx + rw && (y - ry - cell / 2.0).abs() < 1e-9)
                    .count();
                assert_eq!(covered, usize::from(!s.tag.is_white(column, row)), "cell {column}, {row}");
            }
        }
        assert!(svg.contains("size = 0.1"), "{svg}");
        assert_eq!(s.bar_mm(), 100.0);
    }
}
