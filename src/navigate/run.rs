//! One closed-loop trial (DESIGN §10): the perturbed world of (level,
//! seed), settled at the task's start; the robot sees only its sensors
//! (gripper pose, the gripper wrench with Gaussian noise, each move's stop
//! status and distance, and optionally the situation observer), keeps a
//! [`Belief`], lets the [`Policy`] choose a link by QMDP, runs it with
//! [`run_motion`](crate::exec::motion::run_motion) exactly as the net builder did, and updates the belief.
//!
//! - Sensor noise is drawn from a ChaCha8 generator seeded with the trial's
//!   seed on stream [`SENSOR_STREAM`]; the observer's errors on
//!   [`OBSERVER_STREAM`]: a trial is a function of its seed alone.
//! - The observer reports the true situation (the guiding part of the
//!   manipulated end, as node keys write it), and with probability 0.1 another
//!   situation of the net, uniformly.
//! - At the start the robot calibrates the cable in its hand
//!   ([`super::hand`]): it reads its wrench at rest for half a second,
//!   again with the hand rolled about the cable's axis, estimates from the
//!   hanging cable's weight and moments where the end hangs, and from then
//!   on commands every pose `P` of its model as `P·D`, the correction that
//!   puts the estimated end where the model's end is (the start, the free
//!   nodes' homes, the orientations links turn to, and the turns about
//!   the model's gripper origin as tool centre point). A `calibrate` step of
//!   the trace; readings no free hanging cable gives (the end on a face)
//!   correct nothing. On the shipped nets, 200 trials at level 1 (sweep
//!   seed 1): B 175 to 195 successes, u_channel 180 to 188, A 161 to 167
//!   (the rest curvature that bends B's end, held 0.12 m from it, 14 mm
//!   and 14 degrees at one sd, bends A's a quarter as far). The dwells
//!   count in the robot time.
//! - Before a link from a free node in open space (the manipulated part
//!   touches nothing but the gripper) the robot moves in free space to
//!   where that node's particles were, if it is farther from there than
//!   their spread plus 1 mm (`Navigator::home`, `recover`): nothing guides
//!   a free cable, so the link's outcomes hold only from there. A `return`
//!   step in the trace; not a recovery unless something stops it.
//! - An approach from such a node that met nothing and so left the net is
//!   tried again shifted to either side ([`super::search`], a touch-down
//!   search); not a recovery either. From the start it is first checked
//!   that the end did not lie on the face all along (the start check,
//!   `Trial::start_on_face`): the start is the one free node the robot
//!   did not reach by a guarded move. A world whose end rests on the face
//!   (or lies against a wall) moves the start off it (`Trial::start`),
//!   for the rest of the trial.
//! - A link whose gripper met the environment measures how far the
//!   surface it met has come ([`super::clearance`]): the links whose
//!   gripper would meet the environment so moved are left out of the
//!   policy, when the collision is seen and again when the policy chooses
//!   one from where the gripper is.
//! - After every link the belief is gated by where the gripper is
//!   ([`super::stance`]): a hypothesis whose outcome's particles had the
//!   gripper elsewhere goes outside the net.
//! - Recovery, when the world has left the net: [`super::recover`] blames
//!   the link that led out, leaves it out of the policy, retreats to the
//!   start and relocalises there (or, with [`RunOptions::expand`], first
//!   expands the net online where the robot is).
//! - A push the force guard stopped is weighed as an outcome before it
//!   counts as lost: the net counts such a stop a goal when the goal held
//!   (`net::build`, the guard's last wrench and the travel to it), so the robot
//!   reads it the same way, and opens if the belief then puts more than
//!   [`RunOptions::goal_confidence`] on goal nodes (on the shipped nets,
//!   200 trials at level 1: A 142 to 144, B 133 to 143, u_channel 0 to 28
//!   successes).
//! - A link the policy chooses a second time at the same most likely node
//!   since the last (re)start is a cycle: in a fixed world it does what it
//!   did the first time, which brought the robot back there. It is left
//!   out of the policy for the rest of the trial, and the policy chooses
//!   again from where the robot is (no retreat, no recovery counted). A
//!   heavy-tailed belief without this rule ran out of steps in 24 of 200
//!   trials of paper_block A, going back and forth between two nodes.
//! - Before it opens on a hole goal, the robot seats the end
//!   ([`super::seat`]): a guarded push along the hole's axis. A `seat`
//!   step of the trace.
//! - The trial ends with success when, after a link, the belief puts more
//!   than half its mass on goal nodes ([`RunOptions::goal_confidence`]), the robot opens the gripper and the
//!   goal holds; otherwise with a failure cause: `goal_not_reached` (it
//!   opened, the goal does not hold), `step_budget`,
//!   `recoveries_exhausted`, `retreat_failed`, `simulation_failed`,
//!   `start_failed`.
//! - The true node (for reports only) is the world's node key
//!   ([`key_of`](crate::net::key::key_of)) looked up among the net's nodes; None is outside the net.

