//! The work of a sweep: its units, shards of them, and running them.
//!
//! A unit is one trial of one strategy at one level. Units are numbered in
//! their canonical order, strategy, then level, then trial (the order of
//! `--strategies` and `--levels`). Shard `i/n` runs the units whose number
//! is `i - 1` modulo `n`: round robin, so that every shard gets its share
//! of every strategy and level (their costs differ) and the shards of one
//! sweep take about equally long. Units run in parallel (rayon) and are
//! collected in their order, so the results do not depend on the thread
//! count.

use std::str::FromStr;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::strategy::{Strategy, Trial, TrialResult};
use super::SweepError;
use crate::exec::SceneSource;

/// Shard `index` of `count` (1-based: `1/4` to `4/4`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, 1 to `count`.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl Shard {
    /// The whole sweep as one shard.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Whether unit number `u` is in this shard.
    pub fn contains(&self, u: usize) -> bool {
        u % self.count == self.index - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = SweepError;

    /// `I/N` with 1 <= I <= N.
    fn from_str(s: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::Argument {
            name: "--shard",
            value: s.to_string(),
            expected: "I/N with whole numbers 1 <= I <= N (shard I of N, e.g. 1/4)".into(),
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) =
            (i.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
        if index == 0 || count == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// One trial of one strategy at one level.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Unit {
    /// Index into the sweep's strategies.
    pub strategy: usize,
    /// Index into the sweep's levels.
    pub level: usize,
    /// The trial, 0 to trials - 1.
    pub trial: usize,
}

/// The units of `shard` of a sweep of `strategies` x `levels` x `trials`,
/// in canonical order.
pub fn units(strategies: usize, levels: usize, trials: usize, shard: Shard) -> Vec<Unit> {
    let all = (0..strategies).flat_map(|s| {
        (0..levels).flat_map(move |l| (0..trials).map(move |t| Unit { strategy: s, level: l, trial: t }))
    });
    all.enumerate().filter(|(u, _)| shard.contains(*u)).map(|(_, unit)| unit).collect()
}

/// Runs `units`: strategy `trials[u.strategy]` (named `strategies[..]`) at
/// level `levels[u.level]` with seed `seeds[u.level][u.trial]`, calling
/// `done` after each (from any thread). Results in the order of `units`.
pub fn run_units(
    source: &SceneSource,
    strategies: &[Strategy],
    trials: &[Box<dyn Trial>],
    levels: &[f64],
    seeds: &[Vec<u64>],
    units: &[Unit],
    done: &(dyn Fn() + Sync),
) -> Result<Vec<TrialResult>, SweepError> {
    units
        .par_iter()
        .map(|u| {
            let (level, seed) = (levels[u.level], seeds[u.level][u.trial]);
            let r = trials[u.strategy].run(source, level, seed).map_err(|source| SweepError::Trial {
                strategy: strategies[u.strategy].name(),
                level,
                trial: u.trial,
                seed,
                source,
            });
            done();
            r
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_bad_ones_are_refused() {
        assert_eq!("2/3".parse::<Shard>().unwrap(), Shard { index: 2, count: 3 });
        for bad in ["5/4", "0/0", "0/3", "1", "a/b", "1/0", "-1/2"] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains("--shard") && e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn shards_partition_the_units_in_order() {
        let all = units(2, 3, 5, Shard::WHOLE);
        assert_eq!(all.len(), 30);
        assert!(all.windows(2).all(|w| w[0] < w[1]), "canonical order is sorted");
        let mut union: Vec<Unit> =
            (1..=4).flat_map(|i| units(2, 3, 5, Shard { index: i, count: 4 })).collect();
        assert_eq!(units(2, 3, 5, Shard { index: 1, count: 4 }).len(), 8);
        union.sort();
        assert_eq!(union, all);
        // Round robin: shard 2/4 takes unit numbers 1, 5, 9, ...
        let second = units(2, 3, 5, Shard { index: 2, count: 4 });
        assert_eq!(second[0], all[1]);
        assert_eq!(second[1], all[5]);
    }
}
