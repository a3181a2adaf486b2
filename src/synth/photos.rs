//! Photo nuisances (`umbra synth --photos`): for each scene, more photos of the same view, each a
//! documented model of what a real pair of photos goes through, applied to the rendered linear
//! frames, and declared in the scene file as `[inputs.photos.NAME]` (`--mask photo:NAME`):
//!
//! - `exposure`: the photo with the object × g, g uniform in [`EXPOSURE_GAIN`], clipped at 1 as
//!   a camera clips (the reference is the scene's `frame.png`);
//! - `white-balance`: the photo's channels × gains uniform in [`WHITE_BALANCE_GAIN`], clipped;
//! - `noise`: shot and read noise in linear light, σ² = a·v + b² (a in [`NOISE_SHOT`], b in
//!   [`NOISE_READ`]), Gaussian, independent in both photos;
//! - `jpeg`: both photos sRGB-encoded and saved as JPEG at a quality uniform in
//!   [`JPEG_QUALITY`] (the variant says `transfer = "srgb"`);
//! - `shift`: the reference rendered with the camera's principal point moved by (dx, dy), each
//!   uniform in ±[`SHIFT_PX`] pixels: a tripod nudged between the shots (the photo's pixel x
//!   shows the reference's x + (dx, dy), the extraction's `shift`); both photos are rendered
//!   with [`SHIFT_GRID`]² samples a pixel, so the reference is the photo's image moved;
//! - `distractor`: another shadow, only in the photo with the object, cast by something outside
//!   the picture: a band along the shadow direction (a tall pole's shadow), else a disk (a
//!   blob), placed at least [`DISTRACTOR_GAP_PX`] pixels from the object and its shadow;
//! - `sun`: the photo rendered with a sun disk of [`SUN_DIAMETER_DEG`] (the truth is the
//!   disk's centre): a penumbra (the reference, without the object, is the same frame);
//! - `photo-like`: all of them at once (the sun and the distractor in the rendering, the shift
//!   in the reference, then exposure and white balance, noise, sRGB and JPEG), each drawn anew;
//! - `single`: the `sun` photo alone, no reference (the single route).
//!
//! Every parameter is drawn from the scene's generator forked by the variant's name (and the
//! nuisance's), so a set is reproducible and adding a variant changes no other file. Without
//! `--photos` nothing here runs and a set is what it always was.

use glam::{DVec2, DVec3};
use serde::Serialize;

use super::draw::Draw;
use super::options::MARKER_SIZE;
use crate::base::images::Transfer;
use crate::base::{write_atomic, SplitMix64};
use crate::render::{render_linear, FrameStyle, LinearFrame, SUN_SAMPLES};
use crate::scene::Scene;
use crate::shadow::CpuScorer;
use crate::{Error, Result};

/// The photo variants, as `--photos` names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PhotoKind {
    Exposure,
    WhiteBalance,
    Noise,
    Jpeg,
    Shift,
    Distractor,
    Sun,
    PhotoLike,
    Single,
}

impl PhotoKind {
    pub const ALL: [PhotoKind; 9] = [
        PhotoKind::Exposure,
        PhotoKind::WhiteBalance,
        PhotoKind::Noise,
        PhotoKind::Jpeg,
        PhotoKind::Shift,
        PhotoKind::Distractor,
        PhotoKind::Sun,
        PhotoKind::PhotoLike,
        PhotoKind::Single,
    ];

