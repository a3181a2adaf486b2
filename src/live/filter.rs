//! The light's track over a stream: a Kalman filter on the sphere whose frames are weighed by
//! what the stream's own scatter shows them to be worth.
//!
//! The state is a direction and its angular velocity, kept in the tangent plane of the current
//! direction (a constant-velocity model, so a slow drift — the sun over minutes, a lamp carried
//! slowly — is followed without lag, and a steady light has zero velocity). The covariance is
//! isotropic: one 2 × 2 matrix over (angle, angular rate) serves both tangent axes, because a
//! frame's bound is a radius, not an ellipse.
//!
//! A frame's noise is the stream's, not its calibrated bound's. The calibrated bound holds its
//! 90 % over many scenes, so for one good stream it is far too wide (5–12° for errors of 0.1°),
//! and it can be narrow on one frame and wide on the next for the same real error; trusting
//! the narrow ones made the track follow single frames and a change look like noise. So a
//! typical frame's variance is taken from the angles between consecutive estimates (see
//! `LightFilter::noise`), never below [`MIN_FRAME_SIGMA_DEG`], and a frame's reported bound only
//! counts against it, when wider than the stream's typical one.
//!
//! An estimate too far from the prediction (the χ² test with 2 degrees of freedom) is held
//! back, not used: one bad frame (a hand over the shadow, a blur) moves nothing. When
//! [`CHANGE_FRAMES`] estimates in a row are held back and agree with each other, the light has
//! changed (a cloud, a lamp switched on): the track restarts from them, and that frame says
//! `changed`.
//!
//! The filtered bound is not the filter's covariance alone. Frames of one view share part of
//! their error (the same mask bias, the same pose bias frame after frame), which averaging
//! does not remove: the bound adds [`SHARED_ERROR_FRACTION`] times a frame's variance and the
//! pose's rotation variance, so it never claims more than the frames can give.

use glam::DVec3;

/// σ = r90 / this, for an isotropic 2D Gaussian.
pub const R90_PER_SIGMA: f64 = 2.145966026289347;

/// χ² with 2 degrees of freedom at 99.9 %: an estimate this many squared standard deviations
/// from the prediction is held back.
pub const GATE_CHI2: f64 = 13.8155;

/// Held-back estimates in a row that agree with each other mean the light changed.
pub const CHANGE_FRAMES: usize = 3;

/// The filtered bound's share of error that the frames of one view have in common, as a
/// multiple of a frame's own variance (see the module's comment). Measured on sequences of
/// another renderer (Cycles: a hand-held camera round a box, JPEG and H.264): their frames'
/// errors held a common part about 1.5 times the variance of their scatter; on
/// `umbra synth --sequence` it is smaller, and the bound errs wide there.
pub const SHARED_ERROR_FRACTION: f64 = 1.5;

/// The least standard deviation per axis a frame's estimate is taken to have, degrees: the
/// shadow's outline is found to a fraction of a pixel, not better, and a stream whose frames
/// happen to agree more closely for a while must not make the track brittle.
pub const MIN_FRAME_SIGMA_DEG: f64 = 0.04;

/// Held-back estimates agree when within the gate for this standard deviation at least,
/// degrees (a changed light's first frames scatter a little more than a settled track's).
const MIN_AGREEMENT_SIGMA_DEG: f64 = 0.05;

/// Recent frames the noise, the reported bounds and the pose's σ are taken over.
const RECENT: usize = 30;

/// The noise's prior, in frames (the frames' reported bounds, taken as they are), and the frames
/// over which it fades out.
const PRIOR_FRAMES: f64 = 3.0;
const PRIOR_FADE_FRAMES: f64 = 10.0;

/// A frame reporting a wider bound than the stream's typical one counts for less, down to
/// 1/this; one reporting a narrower bound counts no more than a typical one.
const MAX_WEIGHT: f64 = 25.0;

