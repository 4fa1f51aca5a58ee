//! What a sweep's trial runs: the strategies, and the per-trial result.
//!
//! A [`Strategy`] is named on the command line; [`prepare`] loads and
//! checks once what it needs (a program, a net) and gives a [`Trial`]: a
//! function of (world source, level, seed) to a [`TrialResult`], run once
//! per trial from any thread.
//!
//! - `open-loop`: the task's taught program, run by
//!   [`crate::exec::run_program`] in the perturbed world of the seed;
//! - `net-path`: the open-loop program of the net's most reliable path
//!   ([`crate::net::path::best_path`], [`crate::net::path::to_program`]),
//!   run the same way;
//! - `net`: the closed loop on the net. Its engine plugs in as one
//!   function of the [`ClosedLoopFn`] signature, set in [`CLOSED_LOOP`]:
//!   [`crate::navigate::closed_loop`] (belief, QMDP on the net's values,
//!   retreat recovery; the situation observer off). With [`CLOSED_LOOP`]
//!   None, `--strategies net` is refused as not available (exit 2);
//! - `net-observed`: the same with the situation observer on
//!   ([`crate::navigate::closed_loop_observed`], [`CLOSED_LOOP_OBSERVED`]).
//! - `spiral`: blind Archimedean spiral search about the nominal hole, the
//!   end pressed on its face ([`crate::explore::search_trial`]; no net);
//! - `explore`: the closed loop with its exploration hook on
//!   ([`crate::navigate::closed_loop_explore`]): where the policy's value
//!   at the start is below [`crate::explore::EXPLORE_BELOW`], the robot
//!   probes the face, fits the environment's pose and inserts
//!   ([`crate::explore`]). Its records carry the fit's error.

use std::path::Path;
use std::str::FromStr;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::exec::{run_program, ExecOptions, ExecReport, FailureCause, SceneSource};
use crate::net::Net;
use crate::pbd::Program;

/// A strategy of a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// The task's taught program, open loop.
    OpenLoop,
    /// The net's most reliable path as a program, open loop.
    NetPath,
    /// The closed loop on the net.
    Net,
    /// The closed loop on the net with the situation observer on.
    NetObserved,
    /// Blind Archimedean spiral search about the nominal hole (no net).
    Spiral,
    /// The closed loop on the net, exploring where the net has no usable
    /// route ([`crate::explore::EXPLORE_BELOW`]).
    Explore,
}

/// Every strategy, in the order errors list them.
pub const STRATEGIES: [Strategy; 6] = [
    Strategy::OpenLoop,
    Strategy::NetPath,
    Strategy::Net,
    Strategy::NetObserved,
    Strategy::Spiral,
    Strategy::Explore,
];

impl Strategy {
    /// The name on the command line and in results.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::OpenLoop => "open-loop",
            Strategy::NetPath => "net-path",
            Strategy::Net => "net",
            Strategy::NetObserved => "net-observed",
            Strategy::Spiral => "spiral",
            Strategy::Explore => "explore",
        }
    }

    /// Whether it needs `--net`.
    pub fn needs_net(self) -> bool {
        matches!(self, Strategy::NetPath | Strategy::Net | Strategy::NetObserved | Strategy::Explore)
    }
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Strategy {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        STRATEGIES.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            let names: Vec<&str> = STRATEGIES.iter().map(|k| k.name()).collect();
            format!("one of {}, found {s:?}", names.join(", "))
        })
    }
}

/// What one trial came to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// Whether the task's goal holds at the end.
    pub success: bool,
    /// Why not (None on success): a stable snake_case name, for the open
    /// loop [`FailureCause`]'s (`transition_not_observed`, ...); a strategy
    /// with causes of its own names them the same way.
    pub failure: Option<String>,
    /// Length of the gripper's path, m.
    pub motion_m: f64,
    /// Modelled robot time, s ([`crate::exec::ROBOT_SPEED`]).
    pub robot_time_s: f64,
    /// Wall time of the trial, s: machine-dependent, never written where
    /// results are compared byte for byte (only to `timing.json`).
    #[serde(skip)]
    pub wall_s: f64,
    /// Closed loop: the links after which the belief's most likely node
    /// was the true one, and the links run (0 and 0 open loop).
    #[serde(default)]
    pub localisation: Localisation,
    /// The pose fit's error against the world's sampled pose, when the
    /// trial fitted one (exploration, [`crate::explore`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitErrorRecord>,
    /// Whether the closed loop handed over to exploration (None: a
    /// strategy without the hook).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub explored: Option<bool>,
}