    /// The variant's name: `[inputs.photos.NAME]`, `--mask photo:NAME`.
    pub fn name(self) -> &'static str {
        match self {
            PhotoKind::Exposure => "exposure",
            PhotoKind::WhiteBalance => "white-balance",
            PhotoKind::Noise => "noise",
            PhotoKind::Jpeg => "jpeg",
            PhotoKind::Shift => "shift",
            PhotoKind::Distractor => "distractor",
            PhotoKind::Sun => "sun",
            PhotoKind::PhotoLike => "photo-like",
            PhotoKind::Single => "single",
        }
    }

    pub fn parse(name: &str) -> Option<PhotoKind> {
        PhotoKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The files the variant declares, relative to the scene's folder: the photo with the
    /// object, the reference (None: the photo alone), and the transfer when it is not the
    /// camera's (`linear` for synthetic scenes).
    pub fn files(self) -> (String, Option<String>, Option<Transfer>) {
        let own = |ext: &str| format!("photo_{}.{ext}", self.name());
        let own_frame = |ext: &str| format!("photo_{}_frame.{ext}", self.name());
        match self {
            // Only the photo changes: the reference is the scene's own frame.
            PhotoKind::Exposure | PhotoKind::WhiteBalance | PhotoKind::Distractor => {
                (own("png"), Some("frame.png".into()), None)
            }
            PhotoKind::Noise => (own("png"), Some(own_frame("png")), None),
            PhotoKind::Jpeg | PhotoKind::PhotoLike => (own("jpg"), Some(own_frame("jpg")), Some(Transfer::Srgb)),
            PhotoKind::Shift => (own("png"), Some(own_frame("png")), None),
            // The reference has no object, so no shadow to soften: the scene's own frame.
            PhotoKind::Sun => (SUN_PHOTO.into(), Some("frame.png".into()), None),
            PhotoKind::Single => (SUN_PHOTO.into(), None, None),
        }
    }
}

/// The photo under the sun disk, shared by `sun` and `single`.
const SUN_PHOTO: &str = "photo_sun.png";

/// Ranges of the drawn parameters (uniform).
pub const EXPOSURE_GAIN: (f64, f64) = (0.6, 1.6);
pub const WHITE_BALANCE_GAIN: (f64, f64) = (0.85, 1.15);
/// σ² = a·v + b² in linear light: a (shot) and b (read).
pub const NOISE_SHOT: (f64, f64) = (0.0005, 0.002);
pub const NOISE_READ: (f64, f64) = (0.002, 0.006);
/// JPEG quality, inclusive.
pub const JPEG_QUALITY: (u8, u8) = (70, 92);
/// Each axis of the principal point's move, ± pixels.
pub const SHIFT_PX: f64 = 0.7;
/// The sun disk's angular diameter, degrees (the real sun's is about 0.53°).
pub const SUN_DIAMETER_DEG: f64 = 0.5;
/// Samples a pixel, per side: the scene's frames' grid, and the denser one of the variants
/// with a shift (`render::render_linear`: a fraction-of-a-pixel move of a 2 × 2 rendering is not
/// the same image moved where the ground has detail finer than a pixel).
const GRID: u32 = 2;
/// (4 × 4 measured as 8 × 8 on textured grounds: the extraction's shift within 0.02 px of the
/// drawn one, where 2 × 2 is off by up to 0.09 px; docs/measurements.md.)
pub const SHIFT_GRID: u32 = 4;
/// The distractor's shadow keeps at least this many pixels from the object's image and shadow.
pub const DISTRACTOR_GAP_PX: usize = 8;
/// The distractor's shadow covers at least this share of the frame, and at most `MAX`.
const DISTRACTOR_MIN_SHARE: f64 = 0.004;
const DISTRACTOR_MAX_SHARE: f64 = 0.25;
/// Placements tried: bands, then disks.
const BAND_TRIES: usize = 40;
const DISK_TRIES: usize = 80;

/// Shot and read noise, σ² = shot·v + read² in linear light.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseModel {
    pub shot: f64,
    pub read: f64,
}

/// Where the distractor's shadow lies on the marker plane (scene units), and in the frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Distractor {
    /// A band of `width` around the line through `point` along `direction` (the shadow
    /// direction: a tall pole outside the picture).
    Band { point: [f64; 2], direction: [f64; 2], width: f64, pixels: usize, gap_px: usize },
    /// A disk (a blob of shadow).
    Disk { center: [f64; 2], radius: f64, pixels: usize, gap_px: usize },
    /// No place in the frame kept the gap: the photo has no distractor.
    None,
}