/// The filter's tuning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOptions {
    /// Random acceleration of the light, radians per frame² (its spectral density): small, so a
    /// steady light's track does not jitter with each frame's noise.
    pub acceleration_rad: f64,
    /// Growth of the light's standard deviation over one frame without an estimate (the marker
    /// out of view), radians: after n frames unseen the bound has grown by about √n times this.
    pub lost_growth_rad: f64,
}

impl Default for FilterOptions {
    fn default() -> Self {
        FilterOptions { acceleration_rad: 0.0005f64.to_radians(), lost_growth_rad: 0.25f64.to_radians() }
    }
}

/// What the filter says after a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filtered {
    /// Toward the light, unit, marker frame.
    pub light: DVec3,
    /// 90 % bound on its error, degrees.
    pub radius90_deg: f64,
    /// The light changed at this frame (the track restarted).
    pub changed: bool,
    /// This frame's estimate was held back as an outlier (or, during a change, as not yet
    /// confirmed).
    pub rejected: bool,
}

/// A frame's estimate as the filter takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    pub light: DVec3,
    pub radius90_deg: f64,
    /// The frame's pose rotation σ, degrees (0 when unknown): an error the frames of one view
    /// share, which no averaging removes.
    pub pose_sigma_deg: f64,
}

/// The track.
#[derive(Debug, Clone)]
pub struct LightFilter {
    options: FilterOptions,
    state: Option<State>,
    /// Estimates held back in a row, newest last.
    held: Vec<Measurement>,
    /// The recent frames' reported variances per axis (rad²).
    reported: Vec<f64>,
    /// The recent frames' pose rotation variances (rad²).
    pose: Vec<f64>,
    /// Squared angles (rad²) between consecutive frames' estimates, each over its frame's
    /// weight: what the frames scatter by, whatever the track's own error.
    steps: Vec<f64>,
    /// The last frame's estimate.
    last: Option<DVec3>,
}

#[derive(Debug, Clone, Copy)]
struct State {
    light: DVec3,
    /// Angular velocity, in the tangent plane of `light`, radians per frame.
    velocity: DVec3,
    /// Covariance over (angle, rate) per tangent axis: [[pp, pv], [pv, vv]].
    p: [[f64; 2]; 2],
}

impl LightFilter {
    pub fn new(options: FilterOptions) -> LightFilter {
        LightFilter {
            options,
            state: None,
            held: Vec::new(),
            reported: Vec::new(),
            pose: Vec::new(),
            steps: Vec::new(),
            last: None,
        }
    }

    /// The track so far (None before the first estimate).
    pub fn current(&self) -> Option<Filtered> {
        self.state.map(|s| self.report(&s, false, false))
    }

    /// Forgets the track: the next estimate starts it anew.
    pub fn reset(&mut self) {
        *self = LightFilter::new(self.options);
    }

    /// A typical frame's variance per axis (rad²), as the stream shows it: from the squared
    /// angles between consecutive estimates (their median is 4 ln 2 times the variance for a
    /// Gaussian error of each frame; the view changes slowly, and an error the frames share
    /// cancels), robust to a wild frame, blended while there are few with the frames' reported
    /// bounds. A calibrated bound holds its 90 % over many scenes, but one stream's frames can
    /// be much better than that, and a frame's reported bound can be narrow or wide for the
    /// same real error; the scatter says what this stream's frames are worth.
    fn noise(&self, fallback: Option<Measurement>) -> f64 {
        let floor = MIN_FRAME_SIGMA_DEG.to_radians().powi(2);
        let prior = median(&self.reported).or(fallback.map(|m| sigma(m).powi(2))).unwrap_or(floor);
        let n = self.steps.len() as f64;
        let copies = (PRIOR_FRAMES * (1.0 - n / PRIOR_FADE_FRAMES).max(0.0)).round() as usize;
        let per_step = 4.0 * std::f64::consts::LN_2;
        let mut values: Vec<f64> = self.steps.iter().map(|s| s / per_step).collect();
        values.extend(std::iter::repeat_n(prior, copies));
        median(&values).unwrap_or(prior).max(floor)
    }