use std::collections::{BTreeMap, HashMap};
use std::time::Instant;

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::belief::{Belief, NetIndex, SensorModel};
use super::policy::{default_horizon, Policy};
use super::recover::{home_of, LastLink};
pub use super::report::{localisation, BeliefEntry, RunReport, StepRecord};
use super::NavigateError;
use crate::contact::{StabilityParams, TransitionClass};
use crate::exec::motion::{observe, Risk};
use crate::exec::trace::{TraceBelief, TraceStep};
use crate::exec::{PerturbedWorld, SceneSource, ROBOT_SPEED};
use crate::net::key::NodeKey;
use crate::net::Net;
use crate::scene::Task;
use crate::sim::{StepReport, StepStatus};
use crate::skills::{GuardSettings, SimCounts};
use crate::sweep::{TrialError, TrialResult};

/// The ChaCha stream of the wrench sensor's noise.
pub const SENSOR_STREAM: u64 = 0x7365_6e73; // "sens"
/// The ChaCha stream of the situation observer's errors.
pub const OBSERVER_STREAM: u64 = 0x6f62_7376; // "obsv"
/// The ChaCha stream of the in-hand calibration's wrench noise.
pub const CALIBRATION_STREAM: u64 = 0x6361_6c69; // "cali"

/// How a trial runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    /// Whether the situation observer is on.
    pub observer: bool,
    /// Links run at most (recoveries not counted; a touch-down search's
    /// retries count).
    pub max_steps: usize,
    /// Recoveries at most.
    pub max_recoveries: usize,
    /// The value iteration's horizon (None: [`default_horizon`]).
    pub horizon: Option<usize>,
    /// The sensors.
    pub sensors: SensorModel,
    /// Nodes reported per belief.
    pub top: usize,
    /// The robot opens once the belief's mass on goal nodes is above this
    /// (0.9 instead of 0.5 on paper_block B, 100 trials: 0.43 instead of
    /// 0.46; acting on from a likely goal moves the cable out of it).
    pub goal_confidence: f64,
    /// Whether the last recovery first expands the net online
    /// ([`super::expand`]) before it retreats to the start. Off by default: on
    /// paper_block at level 1 (40 trials, the sweep's seeds) it changed A
    /// from 23 to 22 and B from 22 to 20 successes, at 2-6 times the
    /// wall time; as every recovery, it was the only one, 24 and 10.
    pub expand: bool,
    /// Explore ([`crate::explore`]) when, at the start, the policy's value
    /// is below this (None: never; the sweep's `explore` strategy sets
    /// [`crate::explore::EXPLORE_BELOW`]).
    pub explore_below: Option<f64>,
    /// Whether the robot calibrates the held cable at the start
    /// ([`super::hand`]) and commands its poses corrected by it.
    pub calibrate: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            observer: false,
            max_steps: 30,
            max_recoveries: 3,
            horizon: None,
            sensors: SensorModel::default(),
            top: 3,
            goal_confidence: 0.5,
            expand: false,
            explore_below: None,
            calibrate: true,
        }
    }
}

