//! What a closed-loop trial reports (DESIGN §12 for `run`): each step with
//! the belief beside the truth, and the trial's outcome and cost.

use serde::Serialize;

use crate::skills::SimCounts;

/// A node of a reported belief.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BeliefEntry {
    /// The node's index.
    pub node: usize,
    /// Its situation.
    pub situation: String,
    /// Its probability.
    pub probability: f64,
}

/// One step of a trial: a link run, or a recovery.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepRecord {
    /// Position in the trial.
    pub index: usize,
    /// `link`; `search` (an approach that missed, tried again after it:
    /// [`super::search`]); `recovery` (a retreat to the start), `return`
    /// (to a free node's pose before its link, or beside it for a
    /// search), `seat` (the push before opening) or `expansion` (a detour
    /// found online).
    pub kind: &'static str,
    /// The link run (None: every kind but `link` and `search`).
    pub link: Option<usize>,
    /// The motion in words (command, direction, aim), or what the robot did
    /// instead of a link and why.
    pub motion: String,
    /// The link's QMDP score.
    pub score: f64,
    /// Why the guarded move stopped, or the risk that lost it.
    pub status: String,
    /// Distance the guarded move travelled, m.
    pub distance_m: f64,
    /// Gripper travel of the step, m.
    pub travel_m: f64,
    /// The noisy wrench the robot read.
    pub wrench: [f64; 6],
    /// The observer's report (None: off).
    pub observed_situation: Option<String>,
    /// The true node (None: outside the net).
    pub true_node: Option<usize>,
    /// The true situation (guiding part, as node keys write it).
    pub true_situation: String,
    /// The most likely nodes after the step.
    pub belief: Vec<BeliefEntry>,
    /// The belief's outside mass.
    pub outside: f64,
    /// The belief's entropy, bits.
    pub entropy_bits: f64,
}

/// A trial's report: the keys of DESIGN §12 for `run`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunReport {
    /// The scene's name.
    pub scene: String,
    /// The task's name.
    pub task: String,
    /// The uncertainty level.
    pub level: f64,
    /// The seed.
    pub seed: u64,
    /// Whether the observer was on.
    pub observer: bool,
    /// Whether the goal holds at the end.
    pub success: bool,
    /// Why not (snake_case, see the module docs).
    pub failure: Option<String>,
    /// The contact situation at the end, ASCII notation.
    pub final_situation: String,
    /// The true node at the end (None: outside the net).
    pub final_node: Option<usize>,
    /// The steps.
    pub steps: Vec<StepRecord>,
    /// Recoveries made.
    pub recoveries: usize,
    /// Gripper path length, m.
    pub motion_length_m: f64,
    /// Modelled robot time, s (path length / [`crate::exec::ROBOT_SPEED`]).
    pub robot_time_s: f64,
    /// The simulator's work.
    #[serde(flatten)]
    pub counts: SimCounts,
    /// Wall time, s.
    pub wall_seconds: f64,
    /// The exploration, when the robot explored.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exploration: Option<crate::explore::Exploration>,
    /// Its pose fit's error against the sampled pose (reports only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit_error: Option<crate::sweep::FitErrorRecord>,
}

/// After how many of a trial's links the belief's most likely node was the
/// true one.
pub fn localisation(r: &RunReport) -> crate::sweep::Localisation {
    let links = r.steps.iter().filter(|s| s.kind == "link");
    links.fold(crate::sweep::Localisation::default(), |acc, s| crate::sweep::Localisation {
        located: acc.located + usize::from(s.belief.first().map(|b| b.node) == s.true_node),
        links: acc.links + 1,
    })
}
