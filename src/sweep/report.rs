//! A sweep's results: the per-trial records, the cells computed from them,
//! the files, the table, and the merge of shards.
//!
//! A sweep's folder (`-o DIR`) holds:
//! - `sweep.json`: format, settings, shard (null for a whole sweep),
//!   `results[]` (the cells, DESIGN §12's keys) and `records[]` (one per
//!   trial, in canonical unit order);
//! - `sweep.csv`: the cells, one row each;
//! - `trials.csv`: the records, one row each;
//! - `timing.json`: wall times (the run's and each trial's, s) and the
//!   thread count: the only file that depends on the machine.
//!
//! Everything but `timing.json` is a function of the settings alone: the
//! cells are recomputed from the records sorted in unit order, so a merge
//! of shards writes the same bytes as the unsharded run. Floats are written
//! in their shortest exact form and read back exactly.
//!
//! Units: levels are the uncertainty model's scale X (dimensionless),
//! motion in metres, robot time in seconds.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::run::Shard;
use super::strategy::{Localisation, Strategy, TrialResult};
use super::SweepError;
use crate::exec::wilson_interval;

/// The format version written into and required of `sweep.json`.
pub const SWEEP_FORMAT: &str = "dlonet-sweep/1";

/// The normal quantile of the cells' intervals (95 %).
pub const Z95: f64 = 1.96;

/// What a sweep is: everything its results depend on. Sweeps merge only
/// when their settings are equal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// The scene's name.
    pub scene: String,
    /// Fingerprint of the scene's geometry, tasks and uncertainty model
    /// ([`crate::net::file::scene_fingerprint`]).
    pub scene_hash: String,
    /// Fingerprint of the cable ([`crate::net::file::cable_fingerprint`]).
    pub cable_hash: String,
    /// The task.
    pub task: String,
    /// The strategies, in the order given.
    pub strategies: Vec<Strategy>,
    /// The uncertainty levels X, in the order given.
    pub levels: Vec<f64>,
    /// Trials per strategy and level.
    pub trials: usize,
    /// The sweep seed (trial seeds derive from it, [`super::seeds`]).
    pub seed: u64,
    /// Fingerprint of the open-loop program (None without `open-loop`).
    pub program_hash: Option<String>,
    /// The net (None without `--net`).
    pub net: Option<NetInfo>,
}

/// The net a sweep used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetInfo {
    /// Fingerprint of the whole net.
    pub hash: String,
    /// Its build seed.
    pub build_seed: u64,
    /// Its particles per node (K).
    pub samples: usize,
}

/// One trial of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// The strategy.
    pub strategy: Strategy,
    /// Index of the level in the settings.
    pub level_index: usize,
    /// The level X.
    pub level: f64,
    /// The trial, 0 to trials - 1.
    pub trial: usize,
    /// The seed of its world.
    pub seed: u64,
    /// Whether the goal holds at the end.
    pub success: bool,
    /// Why not ([`TrialResult::failure`]).
    pub failure: Option<String>,
    /// Gripper path length, m.
    pub motion_m: f64,
    /// Modelled robot time, s.
    pub robot_time_s: f64,
    /// Closed loop: how often it knew where it was ([`TrialResult::localisation`]).
    #[serde(default)]
    pub localisation: Localisation,
    /// The pose fit's error, when the trial fitted one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<super::strategy::FitErrorRecord>,
    /// Whether the closed loop explored (strategies with the hook only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub explored: Option<bool>,
}

impl TrialRecord {
    /// The record of `result`.
    pub fn new(
        strategy: Strategy,
        level_index: usize,
        level: f64,
        trial: usize,
        seed: u64,
        result: &TrialResult,
    ) -> Self {
        TrialRecord {
            strategy,
            level_index,
            level,
            trial,
            seed,
            success: result.success,
            failure: result.failure.clone(),
            motion_m: result.motion_m,
            robot_time_s: result.robot_time_s,
            localisation: result.localisation,
            fit: result.fit,
            explored: result.explored,
        }
    }
}