/// What a trial needs of a net, computed once per net: the policy, the
/// twin index, the node keys.
pub struct Navigator<'a> {
    /// The net.
    pub net: &'a Net,
    /// Its index for the belief.
    pub index: NetIndex,
    /// Its policy.
    pub policy: Policy,
    pub(super) keys: HashMap<NodeKey, usize>,
    pub(super) situations: Vec<String>,
    /// For each node in open space where the manipulated part touches
    /// nothing but the gripper: the gripper pose its links start from (its
    /// particles' mean position, and their one orientation) and how far
    /// from it the robot may be, m (the particles' own spread plus a
    /// guarded move's increment). None elsewhere, and where the particles'
    /// orientations differ.
    pub(super) home: Vec<Option<(Isometry3<f64>, f64)>>,
}

impl<'a> Navigator<'a> {
    /// Prepares `net` (value iteration over `horizon` steps, None: the default).
    pub fn new(net: &'a Net, horizon: Option<usize>) -> Self {
        let horizon = horizon.unwrap_or_else(|| default_horizon(net));
        let keys = net.nodes.iter().enumerate().map(|(i, n)| (n.key(), i)).collect();
        let mut situations: Vec<String> = net.nodes.iter().map(|n| n.situation.clone()).collect();
        situations.sort();
        situations.dedup();
        let home = net.nodes.iter().map(home_of).collect();
        Navigator {
            net,
            index: NetIndex::new(net),
            policy: Policy::new(net, horizon),
            keys,
            situations,
            home,
        }
    }

    pub(super) fn belief_entries(&self, b: &Belief, k: usize) -> Vec<BeliefEntry> {
        b.top(k)
            .into_iter()
            .map(|(node, probability)| BeliefEntry {
                node,
                situation: self.net.nodes[node].situation.clone(),
                probability,
            })
            .collect()
    }
}

/// A standard normal draw (Box-Muller).
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

pub(super) fn wrench_of(r: &StepReport) -> [f64; 6] {
    let w = r.wrench;
    [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]
}

pub(super) fn risk_name(r: Risk) -> &'static str {
    match r {
        Risk::ForceLimit => "force_limit",
        Risk::GripperCollision => "gripper_collision",
        Risk::CableLost => "cable_lost",
        Risk::SimulationFailed => "simulation_failed",
    }
}

/// The motion of link `l` in words.
pub(super) fn words(net: &Net, l: usize) -> String {
    detour_words(&net.links[l])
}

/// A link's motion in words (command, direction, aim, press).
pub(super) fn detour_words(link: &crate::net::Link) -> String {
    let cmd = serde_json::to_value(link.step.command).ok().and_then(|v| v.as_str().map(str::to_string));
    let mut s = format!("{} {}", cmd.unwrap_or_default(), link.step.direction_words);
    if let Some(a) = &link.aim {
        s.push_str(&format!(" to {a}"));
    }
    if link.press.is_some() {
        s.push_str(" + press");
    }
    s
}

/// One trial's running state.
pub(super) struct Trial<'n, 'a> {
    pub(super) source: &'n SceneSource,
    pub(super) nav: &'n Navigator<'a>,
    explored: Option<(crate::explore::Exploration, Option<crate::sweep::FitErrorRecord>)>,
    pub(super) task: Task,
    /// The uncertainty level X of the trial's world.
    pub(super) level: f64,
    pub(super) guard: GuardSettings,
    pub(super) opts: RunOptions,
    pub(super) pw: PerturbedWorld,
    pub(super) noise: ChaCha8Rng,
    pub(super) errors: ChaCha8Rng,
    pub(super) counts: SimCounts,
    pub(super) motion: f64,
    pub(super) steps: Vec<StepRecord>,
    trace: Option<Vec<String>>,
    /// Where the start's pose lies from the task's, m: moved by the start
    /// check ([`Trial::start_on_face`]) in a world whose cable rests on a
    /// face from the start; zero otherwise.
    pub(super) start_shift: Vector3<f64>,
    /// The start's last move, m, while it stands (`Trial::start_on_face`
    /// undoes it when a checked approach misses again from there).
    pub(super) start_moved: Option<Vector3<f64>>,
    /// The in-hand calibration's gripper-frame correction ([`super::hand`]):
    /// the robot commands `P·hand` where its model says `P`.
    pub(super) hand: Isometry3<f64>,
    /// Time held still reading the sensor, s.
    pub(super) dwell_s: f64,
}