    /// A typical frame's standard deviation per axis as the filter now takes it, degrees.
    pub fn frame_sigma_deg(&self) -> f64 {
        self.noise(None).sqrt().to_degrees()
    }

    /// How much less than a typical frame this one counts (≥ 1): by how much wider its
    /// reported bound is than the stream's typical one.
    fn weight(&self, m: Measurement) -> f64 {
        match median(&self.reported) {
            Some(typical) if typical > 0.0 => (sigma(m).powi(2) / typical).clamp(1.0, MAX_WEIGHT),
            _ => 1.0,
        }
    }

    /// A frame's variance per axis as the filter uses it, radians².
    fn variance(&self, m: Measurement) -> f64 {
        self.noise(Some(m)) * self.weight(m)
    }

    /// The predicted light for the next frame, `frames` after the last one (a warm start).
    pub fn predict_light(&self, frames: f64) -> Option<DVec3> {
        self.state.map(|s| advance(s.light, s.velocity * frames))
    }

    /// Moves the track on by `frames` frames (more than one when frames were dropped) and
    /// takes this frame's estimate, if there is one. Returns the track after it, None while
    /// there is none.
    pub fn step(&mut self, frames: f64, measured: Option<Measurement>) -> Option<Filtered> {
        let measured = measured.filter(valid);
        let out = self.update(frames, measured);
        if let Some(m) = measured {
            if let Some(last) = self.last {
                let step = tangent(last, m.light).length_squared() / self.weight(m);
                push_recent(&mut self.steps, step);
            }
            self.last = Some(m.light.normalize());
        }
        out
    }

    fn update(&mut self, frames: f64, measured: Option<Measurement>) -> Option<Filtered> {
        let frames = if frames.is_finite() && frames > 0.0 { frames } else { 1.0 };
        let Some(mut s) = self.state else {
            let m = measured?;
            let state = start(m, self.variance(m));
            self.state = Some(state);
            self.remember(m);
            return Some(self.report(&state, false, false));
        };
        self.predict(&mut s, frames, measured.is_none());
        let Some(m) = measured else {
            self.state = Some(s);
            return Some(self.report(&s, false, false));
        };
        let r = self.variance(m);
        let innovation = tangent(s.light, m.light);
        let spread = s.p[0][0] + r;
        // The gate also allows for the error the frames share, which moves as the view does:
        // the track cannot know it, and a frame that differs from the track by it is no outlier.
        if innovation.length_squared() / (spread + self.shared_variance()) > GATE_CHI2 {
            self.held.push(m);
            let newest = &self.held[self.held.len().saturating_sub(CHANGE_FRAMES)..];
            if newest.len() == CHANGE_FRAMES && self.agree(newest) {
                let newest = newest.to_vec();
                let last = *newest.last().expect("CHANGE_FRAMES ≥ 1");
                let mut state = start(last, self.variance(last));
                // The held estimates agree: their mean is the new light, known as well as they
                // are together.
                let mean = newest.iter().map(|m| m.light / self.variance(*m)).sum::<DVec3>();
                state.light = mean.normalize();
                state.p[0][0] = 1.0 / newest.iter().map(|m| 1.0 / self.variance(*m)).sum::<f64>();
                self.held.clear();
                newest.iter().for_each(|m| self.remember(*m));
                self.state = Some(state);
                return Some(self.report(&state, true, false));
            }
            self.state = Some(s);
            return Some(self.report(&s, false, true));
        }
        self.held.clear();
        let (k_angle, k_rate) = (s.p[0][0] / spread, s.p[1][0] / spread);
        s.light = advance(s.light, innovation * k_angle);
        s.velocity = along(s.light, s.velocity + innovation * k_rate);
        let p = s.p;
        s.p = [
            [(1.0 - k_angle) * p[0][0], (1.0 - k_angle) * p[0][1]],
            [p[1][0] - k_rate * p[0][0], p[1][1] - k_rate * p[0][1]],
        ];
        self.remember(m);
        self.state = Some(s);
        Some(self.report(&s, false, false))
    }