/// The statistics of one (strategy, level) cell, DESIGN §12's keys.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// The strategy.
    pub strategy: Strategy,
    /// The level X.
    pub level: f64,
    /// Trials run.
    pub trials: usize,
    /// Trials whose goal held.
    pub successes: usize,
    /// successes / trials (0 for no trials).
    pub success_rate: f64,
    /// Lower end of the Wilson 95 % interval.
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
    /// Mean gripper path length over all trials, m.
    pub mean_motion_m: f64,
    /// Mean robot time over all trials, s.
    pub mean_robot_time_s: f64,
    /// Closed loop: the fraction of its links after which the belief's most
    /// likely node was the true one, over all trials (None: no links).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub localisation: Option<f64>,
    /// Failed trials by cause.
    pub failures: BTreeMap<String, usize>,
}

/// A sweep's `sweep.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    /// [`SWEEP_FORMAT`].
    pub format: String,
    /// What was swept.
    pub settings: Settings,
    /// The shard these results are (None: the whole sweep).
    pub shard: Option<Shard>,
    /// One cell per strategy and level, strategies outermost.
    pub results: Vec<Cell>,
    /// One record per trial run, in unit order.
    pub records: Vec<TrialRecord>,
}

/// The unit-order key of a record of `settings`.
fn order(settings: &Settings, r: &TrialRecord) -> (usize, usize, usize) {
    let s = settings.strategies.iter().position(|&k| k == r.strategy).unwrap_or(usize::MAX);
    (s, r.level_index, r.trial)
}

/// The cells of `records` (any order), strategies outermost, then levels,
/// as `settings` lists them; sums in unit order.
pub fn cells(settings: &Settings, records: &[TrialRecord]) -> Vec<Cell> {
    let mut sorted: Vec<&TrialRecord> = records.iter().collect();
    sorted.sort_by_key(|r| order(settings, r));
    let mut out = Vec::new();
    for &strategy in &settings.strategies {
        for (li, &level) in settings.levels.iter().enumerate() {
            let of: Vec<&&TrialRecord> =
                sorted.iter().filter(|r| r.strategy == strategy && r.level_index == li).collect();
            let n = of.len();
            let successes = of.iter().filter(|r| r.success).count();
            let mut failures = BTreeMap::new();
            for r in of.iter().filter(|r| !r.success) {
                let cause = r.failure.clone().unwrap_or_else(|| "unknown".into());
                *failures.entry(cause).or_insert(0) += 1;
            }
            let mean = |f: fn(&TrialRecord) -> f64| {
                if n == 0 {
                    0.0
                } else {
                    of.iter().map(|r| f(r)).sum::<f64>() / n as f64
                }
            };
            let (ci_low, ci_high) = wilson_interval(successes, n, Z95);
            let located = of.iter().fold(Localisation::default(), |a, r| a + r.localisation);
            out.push(Cell {
                strategy,
                level,
                trials: n,
                successes,
                success_rate: if n == 0 { 0.0 } else { successes as f64 / n as f64 },
                ci_low,
                ci_high,
                mean_motion_m: mean(|r| r.motion_m),
                mean_robot_time_s: mean(|r| r.robot_time_s),
                localisation: (located.links > 0).then(|| located.located as f64 / located.links as f64),
                failures,
            });
        }
    }
    out
}

impl SweepReport {
    /// The report of `records` (any order) of `settings` and `shard`.
    pub fn new(settings: Settings, shard: Option<Shard>, mut records: Vec<TrialRecord>) -> Self {
        records.sort_by_key(|r| order(&settings, r));
        let results = cells(&settings, &records);
        SweepReport { format: SWEEP_FORMAT.to_string(), settings, shard, results, records }
    }

    /// `sweep.json`'s text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// `sweep.csv`'s text: the cells.
    pub fn cells_csv(&self) -> String {
        let mut o = String::from(
            "strategy,level,trials,successes,success_rate,ci_low,ci_high,mean_motion_m,mean_robot_time_s,localisation,failures\n",
        );
        for c in &self.results {
            let _ = writeln!(
                o,
                "{},{},{},{},{},{},{},{},{},{},{}",
                c.strategy,
                c.level,
                c.trials,
                c.successes,
                c.success_rate,
                c.ci_low,
                c.ci_high,
                c.mean_motion_m,
                c.mean_robot_time_s,
                c.localisation.map_or(String::new(), |x| x.to_string()),
                failures_text(&c.failures, ";", "=")
            );
        }
        o
    }