impl Distractor {
    /// Whether the plane point `q` lies in the distractor's shadow.
    fn covers(&self, q: DVec2) -> bool {
        match self {
            Distractor::Band { point, direction, width, .. } => {
                let d = DVec2::from_array(*direction);
                let off = q - DVec2::from_array(*point);
                (off.x * d.y - off.y * d.x).abs() <= width / 2.0
            }
            Distractor::Disk { center, radius, .. } => q.distance(DVec2::from_array(*center)) <= *radius,
            Distractor::None => false,
        }
    }
}

/// What one variant drew: a field per nuisance it has (absent: not in this variant).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Nuisances {
    /// Exposure gain g.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exposure: Option<f64>,
    /// White balance, R, G, B gains.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub white_balance: Option<[f64; 3]>,
    /// The share of the photo's pixels with a channel clipped at 1 by exposure and white balance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clipped_fraction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseModel>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jpeg_quality: Option<u8>,
    /// The reference's principal point move (dx, dy), pixels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shift_px: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distractor: Option<Distractor>,
    /// The sun disk's angular diameter, degrees, and the directions it was sampled with.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sun_diameter_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sun_samples: Option<usize>,
}

/// One photo variant of a scene, as set.json lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhotoRecord {
    pub name: String,
    pub frame_with_object: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transfer: Option<Transfer>,
    #[serde(flatten)]
    pub nuisances: Nuisances,
}

/// The scene's two rendered frames in linear light, and what rendering more of them takes.
pub(super) struct Rendered<'a> {
    pub(super) draw: &'a Draw,
    pub(super) scene: &'a Scene,
    pub(super) light: DVec3,
    /// Without and with the object, as `frame.png` and `frame_with_object.png` hold them.
    pub(super) frame: LinearFrame,
    pub(super) with_object: LinearFrame,
}

impl Rendered<'_> {
    /// Renders the view as the scene's frames are rendered, with a sun disk (its diameter,
    /// degrees), a distractor in the ground, a principal point moved by `shift` pixels and
    /// `grid` × `grid` samples a pixel.
    fn render(
        &self,
        with_object: bool,
        sun_diameter_deg: Option<f64>,
        distractor: Option<&Distractor>,
        shift: DVec2,
        grid: u32,
    ) -> LinearFrame {
        let draw = self.draw;
        let ground = |q: DVec2| {
            let c = draw.tag.color_at(q, MARKER_SIZE).unwrap_or_else(|| draw.ground.color(q));
            // The distractor is a shadow on the ground: the ground darkened as the object's shadow darkens it.
            match distractor {
                Some(d) if d.covers(q) => c.map(|v| v * draw.shadow_factor),
                _ => c,
            }
        };
        let scenery = super::scene::scenery(draw, &ground);
        let mut camera = self.scene.camera;
        camera.k.z_axis.x += shift.x;
        camera.k.z_axis.y += shift.y;
        let style = FrameStyle {
            with_object,
            marker_size: MARKER_SIZE,
            light: self.light,
            sun_radius_deg: sun_diameter_deg.map(|d| d / 2.0),
        };
        render_linear(&camera, &self.scene.mesh, style, &scenery, grid)
    }
}