/// How often a closed loop knew where it was: after how many of its
/// links the belief's most likely node was the true node.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Localisation {
    /// Links after which the most likely node was the true one.
    pub located: usize,
    /// Links run.
    pub links: usize,
}

impl std::ops::Add for Localisation {
    type Output = Localisation;
    fn add(self, o: Localisation) -> Localisation {
        Localisation { located: self.located + o.located, links: self.links + o.links }
    }
}

/// A pose fit's error against the true sampled pose (see
/// [`crate::explore::FitError`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitErrorRecord {
    /// Translation error in the probed face's plane, mm.
    pub translation_mm: f64,
    /// Yaw error, degrees.
    pub yaw_deg: f64,
    /// Translation error of the hole relative to where the end hangs, mm.
    pub end_relative_mm: f64,
}

/// The stable name of an open-loop failure cause (its serde name).
pub fn cause_name(cause: FailureCause) -> String {
    serde_json::to_value(cause)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| cause.as_str().replace(' ', "_"))
}

impl TrialResult {
    /// The result of an open-loop run.
    pub fn from_exec(r: &ExecReport) -> Self {
        TrialResult {
            success: r.success,
            failure: r.failure.as_ref().map(|f| cause_name(f.cause)),
            motion_m: r.motion_length_m,
            robot_time_s: r.robot_time_s,
            wall_s: r.wall_seconds,
            localisation: Localisation::default(),
            fit: None,
            explored: None,
        }
    }
}

/// Why a trial could not run at all (a failed trial is a [`TrialResult`]).
/// Any error converts into it with `?`.
pub type TrialError = Box<dyn std::error::Error + Send + Sync>;

/// The closed-loop strategy's entry point: one trial in the world of
/// (`level`, `seed`) built from the scene source, steered by the net
/// (loaded and checked against the scene by the sweep).
pub type ClosedLoopFn = fn(&SceneSource, &Net, f64, u64) -> Result<TrialResult, TrialError>;

/// The closed loop, once it exists: set this to `Some(the function)` (one
/// line) and `--strategies net` runs it.
pub const CLOSED_LOOP: Option<ClosedLoopFn> = Some(crate::navigate::closed_loop);

/// The same with the situation observer on (`net-observed`).
pub const CLOSED_LOOP_OBSERVED: Option<ClosedLoopFn> = Some(crate::navigate::closed_loop_observed);

/// The error of `--strategies net` while [`CLOSED_LOOP`] is None.
pub fn not_available() -> super::SweepError {
    super::SweepError::NotAvailable {
        strategy: Strategy::Net.name(),
        why: "the closed loop on the net is not available yet in this build; use open-loop or net-path",
    }
}

/// A strategy ready to run: everything it needs loaded and checked.
pub trait Trial: Sync {
    /// Runs one trial in the world of (`level`, `seed`).
    fn run(&self, source: &SceneSource, level: f64, seed: u64) -> Result<TrialResult, TrialError>;
}

/// An open-loop program (`open-loop`, `net-path`).
struct ProgramTrial {
    program: Program,
    file: String,
    opts: ExecOptions,
}

impl Trial for ProgramTrial {
    fn run(&self, source: &SceneSource, level: f64, seed: u64) -> Result<TrialResult, TrialError> {
        let report = run_program(source, &self.program, &self.file, level, seed, &self.opts)?;
        Ok(TrialResult::from_exec(&report))
    }
}

/// The spiral baseline (`spiral`) of a task.
struct SpiralTrial {
    task: String,
}

