//! Building a net by simulation (DESIGN §9): particles from the task's
//! start, expanded best-first by the candidate motions of each node, every
//! candidate applied to every particle of its node in that particle's own
//! perturbed world.
//!
//! Particle k lives in world k throughout the build (the perturbation of
//! seed `particle_seed(seed, k)`): uncertainty is carried along the net,
//! never re-sampled at a node. A node's candidates and particles are
//! simulated in parallel (rayon over every (candidate, particle), each in
//! its own copy of the particle's world) and results are collected in
//! candidate and particle order, so a net does not depend on the thread
//! count. A candidate followed by a press and the same candidate without
//! it share one simulation of the motion: the press runs from the state
//! the motion left (in a second parallel pass), as `exec::motion` runs it
//! after the motion (pressed variants are about half of all jobs; the
//! shipped paper_block B net took 40 % less CPU time, the same file).
//!
//! Best-first: the node expanded next is the one reached with the highest
//! probability along the links and outcomes found so far (ties: the
//! shallower, then the older). The build stops when a goal node is reached with at least the
//! target probability along its best path, or at the node or depth budget.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;

use super::align::{insertions, secant, HeldEnd};
use super::approach::{centred, steepened, Held};
use super::candidates::{candidates_for, Candidate};
use super::file::{cable_fingerprint, scene_fingerprint};
use super::key::{key_of, NodeKey};
use super::recognition::recognition;
use super::{BuildParams, Link, Net, NetHeader, Node, Outcome, Particle, Region, Risks, Stand, NET_FORMAT};
use crate::contact::{ContactSituation, EnvPrimitive, StabilityParams, TransitionClass};
use crate::dlo::CableEnd;
use crate::exec::motion::{observe, press_on, run_motion, Arrival, MotionResult, Risk};
use crate::exec::perturb::friction_range;
use crate::exec::{wilson_interval, PerturbError, PerturbedWorld, SceneSource};
use crate::pbd::{Command, PoseRecord, ProgramStep};
use crate::scene::{Goal, Task};
use crate::sim::{RodState, SimError, StepStatus};
use crate::skills::{GuardSettings, MoveStatus, SkillError};

/// What a build may spend and aim for.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildSettings {
    /// Particles (K).
    pub samples: usize,
    /// Uncertainty level X.
    pub level: f64,
    /// Seed of the build.
    pub seed: u64,
    /// Nodes expanded at most (each costs a simulation of every candidate
    /// on every particle; the nodes it reaches cost nothing until then).
    pub max_nodes: usize,
    /// Links from the start at most.
    pub max_depth: usize,
    /// Stop once the goal is reached along a path at least this likely.
    pub target_success: f64,
}

impl Default for BuildSettings {
    fn default() -> Self {
        BuildSettings { samples: 32, level: 1.0, seed: 0, max_nodes: 60, max_depth: 14, target_success: 0.9 }
    }
}