/// Renders, models and writes the variants `kinds` of one scene into `dir`; returns their
/// records in the order asked.
pub(super) fn write_photos(
    dir: &std::path::Path,
    kinds: &[PhotoKind],
    r: &Rendered,
    root: &SplitMix64,
) -> Result<Vec<PhotoRecord>> {
    let mut records = Vec::new();
    let mut sun_written = false;
    for &kind in kinds {
        let (photo_file, frame_file, transfer) = kind.files();
        let mut rng = root.fork(&format!("photo {}", kind.name()));
        let mut n = Nuisances::default();
        match kind {
            PhotoKind::Exposure => {
                let g = rng.range(EXPOSURE_GAIN.0, EXPOSURE_GAIN.1);
                let (photo, clipped) = gains(&r.with_object, [g; 3]);
                write_png(&dir.join(&photo_file), &photo)?;
                (n.exposure, n.clipped_fraction) = (Some(g), Some(clipped));
            }
            PhotoKind::WhiteBalance => {
                let g = [0, 1, 2].map(|_| rng.range(WHITE_BALANCE_GAIN.0, WHITE_BALANCE_GAIN.1));
                let (photo, clipped) = gains(&r.with_object, g);
                write_png(&dir.join(&photo_file), &photo)?;
                (n.white_balance, n.clipped_fraction) = (Some(g), Some(clipped));
            }
            PhotoKind::Noise => {
                let model = draw_noise(&mut rng);
                let photo = noisy(&r.with_object, model, &mut rng.fork("photo"));
                let frame = noisy(&r.frame, model, &mut rng.fork("frame"));
                write_png(&dir.join(&photo_file), &photo)?;
                write_png(&dir.join(frame_file.as_deref().unwrap_or_default()), &frame)?;
                n.noise = Some(model);
            }
            PhotoKind::Jpeg => {
                let q = draw_quality(&mut rng);
                write_jpeg(&dir.join(&photo_file), &r.with_object, q)?;
                write_jpeg(&dir.join(frame_file.as_deref().unwrap_or_default()), &r.frame, q)?;
                n.jpeg_quality = Some(q);
            }
            PhotoKind::Shift => {
                let d = draw_shift(&mut rng);
                // Both photos with the dense grid, so the reference is the photo's view moved.
                let photo = r.render(true, None, None, DVec2::ZERO, SHIFT_GRID);
                let frame = r.render(false, None, None, d, SHIFT_GRID);
                write_png(&dir.join(&photo_file), &photo)?;
                write_png(&dir.join(frame_file.as_deref().unwrap_or_default()), &frame)?;
                n.shift_px = Some(d.to_array());
            }
            PhotoKind::Distractor => {
                let d = place_distractor(r, &mut rng);
                let photo = r.render(true, None, Some(&d), DVec2::ZERO, GRID);
                write_png(&dir.join(&photo_file), &photo)?;
                n.distractor = Some(d);
            }
            PhotoKind::Sun | PhotoKind::Single => {
                if !sun_written {
                    let photo = r.render(true, Some(SUN_DIAMETER_DEG), None, DVec2::ZERO, GRID);
                    write_png(&dir.join(SUN_PHOTO), &photo)?;
                    sun_written = true;
                }
                (n.sun_diameter_deg, n.sun_samples) = (Some(SUN_DIAMETER_DEG), Some(SUN_SAMPLES));
            }
            PhotoKind::PhotoLike => {
                // Each nuisance from its own generator, as in its own variant but drawn anew.
                let g = rng.fork("exposure").range(EXPOSURE_GAIN.0, EXPOSURE_GAIN.1);
                let mut wb_rng = rng.fork("white-balance");
                let wb = [0, 1, 2].map(|_| wb_rng.range(WHITE_BALANCE_GAIN.0, WHITE_BALANCE_GAIN.1));
                let mut noise_rng = rng.fork("noise");
                let model = draw_noise(&mut noise_rng);
                let q = draw_quality(&mut rng.fork("jpeg"));
                let d = draw_shift(&mut rng.fork("shift"));
                let distractor = place_distractor(r, &mut rng.fork("distractor"));
                let photo = r.render(true, Some(SUN_DIAMETER_DEG), Some(&distractor), DVec2::ZERO, SHIFT_GRID);
                let (photo, clipped) = gains(&photo, wb.map(|c| c * g));
                let photo = noisy(&photo, model, &mut noise_rng.fork("photo"));
                let frame = r.render(false, None, None, d, SHIFT_GRID);
                let frame = noisy(&frame, model, &mut noise_rng.fork("frame"));
                write_jpeg(&dir.join(&photo_file), &photo, q)?;
                write_jpeg(&dir.join(frame_file.as_deref().unwrap_or_default()), &frame, q)?;
                n = Nuisances {
                    exposure: Some(g),
                    white_balance: Some(wb),
                    clipped_fraction: Some(clipped),
                    noise: Some(model),
                    jpeg_quality: Some(q),
                    shift_px: Some(d.to_array()),
                    distractor: Some(distractor),
                    sun_diameter_deg: Some(SUN_DIAMETER_DEG),
                    sun_samples: Some(SUN_SAMPLES),
                };
            }
        }
        records.push(PhotoRecord {
            name: kind.name().to_string(),
            frame_with_object: photo_file,
            frame: frame_file,
            transfer,
            nuisances: n,
        });
    }
    Ok(records)
}

