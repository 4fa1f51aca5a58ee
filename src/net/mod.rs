//! The net of reachable contact situations (DESIGN §9): an abstract Markov
//! decision process over contact situations, estimated by simulation from
//! the CAD model.
//!
//! A [`Net`] is immutable once built. Its parts:
//! - [`Node`]: the task-relevant part of a contact situation (gripper to
//!   manipulated end, as Fig. 7 writes it) in a [`Region`]: where one
//!   situation occurs in geometrically distinct places. The rule: the
//!   region is the named hole whose bore holds the manipulated end, or
//!   whose mouth it is at, or open space. `V_S/F1` in front of the wall,
//!   at bore A's mouth and on the bore's floor are then three nodes, as
//!   DESIGN §9 asks, and the rule needs nothing but the scene's own holes
//!   and the cable's radius (no grid size to tune). A node keeps
//!   the [`Particle`]s that reached it, so that uncertainty is carried
//!   forward along the net, never re-sampled at a node.
//! - [`Link`]: a motion (a program step, so that a path of the net is a
//!   program `exec` runs) applied to every particle of its source node, and
//!   what came of it: [`Outcome`]s over nodes with the wrench at the stop
//!   and the distance travelled, [`Risks`], and the success toward the
//!   intended target with its Wilson interval.
//!
//! [`mod@file`] writes and reads nets with their format version and the
//! fingerprints of the scene and cable they were built for.

pub mod align;
pub mod approach;
pub mod build;
pub mod candidates;
pub mod file;
pub mod key;
pub mod path;
pub mod recognition;

use serde::{Deserialize, Serialize};

use crate::contact::TransitionClass;
use crate::pbd::{PoseRecord, ProgramStep};

pub use file::{load, save, NetError, NET_FORMAT};

/// Where a node's situation occurs (see the module docs for the rule).
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Region {
    /// Outside every named hole's bore.
    Open,
    /// Inside the bore of the named hole.
    InHole(String),
    /// At the named hole's mouth: outside the bore, less than a cable
    /// diameter in front of the opening's plane, within the opening's
    /// outline (a cable radius of slack about it). An end there and one
    /// out on the same face are in one contact situation, but in
    /// different states: a slide from the mouth enters the bore, one from
    /// out on the face meets the face's edges. In one node, each state's
    /// motions are weighed by the other's particles: on paper_block A,
    /// nets built with two other seeds put the ends a slide along E14b
    /// brought to bore A's mouth in with the ends a descent from the
    /// start left on the floor, and the closed loop on them succeeded in
    /// 0.285 and 0.275 of 200 trials; apart, 0.725 and 0.42.
    Mouth(String),
}

/// One sampled world carried through the net: the perturbation's seed,
/// the cable's state and the gripper pose where it reached a node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Particle {
    /// Seed of the world's perturbation (`exec::SceneSource::perturbed_world`).
    pub seed: u64,
    /// Cable node positions, m (world frame).
    pub nodes: Vec<[f64; 3]>,
    /// Gripper pose.
    pub gripper: PoseRecord,
}

/// A node of the net.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// The manipulated part of the situation, the paper's notation.
    pub situation: String,
    /// Where it occurs.
    pub region: Region,
    /// Whether the cable is pressed into its contacts
    /// ([`key::pressed`]): the same situation with a preload is another
    /// node, since the next motion starts from another state.
    pub pressed: bool,
    /// Whether the task's goal holds here (for every particle).
    pub goal: bool,
    /// The gripper's turn from the task's start orientation, a rotation
    /// vector in whole degrees ([`key::turn_of`]; zero when it holds the
    /// start orientation): the same situation at another orientation is
    /// another node.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub turn_deg: [i32; 3],
    /// Links from the start to here on the way in its particles came.
    pub depth: usize,
    /// The link whose particles the node holds: its most probable way in
    /// when it was expanded (None: the start).
    pub via: Option<usize>,
    /// The particles that reached it.
    pub particles: Vec<Particle>,
}

fn is_zero(v: &[i32; 3]) -> bool {
    *v == [0; 3]
}

