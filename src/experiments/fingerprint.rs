//! Fingerprints: a stable digest of an item's inputs and parameters, so a re-run skips the
//! rows that are still valid.

use crate::scene::Scene;
use crate::search::SearchParams;

use super::*;

/// FNV-1a, 64 bits: a stable digest (std's hasher may change between Rust versions).
#[derive(Debug, Clone, Copy)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    pub fn bytes(mut self, bytes: &[u8]) -> Fnv {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        // Length-delimited, so ("ab", "c") and ("a", "bc") differ.
        for b in (bytes.len() as u64).to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }
    pub fn hex(self) -> String {
        format!("{:016x}", self.0)
    }
}

/// Digest of a scene's inputs as an item sees them: the scene file, the chosen mask's bytes,
/// the method, the mask choice and umbra's version (a glTF file the scene names is not
/// included). Parameters are added per item.
pub(super) fn scene_digest(scene: &Scene, scene_bytes: &[u8], plan: &Plan) -> Fnv {
    let mut h = Fnv::default()
        .bytes(env!("CARGO_PKG_VERSION").as_bytes())
        .bytes(plan.method.as_bytes())
        .bytes(plan.mask.as_deref().unwrap_or("").as_bytes())
        .bytes(plan.scorer.as_bytes())
        .bytes(scene_bytes)
        // Rows before the calibrated bound lack it: they run again.
        .bytes(b"bound 2");
    // umbra's options only where set, so rows written before they existed still match.
    if plan.confidence || plan.tolerance_gap.is_some() {
        h = h.bytes(format!("confidence {} tolerance_gap {:?}", plan.confidence, plan.tolerance_gap).as_bytes());
    }
    if let Ok((name, path)) = scene.mask_path(plan.mask.as_deref()) {
        h = h.bytes(&std::fs::read(path).unwrap_or_default());
        // A mask from the photos depends on the frame without the object too.
        if crate::scene::is_photo_mask(&name) {
            if let Some(frame) = crate::pipeline::photo_input(scene, &name).ok().and_then(|i| i.reference) {
                h = h.bytes(&std::fs::read(frame).unwrap_or_default());
            }
        }
    }
    h
}

pub(super) fn item_fingerprint(base: Fnv, params: &SearchParams) -> String {
    base.bytes(format!("{} {} {} {} {}", params.alpha_deg, params.r, params.s, params.m, params.n).as_bytes()).hex()
}