fn draw_noise(rng: &mut SplitMix64) -> NoiseModel {
    NoiseModel { shot: rng.range(NOISE_SHOT.0, NOISE_SHOT.1), read: rng.range(NOISE_READ.0, NOISE_READ.1) }
}

fn draw_quality(rng: &mut SplitMix64) -> u8 {
    JPEG_QUALITY.0 + rng.below(u64::from(JPEG_QUALITY.1 - JPEG_QUALITY.0) + 1) as u8
}

fn draw_shift(rng: &mut SplitMix64) -> DVec2 {
    DVec2::new(rng.range(-SHIFT_PX, SHIFT_PX), rng.range(-SHIFT_PX, SHIFT_PX))
}

/// The frame with its channels × `g`, clipped at 1 as a sensor clips, and the share of pixels
/// with a channel clipped.
fn gains(frame: &LinearFrame, g: [f64; 3]) -> (LinearFrame, f64) {
    let mut clipped = 0usize;
    let pixels: Vec<[f64; 3]> = frame
        .pixels
        .iter()
        .map(|p| {
            let q = [p[0] * g[0], p[1] * g[1], p[2] * g[2]];
            clipped += q.iter().any(|v| *v > 1.0) as usize;
            q.map(|v| v.min(1.0))
        })
        .collect();
    let share = clipped as f64 / pixels.len().max(1) as f64;
    (LinearFrame { pixels, ..*frame }, share)
}

/// The frame with shot and read noise, σ² = shot·v + read², clipped to [0, 1].
fn noisy(frame: &LinearFrame, model: NoiseModel, rng: &mut SplitMix64) -> LinearFrame {
    let mut gauss = Gaussian::default();
    let pixels = frame
        .pixels
        .iter()
        .map(|p| {
            p.map(|v| {
                let sigma = (model.shot * v.max(0.0) + model.read * model.read).sqrt();
                (v + sigma * gauss.next(rng)).clamp(0.0, 1.0)
            })
        })
        .collect();
    LinearFrame { pixels, ..*frame }
}

/// Standard normal deviates by Box–Muller, two per pair of uniforms.
#[derive(Default)]
struct Gaussian {
    spare: Option<f64>,
}