/// What one outcome of a link looked like to the sensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The node reached (index into [`Net::nodes`]).
    pub target: usize,
    /// Particles that reached it.
    pub count: usize,
    /// Mean gripper wrench at the stop `[fx, fy, fz, tx, ty, tz]`, N and N m
    /// (gripper frame).
    pub wrench_mean: [f64; 6],
    /// Its covariance (row-major 6 x 6), N^2, N^2 m, N^2 m^2.
    pub wrench_covariance: Vec<f64>,
    /// Mean distance travelled, m.
    pub distance_mean: f64,
    /// Its standard deviation, m.
    pub distance_sd: f64,
    /// Where the gripper stood at the stop (None in nets built before it
    /// was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gripper: Option<Stand>,
}

/// Where the particles of an outcome had the gripper at the stop: the
/// mean of their gripper positions (world frame of the nominal scene, as
/// every pose of the net) and its covariance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stand {
    /// Mean position, m.
    pub mean: [f64; 3],
    /// Its covariance (row-major 3 x 3), m^2.
    pub covariance: [f64; 9],
}

impl Stand {
    /// The mean and covariance of `at` (m).
    pub fn of(at: &[[f64; 3]]) -> Stand {
        let (mean, cov) = build::moments(at);
        let mut covariance = [0.0; 9];
        covariance.copy_from_slice(&cov);
        Stand { mean, covariance }
    }
}

/// Particles a link lost to each risk.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Risks {
    /// The force guard tripped.
    pub force_limit: usize,
    /// The gripper sphere touched the environment.
    pub gripper_collision: usize,
    /// The manipulated end left every contact and every node of the net.
    pub cable_lost: usize,
    /// The simulator found no equilibrium.
    pub simulation_failed: usize,
}

/// A link of the net.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Link {
    /// The source node (index into [`Net::nodes`]).
    pub source: usize,
    /// The motion, as a program step (its `situation` is the intended
    /// target's, its `transition` the intended class).
    pub step: ProgramStep,
    /// The press after the motion, once it reached its feature (a transfer
    /// on along its direction; see [`crate::exec::motion`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub press: Option<ProgramStep>,
    /// The features the motion aims at, by name, several separated by `/`
    /// (None: a retreat or the release).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aim: Option<String>,
    /// The node the motion aims at (None: exploratory, any change).
    pub intended: Option<usize>,
    /// The transition class observed most often.
    pub class: Option<TransitionClass>,
    /// Particles the motion was applied to.
    pub trials: usize,
    /// What came of them, by node reached.
    pub outcomes: Vec<Outcome>,
    /// Particles lost to each risk.
    pub risks: Risks,
    /// Particles that reached the intended target.
    pub successes: usize,
    /// Wilson 95 % interval of the success probability.
    pub success_interval: [f64; 2],
    /// Which signal tells the intended outcome from the others, and by what
    /// margin ([`recognition`]; None: nothing to tell apart).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recognition: Option<recognition::Recognition>,
}

/// How a net was built.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuildParams {
    /// Particles per node (K).
    pub samples: usize,
    /// Uncertainty level X.
    pub level: f64,
    /// Seed of the build (particle seeds derive from it).
    pub seed: u64,
    /// Node budget: nodes expanded at most.
    pub max_nodes: usize,
    /// Depth budget (links from the start).
    pub max_depth: usize,
}

/// What a net file says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetHeader {
    /// [`NET_FORMAT`].
    pub format: String,
    /// The scene's name.
    pub scene: String,
    /// The task's name.
    pub task: String,
    /// Fingerprint of the scene's geometry, tasks and uncertainty model
    /// ([`file::scene_fingerprint`]), 16 hex digits.
    pub scene_hash: String,
    /// Fingerprint of the cable ([`file::cable_fingerprint`]).
    pub cable_hash: String,
    /// How it was built.
    pub build: BuildParams,
}

/// A built net: immutable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Net {
    /// What it is for and how it was built.
    pub header: NetHeader,
    /// Index of the start node.
    pub start: usize,
    /// The nodes.
    pub nodes: Vec<Node>,
    /// The links.
    pub links: Vec<Link>,
}

impl Net {
    /// One line on what the net is: scene, task, size, how it was built.
    pub fn title(&self) -> String {
        let h = &self.header;
        format!(
            "net of {} task {}: {} nodes ({} at the goal), {} links; K = {}, level {}, seed {}",
            h.scene,
            h.task,
            self.nodes.len(),
            self.nodes.iter().filter(|n| n.goal).count(),
            self.links.len(),
            h.build.samples,
            h.build.level,
            h.build.seed
        )
    }
}
