//! Setting a sweep up from its arguments, every input checked before the
//! first trial runs, and running it.
//!
//! Checked, each error naming the argument, file or field (bad input):
//! the strategies (known, available, none twice), the trials (at least
//! one), the levels (finite, >= 0, at most the scene's largest level, none
//! twice), the scene and task, the net (readable, of this scene and task,
//! not stale, with a path to the goal for `net-path`), the open-loop
//! program (readable, of this scene and task).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use serde_json::json;

use super::report::{NetInfo, Settings, SweepReport, TrialRecord};
use super::run::{run_units, units, Shard, Unit};
use super::seeds::{net_seeds, trial_seeds};
use super::strategy::{prepare, Inputs, Strategy, Trial, CLOSED_LOOP};
use super::SweepError;
use crate::exec::SceneSource;
use crate::net::file::{cable_fingerprint, fnv1a, scene_fingerprint};
use crate::net::Net;
use crate::pbd::Program;

/// What a sweep is asked to do (the command line's arguments).
#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    /// The scene file or its folder.
    pub scene: PathBuf,
    /// The task.
    pub task: String,
    /// The strategies, in order.
    pub strategies: Vec<Strategy>,
    /// The uncertainty levels X, in order.
    pub levels: Vec<f64>,
    /// Trials per strategy and level.
    pub trials: usize,
    /// The sweep seed.
    pub seed: u64,
    /// The net (`--net`).
    pub net: Option<PathBuf>,
    /// The open-loop program (default: `program_<task>.json`, the task's
    /// name in lower case, in the scene's folder).
    pub program: Option<PathBuf>,
    /// The shard to run.
    pub shard: Shard,
}

/// A sweep ready to run: inputs loaded and checked, seeds drawn.
pub struct Sweep {
    source: SceneSource,
    settings: Settings,
    trials: Vec<Box<dyn Trial>>,
    seeds: Vec<Vec<u64>>,
    units: Vec<Unit>,
    shard: Shard,
}

fn argument(name: &'static str, value: impl ToString, expected: impl Into<String>) -> SweepError {
    SweepError::Argument { name, value: value.to_string(), expected: expected.into() }
}

/// The default open-loop program of `task` beside the scene `scene`.
pub fn default_program(scene: &Path, task: &str) -> PathBuf {
    let file = crate::scene::scene_file(scene);
    let dir = file.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    dir.join(format!("program_{}.json", task.to_lowercase()))
}

/// The net at `path`, checked against the scene and task.
fn load_net(path: &Path, source: &SceneSource, task: &str) -> Result<Net, SweepError> {
    let file = path.display().to_string();
    let unchecked = crate::net::load(path, None)?;
    let scene = source.nominal();
    let bad = |problem: String| SweepError::Net { file: file.clone(), problem };
    if unchecked.header.scene != scene.name() {
        return Err(bad(format!(
            "header.scene: a net of scene {:?}, the sweep's scene is {:?}",
            unchecked.header.scene,
            scene.name()
        )));
    }
    if unchecked.header.task != task {
        return Err(bad(format!(
            "header.task: a net of task {:?}, the sweep's task (--task) is {task:?}",
            unchecked.header.task
        )));
    }
    Ok(crate::net::load(path, Some(scene))?)
}

fn check_arguments(cfg: &SweepConfig) -> Result<(), SweepError> {
    let names = || cfg.strategies.iter().map(|s| s.name()).collect::<Vec<_>>().join(",");
    if cfg.strategies.is_empty() {
        return Err(argument(
            "--strategies",
            "",
            "at least one of open-loop, net-path, net, net-observed, spiral, explore",
        ));
    }
    for (i, s) in cfg.strategies.iter().enumerate() {
        if cfg.strategies[..i].contains(s) {
            return Err(argument("--strategies", names(), format!("each strategy once ({s} twice)")));
        }
    }
    if cfg.strategies.contains(&Strategy::Net) && CLOSED_LOOP.is_none() {
        return Err(super::strategy::not_available());
    }
    if cfg.trials == 0 {
        return Err(argument("--trials", 0, "at least 1 trial"));
    }
    let levels = || cfg.levels.iter().map(f64::to_string).collect::<Vec<_>>().join(",");
    if cfg.levels.is_empty() {
        return Err(argument("--levels", "", "at least one uncertainty level"));
    }
    for (i, &l) in cfg.levels.iter().enumerate() {
        if !(l.is_finite() && l >= 0.0) {
            return Err(argument(
                "--levels",
                levels(),
                format!("finite uncertainty levels >= 0 (found {l})"),
            ));
        }
        if cfg.levels[..i].contains(&l) {
            return Err(argument("--levels", levels(), format!("each level once ({l} twice)")));
        }
    }
    Ok(())
}

