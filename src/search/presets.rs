//! The parameter presets the CLI (`--preset`) and the app offer: fast, default and precise.
//!
//! `default` is the thesis's choice (section 5.2.1: α 30°, r 3, s 3, 129 × 513). `fast` and
//! `precise` were picked from `umbra tradeoff` runs (time per scene against the mean angle to
//! the truth, on exact masks of generated scenes); the tradeoff report shows where the three
//! lie against the Pareto front of the sweep, so they can be re-checked on any set.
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
        description: "about a tenth of the default's time; mean error within a few tenths of a degree of it on exact masks",
        params: SearchParams { alpha_deg: 30.0, r: 3, s: 3, m: 33, n: 129 },
    },
    Preset {
        name: "default",
        description: "the thesis's parameters (α 30°, r 3, s 3, 129 × 513)",
        params: SearchParams { alpha_deg: 30.0, r: 3, s: 3, m: 129, n: 513 },
    },
    Preset {
        name: "precise",
        description: "finer caps and one more sampling: slower, for the last hundredths of a degree",
        params: SearchParams { alpha_deg: 30.0, r: 4, s: 3, m: 257, n: 1025 },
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