impl Trial<'_, '_> {
    /// The start's pose in this world: the task's, moved by the start check.
    pub(super) fn start(&self) -> Isometry3<f64> {
        Translation3::from(self.start_shift) * self.task.start * self.hand
    }

    /// Free node `node`'s home (`Navigator::home`) in this world: the
    /// start's moves with the start.
    pub(super) fn home(&self, node: usize) -> Option<(Isometry3<f64>, f64)> {
        let (home, reach) = self.nav.home[node]?;
        let shift = if node == self.nav.net.start { self.start_shift } else { Vector3::zeros() };
        Some((Translation3::from(shift) * home * self.hand, reach))
    }

    pub(super) fn record(&mut self, step: StepRecord, belief: &Belief, true_wrench: &[f64; 6]) {
        if let Some(trace) = self.trace.as_mut() {
            let state = &self.pw.world.state;
            let nodes: Vec<[f64; 3]> = state.nodes.iter().map(|v| [v.x, v.y, v.z]).collect();
            let pose = crate::pbd::PoseRecord::from_isometry(&self.pw.gripper_pose());
            let belief_nodes = step.belief.iter().map(|b| TraceBelief {
                node: b.node,
                situation: b.situation.clone(),
                probability: b.probability,
            });
            let line = TraceStep {
                step: step.index,
                kind: step.kind.to_string(),
                link: step.link,
                motion: step.motion.clone(),
                status: step.status.clone(),
                cable_nodes: nodes,
                gripper: pose,
                wrench: step.wrench,
                true_wrench: Some(*true_wrench),
                belief: belief_nodes.collect(),
                outside: Some(belief.outside),
                entropy_bits: Some(step.entropy_bits),
                true_node: step.true_node,
                true_situation: step.true_situation.clone(),
                expected_situation: None,
                transition: None,
            };
            trace.push(serde_json::to_string(&line).unwrap_or_default());
        }
        self.steps.push(step);
    }
}

/// Runs one closed-loop trial of `nav`'s net in the world of (`level`,
/// `seed`) built from `source`; with `trace`, one JSON line per step.
pub fn run_trial(
    source: &SceneSource,
    nav: &Navigator<'_>,
    level: f64,
    seed: u64,
    opts: &RunOptions,
    trace: Option<&mut Vec<String>>,
) -> Result<RunReport, NavigateError> {
    let clock = Instant::now();
    let net = nav.net;
    let scene = source.nominal();
    let task =
        scene.task(&net.header.task).ok_or_else(|| NavigateError::NoTask(net.header.task.clone()))?.clone();
    let guard = GuardSettings {
        stability: Some(StabilityParams::nominal(scene.cable(), task.grip.distance)),
        ..GuardSettings::default()
    };
    let mut sensors = opts.sensors;
    sensors.force_limit = guard.force_limit;
    let built = net.header.build.level;
    sensors.spread_scale = if built > 0.0 { level / built } else { 1.0 };
    let opts = RunOptions { sensors, ..*opts };
    let pw = source.perturbed_world(task.grip, &task.start, level, seed)?;
    let mut noise = ChaCha8Rng::seed_from_u64(seed);
    noise.set_stream(SENSOR_STREAM);
    let mut errors = ChaCha8Rng::seed_from_u64(seed);
    errors.set_stream(OBSERVER_STREAM);
    let mut t = Trial {
        source,
        nav,
        explored: None,
        task,
        level,
        guard,
        opts,
        pw,
        noise,
        errors,
        counts: SimCounts::default(),
        motion: 0.0,
        steps: Vec::new(),
        trace: trace.as_ref().map(|_| Vec::new()),
        start_shift: Vector3::zeros(),
        start_moved: None,
        hand: Isometry3::identity(),
        dwell_s: 0.0,
    };
    let failure = drive(&mut t)?;
    let task_name = t.task.name.clone();
    let success = failure.is_none() && t.pw.goal_holds(&task_name).unwrap_or(false);
    let failure = match (success, failure) {
        (true, _) => None,
        (false, Some(f)) => Some(f),
        (false, None) => Some("goal_not_reached".to_string()),
    };
    let situation = observe(&t.pw, &t.guard);
    let last_wrench = t.pw.settle().map(|r| wrench_of(&r)).unwrap_or_default();
    let final_node = t.truth(&last_wrench).1;
    if let (Some(out), Some(lines)) = (trace, t.trace.take()) {
        *out = lines;
    }
    Ok(RunReport {
        scene: scene.name().to_string(),
        task: task_name,
        level,
        seed,
        observer: opts.observer,
        success,
        failure,
        final_situation: situation.to_ascii(),
        final_node,
        recoveries: t.steps.iter().filter(|s| s.kind == "recovery").count(),
        steps: t.steps,
        motion_length_m: t.motion,
        robot_time_s: t.motion / ROBOT_SPEED + t.dwell_s,
        counts: t.counts,
        wall_seconds: clock.elapsed().as_secs_f64(),
        fit_error: t.explored.as_ref().and_then(|e| e.1),
        exploration: t.explored.map(|e| e.0),
    })
}

