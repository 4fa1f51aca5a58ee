//! Trace files of runs: what `dlonet exec --trace` and `dlonet run --trace`
//! write and `dlonet report` reads, one JSON object a line.
//!
//! - The first line is a [`TraceHeader`] under the key `header`: the
//!   format, the scene's name and fingerprints (as nets carry them,
//!   [`crate::net::file::scene_fingerprint`]), the strategy, task, level
//!   and seed, and the rigid motion of the run's environment, so that a
//!   reader can draw the world the run happened in and refuse a trace of
//!   another scene.
//! - Then one [`TraceStep`] a step: the cable's nodes (world frame, m), the
//!   gripper pose, the wrench (N, N m), the situation; the closed loop adds
//!   the chosen link and the belief, the open loop the program's expected
//!   situation and the observed transition class.
//! - The last line is a [`TraceEnd`] under the key `end`: whether the goal
//!   holds and why not. A trace without it was cut short.

use serde::{Deserialize, Serialize};

use super::open_loop::StepRecord;
use super::perturb::{PerturbError, PerturbedWorld, SceneSource};
use crate::contact::ContactSituation;
use crate::pbd::{PoseRecord, ProgramStep};
use crate::sim::Wrench;

/// The format tag of the header line.
pub const TRACE_FORMAT: &str = "dlonet-trace-1";

/// The first line of a trace.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceHeader {
    /// [`TRACE_FORMAT`].
    pub format: String,
    /// The scene's name.
    pub scene: String,
    /// The scene file the run loaded, as given on its command line.
    pub scene_file: String,
    /// The scene's fingerprint ([`crate::net::file::scene_fingerprint`]).
    pub scene_hash: String,
    /// The nominal cable's fingerprint ([`crate::net::file::cable_fingerprint`]).
    pub cable_hash: String,
    /// The task's name.
    pub task: String,
    /// `open_loop` or `closed_loop`.
    pub strategy: String,
    /// The program or net file that drove the run.
    pub driver: String,
    /// The uncertainty level.
    pub level: f64,
    /// The seed of the world (and of the sensors' noise).
    pub seed: u64,
    /// The rigid motion of the environment in this world (scene file frame
    /// to world, m).
    pub environment: PoseRecord,
}

impl TraceHeader {
    /// The header of a run of `task` by `strategy` (driven by the file
    /// `driver`) in the world of (`level`, `seed`) of `source`, loaded from
    /// `scene_file`.
    pub fn new(
        source: &SceneSource,
        scene_file: &str,
        task: &str,
        strategy: &str,
        driver: &str,
        level: f64,
        seed: u64,
    ) -> Result<Self, PerturbError> {
        let scene = source.nominal();
        let environment = source.sample(level, seed)?.environment();
        Ok(TraceHeader {
            format: TRACE_FORMAT.to_string(),
            scene: scene.name().to_string(),
            scene_file: scene_file.to_string(),
            scene_hash: crate::net::file::scene_fingerprint(scene),
            cable_hash: crate::net::file::cable_fingerprint(scene.cable()),
            task: task.to_string(),
            strategy: strategy.to_string(),
            driver: driver.to_string(),
            level,
            seed,
            environment: PoseRecord::from_isometry(&environment),
        })
    }
}

/// A node of the belief after a step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceBelief {
    /// The node's index in the net.
    pub node: usize,
    /// Its situation, paper notation.
    pub situation: String,
    /// Its probability.
    pub probability: f64,
}

/// One step of a run, as the world was after it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceStep {
    /// Position in the run.
    pub step: usize,
    /// `link` or `recovery` (closed loop), the program command (open loop).
    pub kind: String,
    /// The net's link run (closed loop only).
    #[serde(default)]
    pub link: Option<usize>,
    /// The motion in words.
    pub motion: String,
    /// How the step ended (`ok`, a stop reason, a failure cause).
    pub status: String,
    /// The cable's nodes, V_S to V_E, world frame, m.
    pub cable_nodes: Vec<[f64; 3]>,
    /// The gripper pose, world frame.
    pub gripper: PoseRecord,
    /// The wrench the robot read: force (N) then torque (N m).
    pub wrench: [f64; 6],
    /// The simulated wrench before sensor noise (closed loop only).
    #[serde(default)]
    pub true_wrench: Option<[f64; 6]>,
    /// The most likely nodes after the step (closed loop only).
    #[serde(default)]
    pub belief: Vec<TraceBelief>,
    /// The belief's mass outside the net (closed loop only).
    #[serde(default)]
    pub outside: Option<f64>,
    /// The belief's entropy, bits (closed loop only).
    #[serde(default)]
    pub entropy_bits: Option<f64>,
    /// The true node (closed loop only; None also outside the net).
    #[serde(default)]
    pub true_node: Option<usize>,
    /// The situation (gripper to manipulated end) after the step, paper
    /// notation.
    pub true_situation: String,
    /// The program's target situation (open loop only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expected_situation: Option<String>,
    /// The class of the transition observed (open loop only; the report
    /// derives it for the closed loop).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transition: Option<String>,
}

/// The last line of a trace.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceEnd {
    /// Whether the task's goal holds at the end.
    pub success: bool,
    /// Why not, in words or snake_case.
    pub failure: Option<String>,
    /// The contact situation at the end (ASCII or paper notation).
    pub final_situation: String,
    /// Steps run.
    pub steps: usize,
}

/// A wrench as six numbers: force (N) then torque (N m).
pub fn wrench_array(w: &Wrench) -> [f64; 6] {
    [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]
}

/// The paper's notation of a situation written either way (the text itself
/// when it does not parse).
pub fn paper_notation(text: &str) -> String {
    text.parse::<ContactSituation>().map_or_else(|_| text.to_string(), |s| s.to_string())
}

impl TraceStep {
    /// The trace line of an open-loop program step `step` that did `record`
    /// and left the world `pw`; `wrench` is the last wrench measured (a
    /// `nop` measures none of its own).
    pub fn open_loop(pw: &PerturbedWorld, step: &ProgramStep, record: &StepRecord, wrench: [f64; 6]) -> Self {
        let kind = serde_json::to_value(record.command).ok().and_then(|v| v.as_str().map(str::to_string));
        TraceStep {
            step: record.index,
            kind: kind.unwrap_or_default(),
            link: None,
            motion: step.direction_words.clone(),
            status: record.status.clone(),
            cable_nodes: pw.world.state.nodes.iter().map(|v| [v.x, v.y, v.z]).collect(),
            gripper: PoseRecord::from_isometry(&pw.gripper_pose()),
            wrench: record.wrench_after.as_ref().map_or(wrench, wrench_array),
            true_wrench: None,
            belief: Vec::new(),
            outside: None,
            entropy_bits: None,
            true_node: None,
            true_situation: paper_notation(&record.observed_situation),
            expected_situation: Some(paper_notation(&record.expected_situation)),
            transition: record.observed_transition.map(|t| t.as_str().to_string()),
        }
    }
}

/// A whole trace as text: the header, the steps and the end, one JSON line
/// each, the last one ending in a newline.
pub fn trace_text(header: &TraceHeader, steps: &[String], end: &TraceEnd) -> String {
    let line = |key: &str, v: serde_json::Value| serde_json::json!({ key: v }).to_string();
    let mut lines = vec![line("header", serde_json::to_value(header).unwrap_or_default())];
    lines.extend(steps.iter().cloned());
    lines.push(line("end", serde_json::to_value(end).unwrap_or_default()));
    let mut text = lines.join("\n");
    text.push('\n');
    text
}