impl Gaussian {
    fn next(&mut self, rng: &mut SplitMix64) -> f64 {
        if let Some(v) = self.spare.take() {
            return v;
        }
        let u1 = 1.0 - rng.unit(); // in (0, 1]: the logarithm stays finite
        let u2 = rng.unit();
        let r = (-2.0 * u1.ln()).sqrt();
        let a = std::f64::consts::TAU * u2;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}

/// Places the distractor's shadow: bands along the shadow direction first (a tall pole outside
/// the picture), then disks, each kept only when it covers a visible share of the frame and
/// stays `DISTRACTOR_GAP_PX` pixels from the object's image and its cast shadow (tested at the
/// pixels' centres). `Distractor::None` when no try fits.
fn place_distractor(r: &Rendered, rng: &mut SplitMix64) -> Distractor {
    let camera = &r.scene.camera;
    let (w, h) = (camera.width as usize, camera.height as usize);
    let probe = CpuScorer::new(camera, &r.scene.mesh, &vec![false; w * h]);
    let cast = probe.cast_shadow(r.light);
    let taken: Vec<bool> = probe.object_image().iter().zip(&cast).map(|(&o, &c)| o || c).collect();
    let near = crate::mask::dilate(&taken, w, h, DISTRACTOR_GAP_PX);
    // Every pixel centre's plane point (None: above the horizon).
    let plane: Vec<Option<DVec2>> = (0..w * h)
        .map(|i| {
            let px = DVec2::new((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
            camera.back_project_to_plane(px).map(|q| DVec2::new(q.x, q.y))
        })
        .collect();
    let fits = |d: &Distractor| -> Option<usize> {
        let mut pixels = 0usize;
        for (i, q) in plane.iter().enumerate() {
            if q.is_some_and(|q| d.covers(q)) {
                if near[i] {
                    return None;
                }
                pixels += 1;
            }
        }
        let share = pixels as f64 / (w * h) as f64;
        (DISTRACTOR_MIN_SHARE..=DISTRACTOR_MAX_SHARE).contains(&share).then_some(pixels)
    };
    let base = r.scene.object.position;
    let base = DVec2::new(base[0], base[1]);
    let along = -DVec2::new(r.light.x, r.light.y).normalize_or(DVec2::X);
    let across = along.perp();
    for _ in 0..BAND_TRIES {
        let width = rng.range(0.08, 0.3) * MARKER_SIZE;
        let offset = rng.range(0.8, 3.0) * MARKER_SIZE * if rng.below(2) == 0 { -1.0 } else { 1.0 };
        let point = base + across * offset;
        let mut d = Distractor::Band {
            point: point.to_array(),
            direction: along.to_array(),
            width,
            pixels: 0,
            gap_px: DISTRACTOR_GAP_PX,
        };
        if let Some(n) = fits(&d) {
            if let Distractor::Band { pixels, .. } = &mut d {
                *pixels = n;
            }
            return d;
        }
    }
    let ground: Vec<DVec2> = plane.iter().flatten().copied().collect();
    for _ in 0..DISK_TRIES {
        if ground.is_empty() {
            break;
        }
        let center = ground[rng.below(ground.len() as u64) as usize];
        let radius = rng.range(0.12, 0.4) * MARKER_SIZE;
        let mut d = Distractor::Disk { center: center.to_array(), radius, pixels: 0, gap_px: DISTRACTOR_GAP_PX };
        if let Some(n) = fits(&d) {
            if let Distractor::Disk { pixels, .. } = &mut d {
                *pixels = n;
            }
            return d;
        }
    }
    Distractor::None
}

/// Writes a linear frame as an 8-bit sRGB-encoded PNG, as the scene's frames are, atomically.
fn write_png(path: &std::path::Path, frame: &LinearFrame) -> Result<()> {
    super::scene::write_png(path, frame.to_srgb8().into())
}

/// Writes a linear frame sRGB-encoded as a JPEG of `quality`, atomically.
fn write_jpeg(path: &std::path::Path, frame: &LinearFrame, quality: u8) -> Result<()> {
    let img = frame.to_srgb8();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality)
        .encode_image(&img)
        .map_err(|e| Error::Write { path: path.to_path_buf(), error: std::io::Error::other(e.to_string()) })?;
    write_atomic(path, &out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_encoding_inverts_the_decoding() {
        for v in [0.0, 0.002, 0.01, 0.2, 0.5, 1.0] {
            let back = Transfer::Srgb.to_linear(crate::base::images::srgb_encode(v) as f32) as f64;
            assert!((back - v).abs() < 1e-5, "{v} → {back}");
        }
    }

    #[test]
    fn names_round_trip_and_are_valid_variant_names() {
        for k in PhotoKind::ALL {
            assert_eq!(PhotoKind::parse(k.name()), Some(k));
            assert_eq!(crate::scene::photo_variant_name_error(k.name()), None);
        }
    }

    #[test]
    fn gaussian_deviates_have_unit_variance() {
        let mut rng = SplitMix64::new(3);
        let mut g = Gaussian::default();
        let v: Vec<f64> = (0..20000).map(|_| g.next(&mut rng)).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
        assert!(mean.abs() < 0.03 && (var - 1.0).abs() < 0.05, "{mean} {var}");
    }
}