/// The loop's state between links.
pub(super) struct Drive {
    pub(super) belief: Belief,
    pub(super) links_run: usize,
    pub(super) recoveries: usize,
    /// Why the last motion calls for a recovery (a risk it was lost to).
    pub(super) pending: Option<String>,
    /// Links that led out of the net, or round a cycle, in this world.
    pub(super) banned: Vec<bool>,
    /// The links run since the last (re)start, each with the node the
    /// belief put most mass on after it.
    pub(super) chain: Vec<(usize, Option<usize>)>,
    /// The policy without the banned links (None: none banned yet).
    pub(super) replanned: Option<Policy>,
    pub(super) last: Option<LastLink>,
    /// (node the belief put most mass on, link chosen there) since the
    /// last (re)start: a pair chosen again is a cycle in this world.
    pub(super) tried: Vec<(usize, usize)>,
    /// What the gripper's collisions have shown of the environment
    /// ([`super::clearance`]).
    pub(super) encroachments: Vec<super::clearance::Encroachment>,
    /// Where the gripper stood after a link that left the belief's most
    /// mass on a node, the last time (the node's links start there).
    pub(super) stood: BTreeMap<usize, Point3<f64>>,
}

/// The loop: Ok(None) once the robot opened believing it is at the goal,
/// Ok(Some(cause)) when it gave up.
fn drive(t: &mut Trial<'_, '_>) -> Result<Option<String>, NavigateError> {
    let nav = t.nav;
    let net = nav.net;
    let r = t.pw.settle()?;
    t.counts.add_report(&r);
    if r.status != StepStatus::Converged {
        return Ok(Some("start_failed".into()));
    }
    let mut s = Drive {
        belief: Belief::at(net.nodes.len(), net.start),
        links_run: 0,
        recoveries: 0,
        pending: None,
        banned: vec![false; net.links.len()],
        chain: Vec::new(),
        replanned: None,
        last: None,
        tried: Vec::new(),
        encroachments: Vec::new(),
        stood: BTreeMap::new(),
    };
    if t.opts.calibrate && t.level > 0.0 {
        if let Err(failure) = t.calibrate()? {
            return Ok(Some(failure.into()));
        }
    }
    loop {
        let policy = s.replanned.as_ref().unwrap_or(&nav.policy);
        let choice = policy.choose(&s.belief);
        let here = s.belief.top(1).first().map(|(n, _)| *n);
        if let (Some((l, _)), Some(n)) = (choice, here) {
            if s.tried.contains(&(n, l)) {
                // In a fixed world the link does from here what it did the
                // last time, which brought the robot back: the policy
                // without it, from where the robot is.
                s.banned[l] = true;
                s.replanned = Some(Policy::without(net, nav.policy.horizon, &s.banned));
                s.tried.clear();
                continue;
            }
            s.tried.push((n, l));
        }
        let cause = s.pending.take().or_else(|| {
            if s.belief.outside > 0.5 {
                Some("outside_mass".to_string())
            } else if choice.is_none() {
                Some("no_positive_value".to_string())
            } else {
                None
            }
        });
        // Issue 14's hook: no usable route from a known start, explore.
        let value = choice.map_or(0.0, |(_, v)| v);
        if s.chain.is_empty() && t.opts.explore_below.is_some_and(|below| value < below) {
            if let Some((e, fit)) =
                crate::explore::probe::from_loop(t.source, &t.task.name, &mut t.pw, &t.guard)?
            {
                t.motion += e.motion_m;
                t.counts += e.counts;
                let failure = e.failure.map(|f| f.name());
                t.explored = Some((e, fit));
                return Ok(failure);
            }
        }
        if cause.is_some() && s.chain.is_empty() && s.last.is_none() {
            // Already at the start, and still nowhere to go.
            return Ok(Some("no_route".into()));
        }
        if let Some(cause) = cause {
            if let Some(failure) = t.recover(&mut s, cause)? {
                return Ok(Some(failure));
            }
            continue;
        }
        if s.links_run >= t.opts.max_steps {
            return Ok(Some("step_budget".into()));
        }
        let Some((l, score)) = choice else { continue };
        let source = net.links[l].source;
        let home = t.home(source);
        if let Some((home, reach)) = &home {
            let away = (t.pw.gripper_pose().translation.vector - home.translation.vector).norm();
            if away > *reach {
                match t.go_home(&mut s, source, home, "")? {
                    Ok(()) => {}
                    Err("simulation_failed") => return Ok(Some("simulation_failed".into())),
                    // Blocked: the world is not where the belief put it.
                    Err(cause) => {
                        if let Some(failure) = t.recover(&mut s, cause.into())? {
                            return Ok(Some(failure));
                        }
                        continue;
                    }
                }
            }
        }
        let from = home.as_ref().map_or(t.pw.gripper_pose(), |(h, _)| *h).translation.vector;
        if t.leave_out_if_colliding(&mut s, l, &Point3::from(from)) {
            continue;
        }
        s.links_run += 1;
        let link = &net.links[l];
        let began = t.pw.gripper_pose();
        let seen = t.motion_of(&link.step, link.press.as_ref(), link.aim.as_deref())?;
        let seen = match (home, link.class) {
            (Some((home, _)), Some(TransitionClass::Establishing)) => {
                match t.touch_down_search(&mut s, l, score, &home, &began, seen)? {
                    Ok(Some(last)) => last,
                    Ok(None) => {
                        // Back at the start (moved, or the approach left
                        // out): the policy chooses again from there.
                        s.belief = Belief::at(net.nodes.len(), net.start);
                        s.tried.clear();
                        continue;
                    }
                    Err("simulation_failed") => return Ok(Some("simulation_failed".into())),
                    Err(cause) => {
                        // The search has left the link out of the policy;
                        // in the chain it is the recovery's blame of last
                        // resort, in place of the innocent link before it.
                        s.chain.push((l, None));
                        if let Some(failure) = t.recover(&mut s, cause.into())? {
                            return Ok(Some(failure));
                        }
                        continue;
                    }
                }
            }
            _ => seen,
        };
        if seen.lost == Some(Risk::SimulationFailed) {
            // The state the simulator left is no equilibrium to go on from;
            // the link that got there is the trace's last step.
            let step = t.step_record("link", Some(l), words(net, l), score, &seen, &s.belief);
            t.record(step, &s.belief, &seen.true_wrench);
            return Ok(Some("simulation_failed".into()));
        }
        if seen.lost == Some(Risk::GripperCollision) {
            t.learn_from_collision(&mut s, l);
        }
        let before = s.belief.clone();
        // The net counts a push the guard stopped once the goal held as
        // reaching the goal: the robot weighs that reading as an outcome.
        let by_guard = (seen.lost == Some(Risk::ForceLimit))
            .then(|| s.belief.update(net, &nav.index, l, &seen.obs, &t.opts.sensors))
            .filter(|b| b.goal_mass(net) > t.opts.goal_confidence);
        let opened = by_guard.is_some();
        if let Some(b) = by_guard {
            s.belief = b;
        } else if let Some(risk) = seen.lost {
            s.pending = Some(risk_name(risk).to_string());
        } else {
            s.belief = s.belief.update(net, &nav.index, l, &seen.obs, &t.opts.sensors);
        }
        s.last = Some(LastLink {
            link: l,
            before,
            lost: seen.lost.map(|r| (r, seen.travel)),
            obs: seen.lost.is_none().then(|| seen.obs.clone()),
        });
        let step = t.step_record("link", Some(l), words(net, l), score, &seen, &s.belief);
        let top = s.belief.top(1).first().map(|(n, _)| *n);
        if let (Some(n), None) = (top, seen.lost) {
            s.stood.insert(n, Point3::from(t.pw.gripper_pose().translation.vector));
        }
        s.chain.push((l, top));
        t.record(step, &s.belief, &seen.true_wrench);
        if (seen.lost.is_none() || opened) && s.belief.goal_mass(net) > t.opts.goal_confidence {
            t.seat(&s.belief)?;
            // Open: the trial is judged by the goal.
            return Ok(None);
        }
    }
}