impl Trial for SpiralTrial {
    fn run(&self, source: &SceneSource, level: f64, seed: u64) -> Result<TrialResult, TrialError> {
        crate::explore::search_trial(source, &self.task, level, seed, crate::explore::Search::Spiral)
    }
}

/// The closed loop on a net (`net`, `explore`).
struct ClosedLoopTrial {
    net: Arc<Net>,
    run: ClosedLoopFn,
}

impl Trial for ClosedLoopTrial {
    fn run(&self, source: &SceneSource, level: f64, seed: u64) -> Result<TrialResult, TrialError> {
        (self.run)(source, &self.net, level, seed)
    }
}

/// What the strategies of a sweep may need: the open-loop program (read
/// from `file`) and the net (read from `file`, checked against the scene),
/// and the task.
pub struct Inputs<'a> {
    /// The sweep's task, for `spiral`.
    pub task: &'a str,
    /// The taught program and its file, for `open-loop`.
    pub program: Option<(&'a Program, &'a str)>,
    /// The net and its file, for `net-path` and `net`.
    pub net: Option<(&'a Arc<Net>, &'a Path)>,
}

/// Prepares `strategy` for the scene `source` from `inputs`.
pub fn prepare(
    strategy: Strategy,
    source: &SceneSource,
    inputs: &Inputs<'_>,
) -> Result<Box<dyn Trial>, super::SweepError> {
    use super::SweepError;
    let missing_net = || SweepError::Argument {
        name: "--net",
        value: "(none)".into(),
        expected: format!("a net file: strategy {strategy} runs on a net"),
    };
    let opts = ExecOptions::default();
    match strategy {
        Strategy::OpenLoop => {
            let (program, file) = inputs.program.ok_or_else(|| SweepError::Argument {
                name: "--program",
                value: "(none)".into(),
                expected: "a program for strategy open-loop".into(),
            })?;
            Ok(Box::new(ProgramTrial { program: program.clone(), file: file.to_string(), opts }))
        }
        Strategy::NetPath => {
            let (net, file) = inputs.net.ok_or_else(missing_net)?;
            let net_error = |problem: String| SweepError::Net { file: file.display().to_string(), problem };
            let best = crate::net::path::best_path(net)
                .ok_or_else(|| net_error("no path of the net reaches the goal (strategy net-path)".into()))?;
            let program = crate::net::path::to_program(net, source.nominal(), &best).ok_or_else(|| {
                net_error(format!("header.task: the scene has no task {}", net.header.task))
            })?;
            let file = format!("{} (most reliable path)", file.display());
            crate::exec::check_program(source.nominal(), &program, &file, Some(&net.header.task))?;
            Ok(Box::new(ProgramTrial { program, file, opts }))
        }
        Strategy::Net | Strategy::NetObserved => {
            let run = match strategy {
                Strategy::Net => CLOSED_LOOP,
                _ => CLOSED_LOOP_OBSERVED,
            };
            let run = run.ok_or_else(not_available)?;
            let (net, _) = inputs.net.ok_or_else(missing_net)?;
            Ok(Box::new(ClosedLoopTrial { net: Arc::clone(net), run }))
        }
        Strategy::Spiral => Ok(Box::new(SpiralTrial { task: inputs.task.to_string() })),
        Strategy::Explore => {
            let (net, _) = inputs.net.ok_or_else(missing_net)?;
            Ok(Box::new(ClosedLoopTrial { net: Arc::clone(net), run: crate::navigate::closed_loop_explore }))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_listed() {
        for s in STRATEGIES {
            assert_eq!(s.name().parse::<Strategy>(), Ok(s));
            assert_eq!(serde_json::to_value(s).unwrap(), serde_json::json!(s.name()));
        }
        let e = "closed".parse::<Strategy>().unwrap_err();
        assert!(
            e.contains("open-loop, net-path, net, net-observed, spiral, explore") && e.contains("\"closed\""),
            "{e}"
        );
    }

    #[test]
    fn causes_have_snake_case_names() {
        assert_eq!(cause_name(FailureCause::TransitionNotObserved), "transition_not_observed");
        assert_eq!(cause_name(FailureCause::GoalNotReached), "goal_not_reached");
    }
}
