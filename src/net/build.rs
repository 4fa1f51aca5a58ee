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
//! count.
//!
//! Best-first: the node expanded next is the one reached with the highest
//! probability along the links and outcomes found so far (ties: the
//! shallower, then the older). The build stops when a goal node is reached with at least the
//! target probability along its best path, or at the node or depth budget.

use std::collections::BTreeMap;

use nalgebra::Point3;
use rayon::prelude::*;

use super::candidates::{candidates, Candidate};
use super::file::{cable_fingerprint, scene_fingerprint};
use super::{BuildParams, Link, Net, NetHeader, Node, Outcome, Particle, Region, Risks, NET_FORMAT};
use crate::contact::{ContactSituation, EnvPrimitive, StabilityParams, TransitionClass};
use crate::exec::{wilson_interval, PerturbError, PerturbedWorld, SceneSource};
use crate::pbd::{Command, PoseRecord};
use crate::scene::{Scene, Task};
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
    /// Nodes at most.
    pub max_nodes: usize,
    /// Links from the start at most.
    pub max_depth: usize,
    /// Stop once the goal is reached along a path at least this likely.
    pub target_success: f64,
}

impl Default for BuildSettings {
    fn default() -> Self {
        BuildSettings { samples: 32, level: 1.0, seed: 0, max_nodes: 150, max_depth: 14, target_success: 0.9 }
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
/// wrenches at the stop and their distances travelled.
type Reached = (usize, Vec<[f64; 6]>, Vec<f64>);

/// What identifies a node.
type Key = (String, Region, bool);

/// A particle during the build: its world's index and its cable state.
#[derive(Clone)]
struct Live {
    world: usize,
    state: RodState,
}

/// What one particle did under one candidate.
enum JobOutcome {
    Reached { key: Key, state: Box<RodState>, wrench: [f64; 6], distance: f64 },
    Lost(fn(&mut Risks)),
}

fn paper(states: &[crate::contact::ContactState]) -> String {
    states.iter().map(ToString::to_string).collect::<Vec<_>>().join(" ∧ ")
}

/// The region of the manipulated end at `p` (see the module docs of
/// [`super`]): the named hole whose bore holds it, or open space.
fn region(scene: &Scene, p: &Point3<f64>) -> Region {
    scene
        .holes()
        .iter()
        .find(|h| h.depth_of(p).is_some())
        .map_or(Region::Open, |h| Region::InHole(h.name.clone()))
}

fn key_of(pw: &PerturbedWorld, task: &Task, situation: &ContactSituation) -> Key {
    let end = pw.world.model.grip.end;
    let (p, _) = pw.end_point(end);
    let goal = pw.goal_holds(&task.name).unwrap_or(false);
    (paper(situation.manipulated_part(end)), region(&pw.world.env, &p), goal)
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
    let Some(primitive) = c.step.primitive() else {
        // Release: the situation as it is (the goal must hold without the
        // gripper pushing; the release itself is not simulated further).
        let s = observe(pw, guard);
        let key = key_of(pw, task, &s);
        return Ok(JobOutcome::Reached {
            key,
            state: Box::new(pw.world.state.clone()),
            wrench: [0.0; 6],
            distance: 0.0,
        });
    };
    let o = pw.guarded_move(&primitive, guard)?;
    let r = match o.status {
        MoveStatus::WrenchLimit => JobOutcome::Lost(|r| r.force_limit += 1),
        MoveStatus::SimulationFailed if o.sim_status == StepStatus::GripperCollision => {
            JobOutcome::Lost(|r| r.gripper_collision += 1)
        }
        MoveStatus::SimulationFailed => JobOutcome::Lost(|r| r.simulation_failed += 1),
        _ => {
            let end = pw.world.model.grip.end;
            let (p, _) = pw.end_point(end);
            let touches = o.situation.end_state(end).is_some_and(|s| *s.env() != EnvPrimitive::Nothing);
            if !touches && pw.world.env.distance(&p) > super::candidates::MAX_REACH {
                JobOutcome::Lost(|r| r.cable_lost += 1)
            } else {
                let w = o.wrench_trace.last().map(|w| w.wrench).unwrap_or_default();
                let wrench = [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z];
                JobOutcome::Reached {
                    key: key_of(pw, task, &o.situation),
                    state: Box::new(pw.world.state.clone()),
                    wrench,
                    distance: o.distance,
                }
            }
        }
    };
    Ok(r)
}

fn observe(pw: &PerturbedWorld, guard: &GuardSettings) -> ContactSituation {
    let w = &pw.world;
    let params =
        guard.stability.unwrap_or_else(|| StabilityParams::nominal(&w.model.dlo, w.model.grip.distance));
    crate::contact::classify_with(&w.env, &w.model, &w.state, &crate::contact::Tolerances::default(), &params)
}

/// The mean and covariance (row-major 6 x 6) of wrenches.
fn moments(ws: &[[f64; 6]]) -> ([f64; 6], Vec<f64>) {
    let n = ws.len().max(1) as f64;
    let mut mean = [0.0; 6];
    for w in ws {
        for i in 0..6 {
            mean[i] += w[i] / n;
        }
    }
    let mut cov = vec![0.0; 36];
    if ws.len() > 1 {
        for w in ws {
            for i in 0..6 {
                for j in 0..6 {
                    cov[6 * i + j] += (w[i] - mean[i]) * (w[j] - mean[j]) / (n - 1.0);
                }
            }
        }
    }
    (mean, cov)
}

fn mean_sd(xs: &[f64]) -> (f64, f64) {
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
    let settled: Vec<Option<(Key, RodState)>> = worlds
        .par_iter_mut()
        .map(|pw| {
            let r = pw.settle().ok()?;
            (r.status == StepStatus::Converged).then(|| {
                let s = observe(pw, &guard);
                (key_of(pw, &task, &s), pw.world.state.clone())
            })
        })
        .collect();

    let mut keys: BTreeMap<Key, usize> = BTreeMap::new();
    let mut nodes: Vec<(Node, Vec<Live>)> = Vec::new();
    let mut links: Vec<Link> = Vec::new();
    let add_particle = |nodes: &mut Vec<(Node, Vec<Live>)>,
                        keys: &mut BTreeMap<Key, usize>,
                        key: Key,
                        depth: usize,
                        live: Live,
                        worlds: &[PerturbedWorld]|
     -> usize {
        let i = *keys.entry(key.clone()).or_insert_with(|| {
            nodes.push((
                Node {
                    situation: key.0.clone(),
                    region: key.1.clone(),
                    goal: key.2,
                    depth,
                    particles: Vec::new(),
                },
                Vec::new(),
            ));
            nodes.len() - 1
        });
        let (node, lives) = &mut nodes[i];
        // One particle per world: the first to arrive (a world reached by
        // two links is one sample, not two).
        if lives.len() < settings.samples && lives.iter().all(|l| l.world != live.world) {
            let pw = &worlds[live.world];
            node.particles.push(Particle {
                seed: pw.perturbation.seed,
                nodes: live.state.nodes.iter().map(|v| [v.x, v.y, v.z]).collect(),
                gripper: PoseRecord::from_isometry(&nalgebra::Isometry3::from_parts(
                    live.state.pose.translation,
                    live.state.pose.rotation * pw.hold.inverse(),
                )),
            });
            lives.push(live);
        }
        i
    };
    // The start: the situation most particles settle in.
    let mut start_counts: BTreeMap<Key, usize> = BTreeMap::new();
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
    for (k, s) in settled.iter().enumerate() {
        if let Some((key, state)) = s {
            if *key == start_key {
                add_particle(
                    &mut nodes,
                    &mut keys,
                    key.clone(),
                    0,
                    Live { world: k, state: state.clone() },
                    &worlds,
                );
            }
        }
    }
    let start = 0;

    // Best-first over the probability of reaching each node.
    let mut reach: Vec<f64> = vec![1.0];
    let mut expanded: Vec<bool> = vec![false];
    loop {
        let best_goal =
            nodes.iter().enumerate().filter(|(_, (n, _))| n.goal).map(|(i, _)| reach[i]).fold(0.0, f64::max);
        progress(Progress {
            nodes: nodes.len(),
            expanded: expanded.iter().filter(|e| **e).count(),
            max_nodes: settings.max_nodes,
            goal: best_goal,
        });
        if best_goal >= settings.target_success {
            break;
        }
        let next = (0..nodes.len())
            .filter(|&i| !expanded[i] && !nodes[i].0.goal && nodes[i].0.depth < settings.max_depth)
            .max_by(|&a, &b| {
                reach[a].total_cmp(&reach[b]).then(nodes[b].0.depth.cmp(&nodes[a].0.depth)).then(b.cmp(&a))
            });
        let Some(src) = next else { break };
        if nodes.len() >= settings.max_nodes {
            break;
        }
        expanded[src] = true;
        let lives = nodes[src].1.clone();
        let depth = nodes[src].0.depth;
        let rep = &lives[0];
        let rep_world = &mut worlds[rep.world];
        rep_world.world.state = rep.state.clone();
        let end = rep_world.world.model.grip.end;
        let s = observe(rep_world, &guard);
        let Some(end_state) = s.end_state(end).cloned() else { continue };
        let (p, _) = rep_world.end_point(end);
        let cands: Vec<Candidate> = candidates(scene, &end_state, &p)
            .into_iter()
            .filter(|c| c.step.command != Command::Open || nodes[src].0.goal)
            .collect();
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
        let mut all_results: Vec<Result<JobOutcome, BuildError>> = {
            let mut slots: Vec<Vec<Option<&mut PerturbedWorld>>> = worlds
                .iter_mut()
                .zip(spare.iter_mut())
                .map(|(w, extra)| std::iter::once(w).chain(extra.iter_mut()).map(Some).collect())
                .collect();
            let mut jobs: Vec<(&Candidate, &Live, &mut PerturbedWorld)> = Vec::new();
            for (i, c) in cands.iter().enumerate() {
                for l in &lives {
                    if let Some(pw) = slots[l.world][i].take() {
                        jobs.push((c, l, pw));
                    }
                }
            }
            jobs.into_par_iter().map(|(c, l, pw)| apply(pw, &task, l, c, &guard)).collect()
        };
        for c in &cands {
            let results: Vec<_> = all_results.drain(..lives.len()).collect();
            let mut risks = Risks::default();
            let mut by_target: BTreeMap<usize, Reached> = BTreeMap::new();
            for (l, r) in lives.iter().zip(results) {
                let r = r?;
                match r {
                    JobOutcome::Lost(count) => count(&mut risks),
                    JobOutcome::Reached { key, state, wrench, distance } => {
                        let before = nodes.len();
                        let t = add_particle(
                            &mut nodes,
                            &mut keys,
                            key,
                            depth + 1,
                            Live { world: l.world, state: *state },
                            &worlds,
                        );
                        if nodes.len() > before {
                            reach.push(0.0);
                            expanded.push(false);
                        }
                        let e = by_target.entry(t).or_insert((0, Vec::new(), Vec::new()));
                        e.0 += 1;
                        e.1.push(wrench);
                        e.2.push(distance);
                    }
                }
            }
            let trials = lives.len();
            let outcomes: Vec<Outcome> = by_target
                .iter()
                .map(|(&target, (count, ws, ds))| {
                    let (wrench_mean, wrench_covariance) = moments(ws);
                    let (distance_mean, distance_sd) = mean_sd(ds);
                    Outcome {
                        target,
                        count: *count,
                        wrench_mean,
                        wrench_covariance,
                        distance_mean,
                        distance_sd,
                    }
                })
                .collect();
            // The intended target: the most frequent outcome that touches the
            // candidate's feature (or, for transfers, the source itself).
            let aims = |o: &Outcome| -> bool {
                let n = &nodes[o.target].0;
                match &c.target {
                    Some(f) => {
                        f.split('/').any(|f| n.situation.contains(&format!("/{f}"))) && o.target != src
                    }
                    None => o.target == src || n.goal,
                }
            };
            let intended =
                outcomes.iter().filter(|o| aims(o)).max_by_key(|o| (o.count, std::cmp::Reverse(o.target)));
            let (intended, successes) = intended.map_or((None, 0), |o| (Some(o.target), o.count));
            let (lo, hi) = wilson_interval(successes, trials, 1.96);
            // The probability of reaching each outcome's node along the best
            // path found so far (as `path::best_path` measures paths).
            for o in outcomes.iter().filter(|o| o.target != src) {
                reach[o.target] = reach[o.target].max(reach[src] * o.count as f64 / trials as f64);
            }
            if outcomes.iter().all(|o| o.target == src) && c.step.fixed_distance_m.is_none() {
                // A guarded move that changes nothing is no link.
                continue;
            }
            let mut step = c.step.clone();
            if let Some(t) = intended {
                step.situation = nodes[t].0.situation.clone();
            }
            let class = intended.and_then(|t| {
                let (a, b) = (&nodes[src].0.situation, &nodes[t].0.situation);
                let (a, b) = (a.parse::<ContactSituation>().ok()?, b.parse::<ContactSituation>().ok()?);
                Some(TransitionClass::between(&a, &b, &[]))
            });
            step.transition = class.or(step.transition);
            links.push(Link {
                source: src,
                step,
                intended,
                class,
                trials,
                outcomes,
                risks,
                successes,
                success_interval: [lo, hi],
            });
        }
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
        nodes: nodes.into_iter().map(|(n, _)| n).collect(),
        links,
    })
}