/// The sweep's closed-loop entry ([`crate::sweep::ClosedLoopFn`]): one
/// trial with the observer off.
pub fn closed_loop(
    source: &SceneSource,
    net: &Net,
    level: f64,
    seed: u64,
) -> Result<TrialResult, TrialError> {
    trial_result(source, net, level, seed, &RunOptions::default())
}

/// The same with the exploration hook on ([`crate::explore::EXPLORE_BELOW`]).
pub fn closed_loop_explore(
    source: &SceneSource,
    net: &Net,
    level: f64,
    seed: u64,
) -> Result<TrialResult, TrialError> {
    let opts = RunOptions { explore_below: Some(crate::explore::EXPLORE_BELOW), ..RunOptions::default() };
    trial_result(source, net, level, seed, &opts)
}

/// The same with the situation observer on.
pub fn closed_loop_observed(
    source: &SceneSource,
    net: &Net,
    level: f64,
    seed: u64,
) -> Result<TrialResult, TrialError> {
    trial_result(source, net, level, seed, &RunOptions { observer: true, ..RunOptions::default() })
}

fn trial_result(
    source: &SceneSource,
    net: &Net,
    level: f64,
    seed: u64,
    opts: &RunOptions,
) -> Result<TrialResult, TrialError> {
    let nav = Navigator::new(net, opts.horizon);
    let r = run_trial(source, &nav, level, seed, opts, None)?;
    Ok(TrialResult {
        success: r.success,
        localisation: localisation(&r),
        failure: r.failure,
        motion_m: r.motion_length_m,
        robot_time_s: r.robot_time_s,
        wall_s: r.wall_seconds,
        fit: r.fit_error,
        explored: opts.explore_below.map(|_| r.exploration.is_some()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensor_noise_is_a_function_of_the_seed() {
        let draw = |seed: u64| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(SENSOR_STREAM);
            (0..1000).map(|_| standard_normal(&mut r)).collect::<Vec<_>>()
        };
        let a = draw(7);
        assert_eq!(a, draw(7));
        assert_ne!(a, draw(8));
        let mean = a.iter().sum::<f64>() / 1000.0;
        let var = a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 999.0;
        assert!(mean.abs() < 0.1 && (var - 1.0).abs() < 0.15, "{mean} {var}");
    }

    #[test]
    fn risks_have_snake_case_names() {
        for r in [Risk::ForceLimit, Risk::GripperCollision, Risk::CableLost, Risk::SimulationFailed] {
            assert!(risk_name(r).chars().all(|c| c.is_ascii_lowercase() || c == '_'));
        }
    }
}
