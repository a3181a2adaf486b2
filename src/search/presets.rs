//! The parameter presets the CLI (`--preset`) and the app offer: fast, default and precise.
//!
//! `default` is the thesis's choice (section 5.2.1: α 30°, r 3, s 3, 129 × 513), so that
//! `--method thesis` with the default preset is the thesis's experiment. `fast` and `precise`
//! come from `umbra tradeoff` runs on `umbra synth --count 6` (640 × 480, exact masks; and
//! five of its scenes with the soft_6px, rotated_15deg and blobs_40pct masks). Refinement cost
//! as directions scored (time follows it; measured times on this shared 2-core machine varied
//! twofold between runs):
//!
//! | preset  | parameters                | refine directions | mean angle, gt | mean IoU: gt / soft / rotated / blobs |
//! |---------|---------------------------|-------------------|----------------|----------------------------------------|
//! | fast    | α 30°, r 2, s 2, 33×129   | 8,514 (4 %)       | 0.045°         | 0.9972 / 0.9403 / 0.8864 / 0.7375      |
//! | default | α 30°, r 3, s 3, 129×513  | 198,531           | 0.345°         | 0.9854 / 0.9370 / 0.8859 / 0.7363      |
//! | precise | α 30°, r 3, s 1, 257×1025 | 790,275 (4×)      | 0.004°¹        | 0.9999¹ / 0.9407 / 0.8870 / 0.7378     |
//!
//! ¹ over the five scenes without the sphere.
//!
//! On those scenes the thesis's default is not on the Pareto front: with r 3, deep descents
//! (s ≥ 2) leave the last cap beside the optimum (its best sample sits on the cap's rim), while
//! r 2, or r 3 with s 1, keep it inside. `fast` costs 4 % of the default's refinement and
//! matched or beat its IoU on every mask measured; `precise` keeps the descent shallow on caps
//! of four times the default's samples. α stays 30°, the thesis's most consistent value (α 15° measured alike on these
//! scenes, whose initial estimates lie close to the optimum, but reaches less far). Where
//! loading and the candidates dominate (a sphere's scene: 18 M candidates), every preset takes
//! about the same time per scene.
//!
//! Precedence when parameters are resolved: the defaults, then a scene's `[search]`, then the
//! preset, then explicit flags. A preset is a command-line choice, and the command line beats
//! the file; flags refine a preset (`--preset fast --r 3`).

use super::SearchParams;

/// A named parameter set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preset {
    pub name: &'static str,
    /// One line for `--help`, the app's menu and the tradeoff report.
    pub description: &'static str,
    pub params: SearchParams,
}

/// The presets, fastest first.
pub const PRESETS: [Preset; 3] = [
    Preset {
        name: "fast",
        description:
            "α 30°, r 2, s 2, 33 × 129: 4 % of the default's refinement, as accurate or more on synthetic scenes",
        params: SearchParams { alpha_deg: 30.0, r: 2, s: 2, m: 33, n: 129 },
    },
    Preset {
        name: "default",
        description: "the thesis's parameters (α 30°, r 3, s 3, 129 × 513)",
        params: SearchParams { alpha_deg: 30.0, r: 3, s: 3, m: 129, n: 513 },
    },
    Preset {
        name: "precise",
        description: "α 30°, r 3, s 1, 257 × 1025: a shallow descent on fine caps, about 4× the default's refinement",
        params: SearchParams { alpha_deg: 30.0, r: 3, s: 1, m: 257, n: 1025 },
    },
];

/// The names `--preset` accepts, in order.
pub const PRESET_NAMES: [&str; 3] = ["fast", "default", "precise"];

/// The preset called `name`.
pub fn by_name(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

/// The preset whose parameters are exactly `params`, if any.
pub fn matching(params: &SearchParams) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.params == *params)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_named_and_ordered_by_cost() {
        assert_eq!(PRESETS.map(|p| p.name), PRESET_NAMES);
        for p in &PRESETS {
            p.params.validate().expect("preset parameters are valid");
        }
        assert_eq!(by_name("default").map(|p| p.params), Some(SearchParams::default()));
        let cost = |p: &Preset| p.params.refine_evaluations();
        assert!(cost(&PRESETS[0]) < cost(&PRESETS[1]) && cost(&PRESETS[1]) < cost(&PRESETS[2]));
        assert!(by_name("slow").is_none());
    }
}