    /// `trials.csv`'s text: the records.
    pub fn records_csv(&self) -> String {
        let mut o = String::from(
            "strategy,level_index,level,trial,seed,success,failure,motion_m,robot_time_s,located,links\n",
        );
        for r in &self.records {
            let _ = writeln!(
                o,
                "{},{},{},{},{},{},{},{},{},{},{}",
                r.strategy,
                r.level_index,
                r.level,
                r.trial,
                r.seed,
                r.success,
                r.failure.as_deref().unwrap_or(""),
                r.motion_m,
                r.robot_time_s,
                r.localisation.located,
                r.localisation.links
            );
        }
        o
    }

    /// The cells as a table for people.
    pub fn table(&self) -> String {
        let s = &self.settings;
        let mut o = String::new();
        let _ = write!(
            o,
            "sweep of {} task {}: {} x {} levels x {} trials, seed {}",
            s.scene,
            s.task,
            s.strategies.iter().map(|k| k.name()).collect::<Vec<_>>().join(", "),
            s.levels.len(),
            s.trials,
            s.seed
        );
        if let Some(shard) = self.shard {
            let _ = write!(
                o,
                "; shard {shard} ({} of the trials; merge the shards for the whole)",
                self.records.len()
            );
        }
        o.push_str("\n\n| strategy | level | trials | successes | rate | Wilson 95 % | mean motion m | mean robot s | localised | failures by cause |\n");
        o.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
        for c in &self.results {
            let causes = failures_text(&c.failures, ", ", ": ");
            let _ = writeln!(
                o,
                "| {} | {} | {} | {} | {:.2} | [{:.2}, {:.2}] | {:.3} | {:.1} | {} | {} |",
                c.strategy,
                c.level,
                c.trials,
                c.successes,
                c.success_rate,
                c.ci_low,
                c.ci_high,
                c.mean_motion_m,
                c.mean_robot_time_s,
                c.localisation.map_or("-".into(), |x| format!("{x:.2}")),
                if causes.is_empty() { "-".into() } else { causes }
            );
        }
        o
    }

    /// Checks the report read from `file`: its format, every record
    /// against the settings, and the cells against a recount.
    pub fn validate(&self, file: &str) -> Result<(), SweepError> {
        let bad =
            |field: String, problem: String| SweepError::Merge { file: file.to_string(), field, problem };
        if self.format != SWEEP_FORMAT {
            return Err(bad(
                "format".into(),
                format!("{:?}, this dlonet reads {SWEEP_FORMAT:?}", self.format),
            ));
        }
        let s = &self.settings;
        for (i, r) in self.records.iter().enumerate() {
            let at = |f: &str| format!("records[{i}].{f}");
            if !s.strategies.contains(&r.strategy) {
                return Err(bad(at("strategy"), format!("{} is not among settings.strategies", r.strategy)));
            }
            if s.levels.get(r.level_index).is_none_or(|l| l.to_bits() != r.level.to_bits()) {
                return Err(bad(
                    at("level"),
                    format!("level {} (index {}) is not in settings.levels", r.level, r.level_index),
                ));
            }
            if r.trial >= s.trials {
                return Err(bad(at("trial"), format!("{} of {} trials", r.trial, s.trials)));
            }
            if r.success == r.failure.is_some() {
                return Err(bad(at("failure"), "a failure cause exactly when the trial failed".into()));
            }
            if !(r.motion_m.is_finite() && r.robot_time_s.is_finite()) {
                return Err(bad(at("motion_m"), "finite motion and robot time".into()));
            }
        }
        if self.results != cells(s, &self.records) {
            return Err(bad(
                "results".into(),
                "differ from a recount of records; the file was changed".into(),
            ));
        }
        Ok(())
    }
}

/// `cause=count` pairs.
fn failures_text(f: &BTreeMap<String, usize>, sep: &str, eq: &str) -> String {
    f.iter().map(|(c, k)| format!("{c}{eq}{k}")).collect::<Vec<_>>().join(sep)
}

/// Writes `report` and `timing` into `dir` (created if need be), each file
/// atomically: the paths written.
pub fn write_dir(
    dir: &Path,
    report: &SweepReport,
    timing: &serde_json::Value,
) -> Result<Vec<String>, SweepError> {
    let err = |p: &Path| {
        let path = p.display().to_string();
        move |source| SweepError::Write { path, source }
    };
    std::fs::create_dir_all(dir).map_err(err(dir))?;
    let files = [
        ("sweep.json", report.to_json()),
        ("sweep.csv", report.cells_csv()),
        ("trials.csv", report.records_csv()),
        ("timing.json", serde_json::to_string_pretty(timing).unwrap_or_default() + "\n"),
    ];
    let mut written = Vec::new();
    for (name, text) in files {
        let p = dir.join(name);
        crate::io::write_atomic(&p, text.as_bytes()).map_err(err(&p))?;
        written.push(p.display().to_string());
    }
    Ok(written)
}