/// Why a build could not run.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The scene has no such task.
    #[error("the scene has no task {0:?}")]
    NoTask(String),
    /// A setting out of its range.
    #[error("{field}: {expected}")]
    Setting {
        /// The setting.
        field: &'static str,
        /// What it must be.
        expected: &'static str,
    },
    /// The world cannot be perturbed as asked.
    #[error(transparent)]
    Perturb(#[from] PerturbError),
    /// The simulator refused its input (a bug, not an outcome).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A candidate motion is no motion the skill can run (a bug).
    #[error(transparent)]
    Skill(#[from] SkillError),
}

/// The seed of particle `k` of a build seeded `seed` (SplitMix64 of both:
/// distinct builds and particles get unrelated worlds).
pub fn particle_seed(seed: u64, k: usize) -> u64 {
    let mut z = seed.wrapping_add((k as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The particles of one link that reached one node: how many, their
/// wrenches at the stop, their distances travelled and their gripper positions.
type Reached = (usize, Vec<[f64; 6]>, Vec<f64>, Vec<[f64; 3]>);

/// A particle during the build: its world's index and its cable state.
#[derive(Clone)]
struct Live {
    world: usize,
    state: RodState,
}

/// A coordinate rounded to 0.1 µm: a file's particle is a record of where
/// the cable was, four orders of magnitude below its radius, and half the
/// digits of a full double.
fn to_tenth_micrometre(x: f64) -> f64 {
    (x * 1e7).round() / 1e7
}

/// The particles one link brought to a node not yet expanded.
struct Offer {
    /// The probability of reaching the node this way.
    weight: f64,
    /// Links from the start this way.
    depth: usize,
    /// The link (None: the start).
    link: Option<usize>,
    lives: Vec<Live>,
}

/// A node while the net grows. Until it is expanded, every link that
/// reaches it offers the particles it brought; when it is expanded it keeps
/// those of the most probable way in, so that its links continue the very
/// states that way leaves (a press and a plain approach end in the same
/// situation with other preloads; one world's state from one way in and
/// another's from another would be a mixture no path produces).
struct Growing {
    node: Node,
    lives: Vec<Live>,
    offers: Vec<Offer>,
    /// The probability of reaching it along the best path found so far.
    reach: f64,
    expanded: bool,
}

impl Growing {
    /// Takes the particles of the most probable way in (ties: the
    /// earliest) and closes the node to further offers.
    fn settle_particles(&mut self, worlds: &[PerturbedWorld]) {
        self.expanded = true;
        let Some(best) = self
            .offers
            .iter()
            .enumerate()
            .max_by(|(i, a), (j, b)| a.weight.total_cmp(&b.weight).then(j.cmp(i)))
            .map(|(i, _)| i)
        else {
            return;
        };
        let offer = self.offers.swap_remove(best);
        self.offers.clear();
        self.node.depth = offer.depth;
        self.node.via = offer.link;
        self.node.particles = offer
            .lives
            .iter()
            .map(|live| {
                let pw = &worlds[live.world];
                Particle {
                    seed: pw.perturbation.seed,
                    nodes: live
                        .state
                        .nodes
                        .iter()
                        .map(|v| [v.x, v.y, v.z].map(to_tenth_micrometre))
                        .collect(),
                    gripper: PoseRecord::from_isometry(&nalgebra::Isometry3::from_parts(
                        live.state.pose.translation,
                        live.state.pose.rotation * pw.hold.inverse(),
                    )),
                }
            })
            .collect();
        self.lives = offer.lives;
    }
}

/// What one particle did under one candidate.
#[derive(Clone)]
enum JobOutcome {
    Reached {
        key: NodeKey,
        state: Box<RodState>,
        wrench: [f64; 6],
        distance: f64,
        /// Why the motion's guarded move stopped.
        status: MoveStatus,
        aimed: bool,
        /// Whether a press would follow the motion (`run_motion`: it
        /// reached its aim and the guard did not stop it).
        pressable: bool,
    },
    Lost(Risk),
}

/// Runs candidate `c` on one particle in its world.
fn apply(
    pw: &mut PerturbedWorld,
    task: &Task,
    live: &Live,
    c: &Candidate,
    guard: &GuardSettings,
) -> Result<JobOutcome, BuildError> {
    pw.world.state = live.state.clone();
    let mut last_wrench = [0.0; 6];
    let mut travel = 0.0;
    let result = run_motion(pw, &c.step, c.press.as_ref(), c.target.as_deref(), guard, &mut |o, _, _| {
        if let Some(w) = o.wrench_trace.last() {
            let (f, t) = (w.wrench.force, w.wrench.torque);
            last_wrench = [f.x, f.y, f.z, t.x, t.y, t.z];
        }
        travel += o.distance;
    })?;
    let r = match result {
        // The guard stopped a push that had already done the task (the end
        // deep enough in its hole): the robot stops there, and `exec`
        // counts the goal as reached, so the net does too, with the
        // gripper's travel up to the stop (which tells it from a push
        // stopped short).
        MotionResult::Lost(Risk::ForceLimit) if pw.goal_holds(&task.name) == Some(true) => {
            let situation = observe(pw, guard);
            JobOutcome::Reached {
                key: key_of(pw, task, &situation, &last_wrench),
                state: Box::new(pw.world.state.clone()),
                wrench: last_wrench,
                distance: travel,
                status: MoveStatus::WrenchLimit,
                aimed: true,
                pressable: false,
            }
        }
        MotionResult::Lost(risk) => JobOutcome::Lost(risk),
        MotionResult::Arrived(a) => {
            let pressable = a.reached_aim && a.status != MoveStatus::WrenchLimit;
            JobOutcome::arrived(pw, task, &a, pressable)
        }
    };
    Ok(r)
}

impl JobOutcome {
    /// A motion's arrival in `pw`'s world, a press to follow if `pressable`.
    fn arrived(pw: &PerturbedWorld, task: &Task, a: &Arrival, pressable: bool) -> Self {
        JobOutcome::Reached {
            key: key_of(pw, task, &a.situation, &a.wrench),
            state: Box::new(pw.world.state.clone()),
            wrench: a.wrench,
            distance: a.distance,
            status: a.status,
            aimed: a.reached_aim,
            pressable,
        }
    }
}

/// The press `press` after a motion that left the particle in `moved`
/// (the motion's own outcome, `pressable`): [`press_on`] from the state
/// the motion left, so that a candidate and its pressed variants share one
/// simulation of the motion.
fn press_after(
    pw: &mut PerturbedWorld,
    task: &Task,
    moved: &JobOutcome,
    press: &ProgramStep,
    guard: &GuardSettings,
) -> Result<JobOutcome, BuildError> {
    let JobOutcome::Reached { state, distance, status, pressable: true, .. } = moved else {
        return Ok(moved.clone());
    };
    let Some(primitive) = press.primitive() else { return Ok(moved.clone()) };
    pw.world.state = (**state).clone();
    Ok(match press_on(pw, &primitive, *distance, *status, guard, &mut |_, _, _| {})? {
        MotionResult::Lost(risk) => JobOutcome::Lost(risk),
        MotionResult::Arrived(a) => JobOutcome::arrived(pw, task, &a, false),
    })
}

/// The mean and covariance (row-major 6 x 6) of wrenches (also the
/// closed loop's online expansion's outcomes).
pub(crate) fn moments<const D: usize>(ws: &[[f64; D]]) -> ([f64; D], Vec<f64>) {
    let n = ws.len().max(1) as f64;
    let mut mean = [0.0; D];
    for w in ws {
        for i in 0..D {
            mean[i] += w[i] / n;
        }
    }
    let mut cov = vec![0.0; D * D];
    if ws.len() > 1 {
        for w in ws {
            for i in 0..D {
                for j in 0..D {
                    cov[D * i + j] += (w[i] - mean[i]) * (w[j] - mean[j]) / (n - 1.0);
                }
            }
        }
    }
    (mean, cov)
}

pub(crate) fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len().max(1) as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = if xs.len() > 1 { xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (m, v.sqrt())
}

/// How far a build is, told after every node it expands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Nodes found so far.
    pub nodes: usize,
    /// Nodes expanded so far.
    pub expanded: usize,
    /// The node budget.
    pub max_nodes: usize,
    /// The probability of reaching the goal along the best path so far.
    pub goal: f64,
}

/// Builds the net of `task` in `source`'s scene.
pub fn build(source: &SceneSource, task_name: &str, settings: &BuildSettings) -> Result<Net, BuildError> {
    build_with(source, task_name, settings, &mut |_| {})
}

/// [`build`], telling `progress` after every node it expands.
pub fn build_with(
    source: &SceneSource,
    task_name: &str,
    settings: &BuildSettings,
    progress: &mut dyn FnMut(Progress),
) -> Result<Net, BuildError> {
    let scene = source.nominal();
    let task = scene.task(task_name).ok_or_else(|| BuildError::NoTask(task_name.to_string()))?.clone();
    if settings.samples == 0 {
        return Err(BuildError::Setting { field: "samples", expected: "at least 1" });
    }
    if !(settings.target_success > 0.0 && settings.target_success <= 1.0) {
        return Err(BuildError::Setting { field: "target_success", expected: "in (0, 1]" });
    }
    let guard = GuardSettings {
        stability: Some(StabilityParams::nominal(scene.cable(), task.grip.distance)),
        ..GuardSettings::default()
    };
    // One world per particle, for the whole build.
    let mut worlds: Vec<PerturbedWorld> = (0..settings.samples)
        .map(|k| {
            source.perturbed_world(task.grip, &task.start, settings.level, particle_seed(settings.seed, k))
        })
        .collect::<Result<_, _>>()?;
    // Copies of each world, so that several candidates can run a particle
    // at once (made when first needed).
    let mut spare: Vec<Vec<PerturbedWorld>> = (0..settings.samples).map(|_| Vec::new()).collect();
    let settled: Vec<Option<(NodeKey, RodState)>> = worlds
        .par_iter_mut()
        .map(|pw| {
            let r = pw.settle().ok()?;
            (r.status == StepStatus::Converged).then(|| {
                let s = observe(pw, &guard);
                let w = r.wrench;
                let wrench = [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z];
                (key_of(pw, &task, &s, &wrench), pw.world.state.clone())
            })
        })
        .collect();

    let mut keys: BTreeMap<NodeKey, usize> = BTreeMap::new();
    let mut nodes: Vec<Growing> = Vec::new();
    let mut links: Vec<Link> = Vec::new();
    let node_of = |nodes: &mut Vec<Growing>, keys: &mut BTreeMap<NodeKey, usize>, key: NodeKey| -> usize {
        *keys.entry(key.clone()).or_insert_with(|| {
            nodes.push(Growing {
                node: Node {
                    situation: key.situation,
                    region: key.region,
                    pressed: key.pressed,
                    goal: key.goal,
                    turn_deg: key.turn,
                    depth: 0,
                    via: None,
                    particles: Vec::new(),
                },
                lives: Vec::new(),
                offers: Vec::new(),
                reach: 0.0,
                expanded: false,
            });
            nodes.len() - 1
        })
    };
    // The start: the situation most particles settle in.
    let mut start_counts: BTreeMap<NodeKey, usize> = BTreeMap::new();
    for (key, _) in settled.iter().flatten() {
        *start_counts.entry(key.clone()).or_default() += 1;
    }
    let Some(start_key) = start_counts
        .iter()
        .max_by_key(|(k, n)| (**n, std::cmp::Reverse((*k).clone())))
        .map(|(k, _)| k.clone())
    else {
        return Err(BuildError::Setting { field: "task start", expected: "a pose where the cable settles" });
    };
    let start = node_of(&mut nodes, &mut keys, start_key.clone());
    nodes[start].reach = 1.0;
    nodes[start].offers.push(Offer {
        weight: 1.0,
        depth: 0,
        link: None,
        lives: settled
            .iter()
            .enumerate()
            .filter_map(|(k, s)| s.as_ref().filter(|(key, _)| *key == start_key).map(|(_, state)| (k, state)))
            .map(|(world, state)| Live { world, state: state.clone() })
            .collect(),
    });

    // Best-first over the probability of reaching each node.
    // The probability of reaching any goal node along the best path so far
    // (a link's goal outcomes summed, as `path::best_path` counts them).
    let mut best_goal = 0.0_f64;
    loop {
        progress(Progress {
            nodes: nodes.len(),
            expanded: nodes.iter().filter(|n| n.expanded).count(),
            max_nodes: settings.max_nodes,
            goal: best_goal,
        });
        if best_goal >= settings.target_success {
            break;
        }
        let depth_of = |n: &Growing| n.offers.iter().map(|o| o.depth).min().unwrap_or(n.node.depth);
        let next = (0..nodes.len())
            .filter(|&i| {
                !nodes[i].expanded && !nodes[i].node.goal && depth_of(&nodes[i]) < settings.max_depth
            })
            .max_by(|&a, &b| {
                let (na, nb) = (&nodes[a], &nodes[b]);
                na.reach.total_cmp(&nb.reach).then(depth_of(nb).cmp(&depth_of(na))).then(b.cmp(&a))
            });
        let Some(src) = next else { break };
        if nodes.iter().filter(|n| n.expanded).count() >= settings.max_nodes {
            break;
        }
        nodes[src].settle_particles(&worlds);
        let lives = nodes[src].lives.clone();
        let depth = nodes[src].node.depth;
        let rep = &lives[0];
        let rep_world = &mut worlds[rep.world];
        rep_world.world.state = rep.state.clone();
        let end = rep_world.world.model.grip.end;
        let s = observe(rep_world, &guard);
        let Some(end_state) = s.end_state(end).cloned() else { continue };
        // Where every particle's end and gripper are, the representative's
        // first.
        let held: Vec<(Point3<f64>, Vector3<f64>, Isometry3<f64>)> = lives
            .iter()
            .map(|l| {
                let pw = &mut worlds[l.world];
                pw.world.state = l.state.clone();
                let (p, t) = pw.end_point(end);
                (p, t, pw.gripper_pose())
            })
            .collect();
        let points: Vec<Point3<f64>> = held.iter().map(|(e, ..)| *e).collect();
        let mut cands: Vec<Candidate> = candidates_for(scene, &end_state, &points, task.grip.distance)
            .into_iter()
            .filter(|c| c.step.command != Command::Open || nodes[src].node.goal)
            .collect();
        // A free end in open space (not one hanging in a bore, whose faces
        // in front of it are not what it meets; one at its mouth is outside).
        if matches!(end_state.env(), EnvPrimitive::Nothing)
            && matches!(nodes[src].node.region, Region::Open | Region::Mouth(_))
        {
            let hangs: Vec<_> = held.iter().map(|(e, _, g)| (e.coords, g.translation.vector)).collect();
            let u = scene.uncertainty();
            let held = Held {
                hangs: &hangs,
                tangent: held.iter().map(|(_, t, _)| t).sum::<Vector3<f64>>().normalize(),
                rotation: held[0].2.rotation,
                noise: &u.environment,
                level: settings.level,
                grip_angle_sd_deg: u.grip_angle_sd_deg,
                mu_max: friction_range(u, scene.cable().friction, settings.level)[1],
                increment: guard.increment,
            };
            let turned: Vec<Candidate> = cands.iter().flat_map(|c| steepened(scene, c, &held)).collect();
            cands.extend(turned);
            let swung: Vec<Candidate> = cands.iter().flat_map(|c| centred(scene, c, &held)).collect();
            cands.extend(swung);
        }
        // An end on its way into the goal's hole: its pushes in, pivoted to
        // line it up and ended where it is seated. Not from the mouth: the
        // end there is at the rim, where a transfer pushes on into a jam
        // that a push the guard ends at its aim stops short of (paper_block
        // A on nets of build seeds 0, 1, 2: 155, 145, 83 of 200 without,
        // 153, 145, 72 with; B and u_channel the same either way).
        if let (Goal::InHole { min_depth, .. }, Region::Open) = (task.goal.clone(), &nodes[src].node.region) {
            let segment = scene.cable().length / scene.cable().segments.max(1) as f64;
            let ends: Option<Vec<HeldEnd>> = lives
                .iter()
                .zip(&held)
                .map(|(l, (p, _, g))| {
                    secant(&l.state.nodes, end == CableEnd::Start, min_depth, segment).map(|t| (*p, t, *g))
                })
                .collect();
            let grip_sd = scene.uncertainty().grip_angle_sd_deg;
            let lined_up = ends.map(|e| insertions(scene, &task, &cands, &e, settings.level, grip_sd));
            cands.extend(lined_up.unwrap_or_default());
        }
        // Every (candidate, particle) at once, in parallel: candidate i runs
        // particle k in replica i of world k (identical copies of one
        // perturbed world; a job sets the whole cable state first, so which
        // copy runs it changes nothing). Results in candidate, then
        // particle order.
        for l in &lives {
            while spare[l.world].len() + 1 < cands.len() {
                let pw = &worlds[l.world];
                let copy =
                    source.perturbed_world(task.grip, &task.start, settings.level, pw.perturbation.seed)?;
                spare[l.world].push(copy);
            }
        }
        // A pressed variant repeats its motion: the motion runs once (in
        // the first pass, with the candidates without a press) and the
        // press runs after it from the state it left (second pass).
        let base: Vec<Option<usize>> = cands
            .iter()
            .map(|c| {
                c.press.as_ref().and_then(|_| {
                    cands.iter().position(|b| b.press.is_none() && b.step == c.step && b.target == c.target)
                })
            })
            .collect();
        let mut all_results: Vec<Result<JobOutcome, BuildError>> = {
            let mut slots: Vec<Vec<Option<&mut PerturbedWorld>>> = worlds
                .iter_mut()
                .zip(spare.iter_mut())
                .map(|(w, extra)| std::iter::once(w).chain(extra.iter_mut()).map(Some).collect())
                .collect();
            let mut jobs: Vec<(usize, &Candidate, &Live, &mut PerturbedWorld)> = Vec::new();
            let mut later: Vec<(usize, usize, &Candidate, &mut PerturbedWorld)> = Vec::new();
            for (i, c) in cands.iter().enumerate() {
                for (k, l) in lives.iter().enumerate() {
                    if let Some(pw) = slots[l.world][i].take() {
                        match base[i] {
                            None => jobs.push((i * lives.len() + k, c, l, pw)),
                            Some(b) => later.push((i * lives.len() + k, b * lives.len() + k, c, pw)),
                        }
                    }
                }
            }
            let first: Vec<(usize, Result<JobOutcome, BuildError>)> =
                jobs.into_par_iter().map(|(at, c, l, pw)| (at, apply(pw, &task, l, c, &guard))).collect();
            let mut results: Vec<Option<Result<JobOutcome, BuildError>>> =
                (0..cands.len() * lives.len()).map(|_| None).collect();
            for (at, r) in first {
                results[at] = Some(r);
            }
            let second: Vec<(usize, Result<JobOutcome, BuildError>)> = later
                .into_par_iter()
                .map(|(at, from, c, pw)| {
                    let r = match (&results[from], &c.press) {
                        (Some(Ok(moved)), Some(press)) => press_after(pw, &task, moved, press, &guard),
                        // The motion's own error ends the build (it is
                        // drained first); this placeholder is never read.
                        (Some(Err(_)), _) => Ok(JobOutcome::Lost(Risk::SimulationFailed)),
                        _ => unreachable!("a pressed variant runs after its motion"),
                    };
                    (at, r)
                })
                .collect();
            for (at, r) in second {
                results[at] = Some(r);
            }
            results.into_iter().map(|r| r.expect("every (candidate, particle) ran")).collect()
        };
        for c in &cands {
            let results: Vec<_> = all_results.drain(..lives.len()).collect();
            let mut risks = Risks::default();
            let mut by_target: BTreeMap<usize, Reached> = BTreeMap::new();
            // The particles each node was reached with, and those of them
            // that reached the motion's aim.
            let mut arrived: BTreeMap<usize, Vec<Live>> = BTreeMap::new();
            let mut on_aim: BTreeMap<usize, usize> = BTreeMap::new();
            for (l, r) in lives.iter().zip(results) {
                match r? {
                    JobOutcome::Lost(risk) => risks.count(risk),
                    JobOutcome::Reached { key, state, wrench, distance, aimed, .. } => {
                        let t = node_of(&mut nodes, &mut keys, key);
                        let e = by_target.entry(t).or_insert((0, Vec::new(), Vec::new(), Vec::new()));
                        e.0 += 1;
                        e.1.push(wrench);
                        e.2.push(distance);
                        e.3.push(state.pose.translation.vector.into());
                        if aimed && t != src {
                            *on_aim.entry(t).or_default() += 1;
                        }
                        arrived.entry(t).or_default().push(Live { world: l.world, state: *state });
                    }
                }
            }
            let trials = lives.len();
            let outcomes: Vec<Outcome> = by_target
                .iter()
                .map(|(&target, (count, ws, ds, gs))| {
                    let (wrench_mean, wrench_covariance) = moments(ws);
                    let (distance_mean, distance_sd) = mean_sd(ds);
                    Outcome {
                        target,
                        count: *count,
                        wrench_mean,
                        wrench_covariance,
                        distance_mean,
                        distance_sd,
                        gripper: Some(Stand::of(gs)),
                    }
                })
                .collect();
            // The intended target: the node most particles reached on the
            // motion's aim (for a retreat, the release and other motions
            // aimed at no feature: staying, or the goal).
            let intended = match &c.target {
                Some(_) => {
                    on_aim.iter().max_by_key(|(t, k)| (**k, std::cmp::Reverse(**t))).map(|(t, k)| (*t, *k))
                }
                None => outcomes
                    .iter()
                    .filter(|o| o.target == src || nodes[o.target].node.goal)
                    .max_by_key(|o| (o.count, std::cmp::Reverse(o.target)))
                    .map(|o| (o.target, o.count)),
            };
            let (intended, successes) = intended.map_or((None, 0), |(t, k)| (Some(t), k));
            let (lo, hi) = wilson_interval(successes, trials, 1.96);
            let to_goal: usize = outcomes.iter().filter(|o| nodes[o.target].node.goal).map(|o| o.count).sum();
            best_goal = best_goal.max(nodes[src].reach * to_goal as f64 / trials as f64);
            if outcomes.iter().all(|o| o.target == src) && c.step.fixed_distance_m.is_none() {
                // A guarded move that changes nothing is no link.
                continue;
            }
            // Every node this link reached, not yet expanded, is offered its
            // particles; the probability of reaching it along the best path
            // found so far (as `path::best_path` measures paths).
            let weight_from = nodes[src].reach;
            for (t, lives) in arrived {
                let n = &mut nodes[t];
                if t == src || n.expanded {
                    continue;
                }
                let weight = weight_from * lives.len() as f64 / trials as f64;
                n.reach = n.reach.max(weight);
                n.offers.push(Offer { weight, depth: depth + 1, link: Some(links.len()), lives });
            }
            let mut step = c.step.clone();
            if let Some(t) = intended {
                step.situation = nodes[t].node.situation.clone();
            }
            let class = intended.and_then(|t| {
                let (a, b) = (&nodes[src].node.situation, &nodes[t].node.situation);
                let (a, b) = (a.parse::<ContactSituation>().ok()?, b.parse::<ContactSituation>().ok()?);
                Some(TransitionClass::between(&a, &b, &[]))
            });
            step.transition = class.or(step.transition);
            let recognition = intended.and_then(|t| recognition(&outcomes, t));
            links.push(Link {
                source: src,
                step,
                press: c.press.clone(),
                aim: c.target.clone(),
                intended,
                class,
                trials,
                outcomes,
                risks,
                successes,
                success_interval: [lo, hi],
                recognition,
            });
        }
    }
    // Nodes never expanded keep the particles of their best way in.
    for n in nodes.iter_mut().filter(|n| !n.expanded) {
        n.settle_particles(&worlds);
    }
    Ok(Net {
        header: NetHeader {
            format: NET_FORMAT.into(),
            scene: scene.name().into(),
            task: task.name.clone(),
            scene_hash: scene_fingerprint(scene),
            cable_hash: cable_fingerprint(scene.cable()),
            build: BuildParams {
                samples: settings.samples,
                level: settings.level,
                seed: settings.seed,
                max_nodes: settings.max_nodes,
                max_depth: settings.max_depth,
            },
        },
        start,
        nodes: nodes.into_iter().map(|n| n.node).collect(),
        links,
    })
}