impl Sweep {
    /// Loads and checks everything `cfg` names (see the module docs).
    pub fn new(cfg: &SweepConfig) -> Result<Sweep, SweepError> {
        check_arguments(cfg)?;
        let source = SceneSource::load(&cfg.scene)?;
        let scene = source.nominal();
        if scene.task(&cfg.task).is_none() {
            let names: Vec<&str> = scene.tasks().iter().map(|t| t.name.as_str()).collect();
            return Err(argument(
                "--task",
                &cfg.task,
                format!(
                    "one of the tasks of {} ({})",
                    crate::scene::scene_file(&cfg.scene).display(),
                    names.join(", ")
                ),
            ));
        }
        let (max, why) = source.max_level();
        if let Some(&l) = cfg.levels.iter().find(|&&l| l > max) {
            return Err(argument(
                "--levels",
                l,
                format!("at most {max:.3} for scene {} (beyond, {why})", scene.name()),
            ));
        }
        let net = match &cfg.net {
            Some(p) => Some((Arc::new(load_net(p, &source, &cfg.task)?), p.clone())),
            None => None,
        };
        let program_file = cfg.program.clone().unwrap_or_else(|| default_program(&cfg.scene, &cfg.task));
        let program_name = program_file.display().to_string();
        let program = if cfg.strategies.contains(&Strategy::OpenLoop) {
            let p = Program::load(&program_file)?;
            crate::exec::check_program(scene, &p, &program_name, Some(&cfg.task))?;
            Some(p)
        } else {
            None
        };
        let inputs = Inputs {
            task: &cfg.task,
            program: program.as_ref().map(|p| (p, program_name.as_str())),
            net: net.as_ref().map(|(n, p)| (n, p.as_path())),
        };
        let trials =
            cfg.strategies.iter().map(|&s| prepare(s, &source, &inputs)).collect::<Result<Vec<_>, _>>()?;
        let forbidden = net.as_ref().map_or_else(BTreeSet::new, |(n, _)| net_seeds(n));
        let seeds = trial_seeds(cfg.seed, cfg.levels.len(), cfg.trials, &forbidden);
        let settings = Settings {
            scene: scene.name().to_string(),
            scene_hash: scene_fingerprint(scene),
            cable_hash: cable_fingerprint(scene.cable()),
            task: cfg.task.clone(),
            strategies: cfg.strategies.clone(),
            levels: cfg.levels.clone(),
            trials: cfg.trials,
            seed: cfg.seed,
            program_hash: program.as_ref().map(|p| fnv1a(&serde_json::to_string(p).unwrap_or_default())),
            net: net.as_ref().map(|(n, _)| NetInfo {
                hash: fnv1a(&serde_json::to_string(&**n).unwrap_or_default()),
                build_seed: n.header.build.seed,
                samples: n.header.build.samples,
            }),
        };
        let units = units(cfg.strategies.len(), cfg.levels.len(), cfg.trials, cfg.shard);
        Ok(Sweep { source, settings, trials, seeds, units, shard: cfg.shard })
    }

    /// The trials this shard runs.
    pub fn len(&self) -> usize {
        self.units.len()
    }

    /// Whether this shard runs no trial (more shards than trials).
    pub fn is_empty(&self) -> bool {
        self.units.is_empty()
    }

    /// What is swept.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The trial seeds, `[level index][trial]`.
    pub fn seeds(&self) -> &[Vec<u64>] {
        &self.seeds
    }

    /// Runs the shard's trials in parallel, calling `done` after each: the
    /// report, and the timing (wall times, s; thread count).
    pub fn run(&self, done: &(dyn Fn() + Sync)) -> Result<(SweepReport, serde_json::Value), SweepError> {
        let clock = Instant::now();
        let s = &self.settings;
        let results =
            run_units(&self.source, &s.strategies, &self.trials, &s.levels, &self.seeds, &self.units, done)?;
        let wall = clock.elapsed().as_secs_f64();
        let records = self
            .units
            .iter()
            .zip(&results)
            .map(|(u, r)| {
                TrialRecord::new(
                    s.strategies[u.strategy],
                    u.level,
                    s.levels[u.level],
                    u.trial,
                    self.seeds[u.level][u.trial],
                    r,
                )
            })
            .collect();
        let walls: Vec<serde_json::Value> = self
            .units
            .iter()
            .zip(&results)
            .map(|(u, r)| json!([s.strategies[u.strategy], u.level, u.trial, r.wall_s]))
            .collect();
        let shard = (self.shard != Shard::WHOLE).then_some(self.shard);
        let timing = json!({
            "wall_seconds": wall,
            "threads": rayon::current_num_threads(),
            "shard": shard,
            "trial_wall_seconds": walls,
        });
        Ok((SweepReport::new(s.clone(), shard, records), timing))
    }
}