/// Reads and checks `dir/sweep.json`, and `dir/timing.json` when there.
pub fn read_dir(dir: &Path) -> Result<(SweepReport, Option<serde_json::Value>), SweepError> {
    let path = dir.join("sweep.json");
    let file = path.display().to_string();
    let text =
        std::fs::read_to_string(&path).map_err(|source| SweepError::Read { file: file.clone(), source })?;
    let report: SweepReport = serde_json::from_str(&text).map_err(|e| SweepError::Parse {
        file: file.clone(),
        line: e.line(),
        column: e.column(),
        what: e.to_string(),
    })?;
    report.validate(&file)?;
    let timing =
        std::fs::read_to_string(dir.join("timing.json")).ok().and_then(|t| serde_json::from_str(&t).ok());
    Ok((report, timing))
}

/// The first setting in which `b` (read from `file`) differs from `a`
/// (read from `first`), in the order of [`Settings`]' fields, as a merge
/// error naming it.
fn compare_settings(a: &Settings, first: &str, b: &Settings, file: &str) -> Result<(), SweepError> {
    use serde_json::json;
    let fields = [
        ("scene", json!(a.scene), json!(b.scene)),
        ("scene_hash", json!(a.scene_hash), json!(b.scene_hash)),
        ("cable_hash", json!(a.cable_hash), json!(b.cable_hash)),
        ("task", json!(a.task), json!(b.task)),
        ("strategies", json!(a.strategies), json!(b.strategies)),
        ("levels", json!(a.levels), json!(b.levels)),
        ("trials", json!(a.trials), json!(b.trials)),
        ("seed", json!(a.seed), json!(b.seed)),
        ("program_hash", json!(a.program_hash), json!(b.program_hash)),
        ("net", json!(a.net), json!(b.net)),
    ];
    match fields.into_iter().find(|(_, x, y)| x != y) {
        None => Ok(()),
        Some((key, x, y)) => Err(SweepError::Merge {
            file: file.to_string(),
            field: format!("settings.{key}"),
            problem: format!("{y}, but {first} has {x}: only runs of one sweep merge"),
        }),
    }
}