    fn predict(&self, s: &mut State, frames: f64, lost: bool) {
        let dt = frames;
        // Nothing seen: the light is held where it was last seen (a rate measured over a few
        // frames is no ground to move it blind); its bound grows instead.
        if !lost {
            s.light = advance(s.light, s.velocity * dt);
            s.velocity = along(s.light, s.velocity);
        }
        let [[pp, pv], [_, vv]] = s.p;
        let q = self.options.acceleration_rad.powi(2);
        let mut p = [
            [pp + 2.0 * dt * pv + dt * dt * vv + q * dt.powi(3) / 3.0, pv + dt * vv + q * dt * dt / 2.0],
            [0.0, vv + q * dt],
        ];
        p[1][0] = p[0][1];
        if lost {
            // Nothing seen: the light may have moved in any way; the bound grows steadily.
            // A random walk: the variance grows with the frames unseen, the bound as their root.
            p[0][0] += self.options.lost_growth_rad.powi(2) * dt;
        }
        s.p = p;
    }

    /// Whether held-back estimates agree with each other: every one within the gate of their
    /// mean.
    fn agree(&self, ms: &[Measurement]) -> bool {
        let mean = ms.iter().map(|m| m.light.normalize()).sum::<DVec3>().normalize();
        let least = MIN_AGREEMENT_SIGMA_DEG.to_radians().powi(2);
        ms.iter().all(|m| tangent(mean, m.light).length_squared() / (2.0 * self.variance(*m).max(least)) <= GATE_CHI2)
    }

    fn remember(&mut self, m: Measurement) {
        push_recent(&mut self.reported, sigma(m).powi(2));
        if m.pose_sigma_deg.is_finite() && m.pose_sigma_deg > 0.0 {
            push_recent(&mut self.pose, m.pose_sigma_deg.to_radians().powi(2));
        }
    }

    /// The variance per axis (rad²) of the error the frames share: their common part and the
    /// pose's rotation error.
    fn shared_variance(&self) -> f64 {
        let shared = if self.reported.is_empty() { 0.0 } else { SHARED_ERROR_FRACTION * self.noise(None) };
        shared + median(&self.pose).unwrap_or(0.0)
    }

    fn report(&self, s: &State, changed: bool, rejected: bool) -> Filtered {
        // What averaging cannot remove: the part of the frames' error they share, and the
        // pose's rotation error, which moves every frame's light alike.
        let sigma = (s.p[0][0] + self.shared_variance()).max(0.0).sqrt();
        Filtered { light: s.light, radius90_deg: (sigma * R90_PER_SIGMA).to_degrees(), changed, rejected }
    }
}

fn push_recent(v: &mut Vec<f64>, x: f64) {
    v.push(x);
    if v.len() > RECENT {
        v.remove(0);
    }
}

fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut sorted = v.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mid = sorted.len() / 2;
    Some(if sorted.len() % 2 == 1 { sorted[mid] } else { 0.5 * (sorted[mid - 1] + sorted[mid]) })
}

fn valid(m: &Measurement) -> bool {
    m.light.is_finite() && m.light.length() > 0.5 && m.radius90_deg.is_finite() && m.radius90_deg > 0.0
}

/// Per-axis standard deviation of an estimate, radians (a floor of 0.01° keeps a bound of zero
/// from fixing the track for ever).
fn sigma(m: Measurement) -> f64 {
    (m.radius90_deg.max(0.01) / R90_PER_SIGMA).to_radians()
}

/// The angular rate a track starts with as its standard deviation, degrees per frame: a light
/// that moves at all moves slowly (the sun 0.004° a second, a lamp carried), and a rate as
/// uncertain as a frame's error would be learned from the first frames' noise and carry the
/// track away from the frames.
const START_RATE_SIGMA_DEG: f64 = 0.02;

fn start(m: Measurement, r: f64) -> State {
    let rate = START_RATE_SIGMA_DEG.to_radians().powi(2).min(r);
    State { light: m.light.normalize(), velocity: DVec3::ZERO, p: [[r, 0.0], [0.0, rate]] }
}

