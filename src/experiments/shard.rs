//! `--shard K/N`: this run's part of a plan, so a large sweep runs as a cluster job array
//! (one shard per task, for example Slurm's `--array=1-N` with `--shard $SLURM_ARRAY_TASK_ID/N`).
//!
//! Items (scene × configuration, scene-major) are dealt round-robin: item i belongs to shard
//! (i mod N) + 1. That is deterministic (it depends only on the sorted set and the plan), and it
//! spreads expensive configurations and scenes over all shards rather than giving one shard all
//! of one scene's slow items.

use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Shard `index` of `count`, 1-based.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl Shard {
    /// Whether item `i` (0-based, in plan order) belongs to this shard.
    pub fn selects(&self, i: usize) -> bool {
        i % self.count as usize == (self.index - 1) as usize
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let usage = || format!("expected K/N with 1 ≤ K ≤ N (for example 2/8), got {s:?}");
        let (k, n) = s.split_once('/').ok_or_else(usage)?;
        let (k, n): (u32, u32) = (k.trim().parse().map_err(|_| usage())?, n.trim().parse().map_err(|_| usage())?);
        if n == 0 || k == 0 || k > n {
            return Err(usage());
        }
        Ok(Shard { index: k, count: n })
    }
}

/// The plan file of a run: `plan.json`, or `plan-K-of-N.json` for a shard (so shards may share
/// one output folder).
pub fn plan_file_name(shard: Option<Shard>) -> String {
    match shard {
        None => "plan.json".to_string(),
        Some(s) => format!("plan-{}-of-{}.json", s.index, s.count),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_partitions() {
        assert_eq!("2/3".parse::<Shard>(), Ok(Shard { index: 2, count: 3 }));
        for bad in ["0/3", "4/3", "1/0", "x/2", "3", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        // Every item belongs to exactly one shard.
        for i in 0..50 {
            let owners = (1..=4).filter(|&k| Shard { index: k, count: 4 }.selects(i)).count();
            assert_eq!(owners, 1);
        }
        assert_eq!(plan_file_name(Some(Shard { index: 1, count: 2 })), "plan-1-of-2.json");
    }
}