/// Merges the sweeps `inputs` (each with the file it was read from) into
/// the whole sweep: equal settings, every trial exactly once, the same
/// seed for a (level, trial) everywhere.
pub fn merge(inputs: &[(String, SweepReport)]) -> Result<SweepReport, SweepError> {
    let Some((first, base)) = inputs.first() else {
        return Err(SweepError::Argument {
            name: "DIR",
            value: "(none)".into(),
            expected: "at least one sweep folder".into(),
        });
    };
    let settings = &base.settings;
    let mut seen: BTreeMap<(usize, usize, usize), &str> = BTreeMap::new();
    let mut seeds: BTreeMap<(usize, usize), (u64, &str)> = BTreeMap::new();
    let mut records = Vec::new();
    for (file, report) in inputs {
        compare_settings(settings, first, &report.settings, file)?;
        for (i, r) in report.records.iter().enumerate() {
            let bad = |field: &str, problem: String| SweepError::Merge {
                file: file.clone(),
                field: format!("records[{i}].{field}"),
                problem,
            };
            let key = order(settings, r);
            if let Some(other) = seen.insert(key, file) {
                return Err(bad(
                    "trial",
                    format!(
                        "trial {} of {} at level {} is also in {other}: overlapping shards",
                        r.trial, r.strategy, r.level
                    ),
                ));
            }
            let (seed, from) = *seeds.entry((r.level_index, r.trial)).or_insert((r.seed, file));
            if seed != r.seed {
                return Err(bad(
                    "seed",
                    format!("{}, but {from} ran this level and trial with seed {seed}", r.seed),
                ));
            }
            records.push(r.clone());
        }
    }
    let want = settings.strategies.len() * settings.levels.len() * settings.trials;
    if records.len() != want {
        let missing = settings.strategies.iter().enumerate().find_map(|(s, k)| {
            (0..settings.levels.len())
                .flat_map(|l| (0..settings.trials).map(move |t| (l, t)))
                .find(|&(l, t)| !seen.contains_key(&(s, l, t)))
                .map(|(l, t)| format!("trial {t} of {k} at level {}", settings.levels[l]))
        });
        return Err(SweepError::Merge {
            file: first.clone(),
            field: "records".into(),
            problem: format!(
                "{} of {want} trials in the inputs; missing {}: is a shard missing?",
                records.len(),
                missing.unwrap_or_default()
            ),
        });
    }
    Ok(SweepReport::new(settings.clone(), None, records))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> Settings {
        Settings {
            scene: "s".into(),
            scene_hash: "0".into(),
            cable_hash: "0".into(),
            task: "A".into(),
            strategies: vec![Strategy::OpenLoop, Strategy::NetPath],
            levels: vec![0.5, 1.0],
            trials: 2,
            seed: 1,
            program_hash: None,
            net: None,
        }
    }

    fn record(
        strategy: Strategy,
        level_index: usize,
        trial: usize,
        success: bool,
        motion: f64,
    ) -> TrialRecord {
        TrialRecord {
            strategy,
            level_index,
            level: [0.5, 1.0][level_index],
            trial,
            seed: (level_index * 10 + trial) as u64,
            success,
            failure: (!success).then(|| "goal_not_reached".to_string()),
            motion_m: motion,
            robot_time_s: motion * 50.0,
            localisation: Localisation { located: trial, links: 2 * trial },
            fit: None,
            explored: None,
        }
    }

    #[test]
    fn cells_count_and_average_by_hand() {
        let r = vec![
            record(Strategy::NetPath, 1, 1, false, 0.3),
            record(Strategy::OpenLoop, 0, 0, true, 0.1),
            record(Strategy::OpenLoop, 0, 1, false, 0.2),
        ];
        let c = cells(&settings(), &r);
        assert_eq!(c.len(), 4);
        assert_eq!((c[0].strategy, c[0].level, c[0].trials, c[0].successes), (Strategy::OpenLoop, 0.5, 2, 1));
        assert!((c[0].mean_motion_m - 0.15).abs() < 1e-15);
        // Trials 0 and 1: 0 + 1 of 0 + 2 links; trial 1 alone of net-path
        // at level 1: 1 of 2; no links, no figure.
        assert_eq!((c[0].localisation, c[3].localisation), (Some(0.5), Some(0.5)));
        let none = record(Strategy::OpenLoop, 0, 0, true, 0.1);
        assert_eq!(cells(&settings(), &[none])[0].localisation, None);
        assert_eq!(c[0].failures["goal_not_reached"], 1);
        assert_eq!((c[1].trials, c[1].success_rate, c[1].ci_low, c[1].ci_high), (0, 0.0, 0.0, 1.0));
        assert_eq!((c[3].strategy, c[3].level, c[3].trials, c[3].successes), (Strategy::NetPath, 1.0, 1, 0));
    }

    #[test]
    fn merge_refuses_overlaps_gaps_and_other_settings() {
        let all: Vec<TrialRecord> = [Strategy::OpenLoop, Strategy::NetPath]
            .into_iter()
            .flat_map(|s| (0..2).flat_map(move |l| (0..2).map(move |t| record(s, l, t, t == 0, 0.1))))
            .collect();
        let whole = SweepReport::new(settings(), None, all.clone());
        let a = SweepReport::new(settings(), Some(Shard { index: 1, count: 2 }), all[..5].to_vec());
        let b = SweepReport::new(settings(), Some(Shard { index: 2, count: 2 }), all[5..].to_vec());
        let m = merge(&[("b".into(), b.clone()), ("a".into(), a.clone())]).unwrap();
        assert_eq!(m.to_json(), whole.to_json());
        let e = merge(&[("a".into(), a.clone())]).unwrap_err().to_string();
        assert!(
            e.contains("records") && e.contains("5 of 8") && e.contains("trial 1 of net-path at level 0.5"),
            "{e}"
        );
        let e = merge(&[("a".into(), a.clone()), ("a2".into(), a.clone())]).unwrap_err().to_string();
        assert!(e.starts_with("a2: records[0].trial") && e.contains("also in a"), "{e}");
        let mut other = b.clone();
        other.settings.task = "B".into();
        let e = merge(&[("a".into(), a), ("b".into(), other)]).unwrap_err().to_string();
        assert!(e.starts_with("b: settings.task: \"B\", but a has \"A\""), "{e}");
    }
}