/// The tangent vector at `from` pointing to `to`, of length the angle between them (the
/// sphere's logarithm map).
fn tangent(from: DVec3, to: DVec3) -> DVec3 {
    let to = to.normalize();
    let along = to - from * from.dot(to);
    let angle = from.dot(to).clamp(-1.0, 1.0).acos();
    let length = along.length();
    if length < 1e-15 {
        DVec3::ZERO
    } else {
        along * (angle / length)
    }
}

/// `from` moved along the tangent vector `by` (the sphere's exponential map).
fn advance(from: DVec3, by: DVec3) -> DVec3 {
    let angle = by.length();
    if angle < 1e-15 {
        return from;
    }
    (from * angle.cos() + by / angle * angle.sin()).normalize()
}

/// `v` carried into the tangent plane at `at`, keeping its length (a small step's transport).
fn along(at: DVec3, v: DVec3) -> DVec3 {
    let projected = v - at * at.dot(v);
    let length = projected.length();
    if length < 1e-15 {
        DVec3::ZERO
    } else {
        projected * (v.length() / length)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::SplitMix64;

    fn from_deg(az: f64, el: f64) -> DVec3 {
        let (a, e) = (az.to_radians(), el.to_radians());
        DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
    }

    /// An estimate of `truth` with a Gaussian error of 90 % radius `r90` degrees.
    fn noisy(truth: DVec3, r90: f64, rng: &mut SplitMix64) -> Measurement {
        let (u, v) = truth.any_orthonormal_pair();
        let s = (r90 / R90_PER_SIGMA).to_radians();
        let e = u * rng.normal() * s + v * rng.normal() * s;
        Measurement { light: advance(truth, e), radius90_deg: r90, pose_sigma_deg: 0.0 }
    }

    fn deg(a: DVec3, b: DVec3) -> f64 {
        a.angle_between(b).to_degrees()
    }

    #[test]
    fn a_steady_light_converges_without_jitter_and_its_bound_holds() {
        let truth = from_deg(35.0, 42.0);
        let mut rng = SplitMix64::new(7);
        let mut filter = LightFilter::new(FilterOptions::default());
        let mut outputs = Vec::new();
        for _ in 0..200 {
            outputs.push(filter.step(1.0, Some(noisy(truth, 0.6, &mut rng))).unwrap());
        }
        let settled = &outputs[100..];
        let error = settled.iter().map(|f| deg(f.light, truth)).sum::<f64>() / settled.len() as f64;
        let jitter = settled.windows(2).map(|w| deg(w[0].light, w[1].light)).sum::<f64>() / (settled.len() - 1) as f64;
        assert!(error < 0.15, "mean error {error}° over the settled frames");
        assert!(jitter < 0.04, "frame-to-frame jitter {jitter}°");
        let held = settled.iter().filter(|f| deg(f.light, truth) <= f.radius90_deg).count();
        assert!(held as f64 / settled.len() as f64 >= 0.9, "the bound held the truth in {held} of {}", settled.len());
        // The bound is the frames' shared part (1.5 times a frame's variance) and what is left
        // of the averaged noise: about √1.5 times one frame's, no more.
        let expected = 0.6 * SHARED_ERROR_FRACTION.sqrt();
        assert!((settled[50].radius90_deg - expected).abs() < 0.25 * expected, "{}", settled[50].radius90_deg);
        assert!(settled.iter().all(|f| !f.changed));
    }

    #[test]
    fn one_wild_frame_moves_nothing() {
        let truth = from_deg(120.0, 30.0);
        let mut filter = LightFilter::new(FilterOptions::default());
        let mut rng = SplitMix64::new(3);
        for _ in 0..30 {
            filter.step(1.0, Some(noisy(truth, 0.5, &mut rng)));
        }
        let before = filter.current().unwrap().light;
        let wild = Measurement { light: from_deg(160.0, 55.0), radius90_deg: 0.5, pose_sigma_deg: 0.0 };
        let after = filter.step(1.0, Some(wild)).unwrap();
        assert!(after.rejected && !after.changed);
        assert!(deg(after.light, before) < 0.01, "moved {}°", deg(after.light, before));
        // Two wild frames that disagree with each other are no change either.
        let other = Measurement { light: from_deg(60.0, 20.0), radius90_deg: 0.5, pose_sigma_deg: 0.0 };
        let after = filter.step(1.0, Some(other)).unwrap();
        assert!(after.rejected && !after.changed);
        let back = filter.step(1.0, Some(noisy(truth, 0.5, &mut rng))).unwrap();
        assert!(!back.rejected && deg(back.light, truth) < 0.3);
    }

    #[test]
    fn a_sudden_change_is_followed_within_five_frames() {
        let (old, new) = (from_deg(35.0, 42.0), from_deg(80.0, 60.0));
        let mut filter = LightFilter::new(FilterOptions::default());
        let mut rng = SplitMix64::new(11);
        for _ in 0..40 {
            filter.step(1.0, Some(noisy(old, 0.5, &mut rng)));
        }
        let mut followed_at = None;
        for k in 0..10 {
            let f = filter.step(1.0, Some(noisy(new, 0.5, &mut rng))).unwrap();
            if followed_at.is_none() && deg(f.light, new) < 1.0 {
                assert!(f.changed, "the frame that restarts the track says so");
                followed_at = Some(k + 1);
            }
        }
        let frames = followed_at.expect("the change was never followed");
        assert!(frames <= 5, "followed after {frames} frames");
        assert!(deg(filter.current().unwrap().light, new) < 0.3);
    }

    #[test]
    fn a_slow_drift_is_followed_without_lag() {
        let mut filter = LightFilter::new(FilterOptions::default());
        let mut rng = SplitMix64::new(5);
        let truth = |k: usize| from_deg(30.0 + 0.05 * k as f64, 40.0);
        let mut errors = Vec::new();
        for k in 0..400 {
            let f = filter.step(1.0, Some(noisy(truth(k), 0.5, &mut rng))).unwrap();
            assert!(!f.changed, "a drift of 0.05° a frame is not a change (frame {k})");
            if k >= 200 {
                errors.push(deg(f.light, truth(k)));
            }
        }
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        assert!(mean < 0.2, "mean error {mean}° while drifting 0.05° a frame");
    }

    #[test]
    fn without_estimates_the_light_is_held_and_its_bound_grows() {
        let truth = from_deg(200.0, 50.0);
        let mut filter = LightFilter::new(FilterOptions::default());
        let mut rng = SplitMix64::new(9);
        assert!(filter.step(1.0, None).is_none(), "no track before the first estimate");
        for _ in 0..30 {
            filter.step(1.0, Some(noisy(truth, 0.5, &mut rng)));
        }
        let seen = filter.current().unwrap();
        let mut last = seen.radius90_deg;
        for _ in 0..10 {
            let f = filter.step(1.0, None).unwrap();
            assert!(f.radius90_deg > last, "the bound grows while nothing is seen");
            assert!(deg(f.light, seen.light) < 0.05, "the light is held");
            last = f.radius90_deg;
        }
        // Dropped frames count: five frames at once grow it as five.
        let mut a = filter.clone();
        let mut b = filter.clone();
        let once = a.step(5.0, None).unwrap().radius90_deg;
        let mut stepwise = 0.0;
        for _ in 0..5 {
            stepwise = b.step(1.0, None).unwrap().radius90_deg;
        }
        assert!((once - stepwise).abs() < 0.05 * stepwise, "{once} against {stepwise}");
    }

    #[test]
    fn bounds_reported_too_wide_are_scaled_to_the_frames_scatter() {
        let truth = from_deg(300.0, 35.0);
        let mut rng = SplitMix64::new(21);
        let mut filter = LightFilter::new(FilterOptions::default());
        let mut outputs = Vec::new();
        for _ in 0..150 {
            // Frames good to 0.4° (90 %) that report 8°.
            let m = Measurement { radius90_deg: 8.0, ..noisy(truth, 0.4, &mut rng) };
            outputs.push(filter.step(1.0, Some(m)).unwrap());
        }
        let settled = &outputs[60..];
        assert!(filter.frame_sigma_deg() < 0.4, "a frame taken as good to {}°", filter.frame_sigma_deg());
        let widest = settled.iter().map(|f| f.radius90_deg).fold(0.0, f64::max);
        assert!(widest < 1.0, "the filtered bound stays at {widest}° for frames good to 0.4°");
        let held = settled.iter().filter(|f| deg(f.light, truth) <= f.radius90_deg).count();
        assert!(held as f64 >= 0.9 * settled.len() as f64, "held {held} of {}", settled.len());
        // A wild frame is now far outside the frames' own scatter, and held back.
        let wild = Measurement { light: from_deg(303.0, 36.0), radius90_deg: 8.0, pose_sigma_deg: 0.0 };
        assert!(filter.step(1.0, Some(wild)).unwrap().rejected);
    }

    /// Frames whose reported bounds are narrow on some and wide on others for the same real
    /// error (as the calibrated bound does on a real stream): the narrow ones do not steer the
    /// track, a change is still followed at once, and the bound holds the truth.
    #[test]
    fn frames_reporting_narrow_bounds_for_the_same_error_do_not_steer_the_track() {
        let (old, new) = (from_deg(20.0, 40.0), from_deg(45.0, 50.0));
        let mut rng = SplitMix64::new(17);
        let mut filter = LightFilter::new(FilterOptions::default());
        let mut outputs = Vec::new();
        for k in 0..90 {
            let truth = if k < 45 { old } else { new };
            // Good to 0.15° (90 %); one frame in eight reports 0.2°, the others 7°.
            let reported = if k % 8 == 3 { 0.2 } else { 7.0 };
            let m = Measurement { radius90_deg: reported, ..noisy(truth, 0.15, &mut rng) };
            outputs.push((truth, filter.step(1.0, Some(m)).unwrap()));
        }
        let changed: Vec<usize> = outputs.iter().enumerate().filter(|(_, (_, f))| f.changed).map(|(k, _)| k).collect();
        assert_eq!(changed.len(), 1, "one change, at {changed:?}");
        assert!((45..=47).contains(&changed[0]), "the change followed at frame {}", changed[0]);
        let steady: Vec<&(DVec3, Filtered)> =
            outputs.iter().enumerate().filter(|(k, _)| (10..45).contains(k) || *k >= 50).map(|(_, o)| o).collect();
        let error = steady.iter().map(|(t, f)| deg(f.light, *t)).sum::<f64>() / steady.len() as f64;
        assert!(error < 0.06, "mean error {error}°");
        let held = steady.iter().filter(|(t, f)| deg(f.light, *t) <= f.radius90_deg).count();
        assert!(held as f64 >= 0.9 * steady.len() as f64, "held {held} of {}", steady.len());
        // Nor is the bound as wide as the reports: it follows the frames' scatter.
        assert!(steady.iter().all(|(_, f)| f.radius90_deg < 0.5), "a bound wider than 0.5°");
    }

    #[test]
    fn invalid_estimates_are_ignored() {
        let mut filter = LightFilter::new(FilterOptions::default());
        let nan = Measurement { light: DVec3::new(f64::NAN, 0.0, 1.0), radius90_deg: 1.0, pose_sigma_deg: 0.0 };
        assert!(filter.step(1.0, Some(nan)).is_none());
        let zero_bound = Measurement { light: DVec3::Z, radius90_deg: 0.0, pose_sigma_deg: 0.0 };
        assert!(filter.step(1.0, Some(zero_bound)).is_none());
        let ok = filter
            .step(f64::NAN, Some(Measurement { light: DVec3::Z, radius90_deg: 1.0, pose_sigma_deg: 0.0 }))
            .unwrap();
        assert!(ok.light.is_finite());
    }
}
