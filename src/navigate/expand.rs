//! Recovery by online expansion of the net (DESIGN §10.3): when the world
//! surprised the robot, simulate from the particles that explain what it
//! saw, and find a motion from there back into the net.
//!
//! 1. **The particles that explain it.** The surprise came from a link `l`
//!    taken on a belief `b`. Every particle of the nodes `b` holds (those
//!    with at least [`MIN_SOURCE_MASS`]) is restored in its own world (the
//!    net's build level and the particle's seed) and runs `l` again. A
//!    particle explains a motion lost to a risk if it was lost to the same
//!    risk, ranked by how close its travel came to the robot's; it
//!    explains an unexpected reading (the belief's outside mass above one
//!    half) if it arrived, and its wrench and distance are likelier under
//!    the sensor noise (floored as [`super::belief`] floors an outcome of
//!    one particle) than under the "outside the net" densities. When no
//!    link surprised it (the belief is inside the net but no link has a
//!    value), the particles of the belief's nodes are where it is. The
//!    [`EXPLAINING`] best, weighed by the belief's mass per particle of
//!    their node, are kept.
//! 2. **Candidates from there**, generated as the builder generates them
//!    ([`crate::net::candidates`]) from the best particle's situation, are
//!    run on every explaining particle (the release only when that
//!    situation is a goal).
//! 3. **Value**: an outcome at a node of the net is worth that node's
//!    policy value times [`OFF_WAY`] (the net's links from there were
//!    simulated from another way in; a goal node is worth 1), an outcome
//!    outside the net or lost nothing. The candidate of highest mean value
//!    (ties: the least distance) is the detour, if its value is positive.
//!    Its outcomes become a link of their own ([`Detour::link`]), which
//!    predicts and corrects the belief after it is run
//!    ([`Belief::after_detour`]) as the net's links do.
//!
//! The budget is in simulated motions, not seconds, so that a trial stays
//! a function of its seed: at most [`MOTION_BUDGET`] motions per expansion
//! (re-runs plus candidates; explaining particles are dropped, worst first,
//! to fit). It costs a few hundred simulated motions, a second or two of
//! one core on paper_block.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::belief::{
    log_likelihood_outcome, log_likelihood_outside, Belief, Observation, SensorModel, Spread,
};
use super::policy::{better, Policy, OFF_WAY};
use super::NavigateError;
use crate::exec::motion::{observe, run_motion, MotionResult, Risk};
use crate::exec::{wilson_interval, PerturbedWorld, SceneSource};
use crate::net::build::{mean_sd, moments};
use crate::net::candidates::{candidates, Candidate};
use crate::net::key::{key_of, NodeKey};
use crate::net::{Link, Net, Outcome, Particle, Risks};
use crate::pbd::Command;
use crate::scene::Task;
use crate::skills::GuardSettings;

/// Explaining particles kept at most.
pub const EXPLAINING: usize = 8;

/// Simulated motions per expansion at most.
pub const MOTION_BUDGET: usize = 400;

/// A node of the belief contributes its particles from this mass on.
pub const MIN_SOURCE_MASS: f64 = 0.01;

/// What surprised the robot.
#[derive(Clone, Copy, Debug)]
pub enum Surprise<'o> {
    /// Link `link`, taken on the belief before it, was lost to `risk` after
    /// `travel` m of gripper motion.
    Lost { link: usize, risk: Risk, travel: f64 },
    /// Link `link` ended with a reading no outcome of the net explains.
    Unexplained { link: usize, obs: &'o Observation },
    /// No link from the belief has a value.
    Stuck,
}

/// The motion an expansion found, and what it predicts.
#[derive(Clone, Debug)]
pub struct Detour {
    /// The motion, as the net's links carry one, with its simulated
    /// outcomes over the net's nodes.
    pub link: Link,
    /// Its value: the mean over the explaining particles of what it
    /// reaches.
    pub value: f64,
    /// The explaining particles it was simulated on.
    pub particles: usize,
    /// Motions simulated by the expansion.
    pub motions: usize,
}

/// What an expansion needs of the trial.
pub struct Context<'a> {
    /// Where the particles' worlds come from.
    pub source: &'a SceneSource,
    /// The net.
    pub net: &'a Net,
    /// Its node keys.
    pub keys: &'a std::collections::HashMap<NodeKey, usize>,
    /// The policy in force (its values).
    pub policy: &'a Policy,
    /// The task.
    pub task: &'a Task,
    /// The guard of every motion.
    pub guard: &'a GuardSettings,
    /// The sensors.
    pub sensors: &'a SensorModel,
    /// The net's pooled spread of signatures ([`super::belief::NetIndex::pooled`]).
    pub pooled: &'a Spread,
}

/// One particle restored: its world, in the state it reached.
struct Restored {
    pw: PerturbedWorld,
    /// Log weight: the belief's mass per particle of its node plus how well
    /// it explains the observation.
    score: f64,
}

/// A particle's world at the net's build level, in the particle's state,
/// settled (None: its cable does not fit the world's, or it does not
/// settle).
pub fn restore(
    source: &SceneSource,
    net: &Net,
    task: &Task,
    p: &Particle,
) -> Result<Option<PerturbedWorld>, NavigateError> {
    let mut pw = source.perturbed_world(task.grip, &task.start, net.header.build.level, p.seed)?;
    if p.nodes.len() != pw.world.state.nodes.len() {
        return Ok(None);
    }
    let gripper = p.gripper.to_isometry();
    let state = &mut pw.world.state;
    state.pose = nalgebra::Isometry3::from_parts(gripper.translation, gripper.rotation * pw.hold);
    for (v, x) in state.nodes.iter_mut().zip(&p.nodes) {
        *v = nalgebra::Vector3::new(x[0], x[1], x[2]);
    }
    state.forget_environment();
    let r = pw.settle()?;
    Ok((r.status == crate::sim::StepStatus::Converged).then_some(pw))
}

/// What a motion did to one particle: the node key it reached with the
/// wrench and distance there, or the risk that lost it.
enum Ran {
    Reached { key: NodeKey, wrench: [f64; 6], distance: f64, travel: f64 },
    Lost { risk: Risk, travel: f64 },
}

fn run(cx: &Context<'_>, pw: &mut PerturbedWorld, link_step: &Candidate) -> Result<Ran, NavigateError> {
    let mut travel = 0.0;
    let r = run_motion(
        pw,
        &link_step.step,
        link_step.press.as_ref(),
        link_step.target.as_deref(),
        cx.guard,
        &mut |o, _, _| travel += o.distance,
    )?;
    Ok(match r {
        MotionResult::Lost(risk) => Ran::Lost { risk, travel },
        MotionResult::Arrived(a) => Ran::Reached {
            key: key_of(pw, cx.task, &a.situation, &a.wrench),
            wrench: a.wrench,
            distance: a.distance,
            travel,
        },
    })
}

fn as_candidate(l: &Link) -> Candidate {
    Candidate { step: l.step.clone(), target: l.aim.clone(), press: l.press.clone() }
}

/// How well a re-run explains what the robot saw (log scale; None: not at
/// all).
fn explains(
    ran: &Ran,
    surprise: &Surprise<'_>,
    pooled: &Spread,
    sensors: &SensorModel,
    max_distance: f64,
) -> Option<f64> {
    match (surprise, ran) {
        (Surprise::Lost { risk, travel, .. }, Ran::Lost { risk: r, travel: t }) if r == risk => {
            // Travel read to the guarded moves' resolution.
            let z = (t - travel) / super::belief::DISTANCE_RESOLUTION;
            Some(-0.5 * z * z)
        }
        (Surprise::Unexplained { obs, .. }, Ran::Reached { wrench, distance, .. }) => {
            let one = Outcome {
                target: 0,
                count: 1,
                wrench_mean: *wrench,
                wrench_covariance: vec![0.0; 36],
                distance_mean: *distance,
                distance_sd: 0.0,
                gripper: None,
            };
            let lik = log_likelihood_outcome(&one, Some(pooled), obs, sensors);
            (lik > log_likelihood_outside(sensors, max_distance)).then_some(lik)
        }
        _ => None,
    }
}

/// The particles that explain the surprise, best first, with their worlds
/// in the state they reached, and the motions re-run to find them.
fn explaining(
    cx: &Context<'_>,
    before: &Belief,
    surprise: &Surprise<'_>,
) -> Result<(Vec<Restored>, usize), NavigateError> {
    let sources: Vec<(usize, f64)> = before
        .top(3)
        .into_iter()
        .filter(|(n, b)| *b >= MIN_SOURCE_MASS && !cx.net.nodes[*n].particles.is_empty())
        .collect();
    let link = match surprise {
        Surprise::Lost { link, .. } | Surprise::Unexplained { link, .. } => cx.net.links.get(*link),
        Surprise::Stuck => None,
    };
    let jobs: Vec<(&Particle, f64)> = sources
        .iter()
        .flat_map(|&(n, b)| {
            let ps = &cx.net.nodes[n].particles;
            let w = (b / ps.len() as f64).ln();
            ps.iter().map(move |p| (p, w))
        })
        .take(MOTION_BUDGET / 2)
        .collect();
    let max_distance = link.map_or(0.2, |l| l.step.max_distance_m);
    let replay = link.map(as_candidate);
    let done: Vec<Option<Restored>> = jobs
        .par_iter()
        .map(|&(p, w)| -> Result<Option<Restored>, NavigateError> {
            let Some(mut pw) = restore(cx.source, cx.net, cx.task, p)? else { return Ok(None) };
            let Some(c) = &replay else { return Ok(Some(Restored { pw, score: w })) };
            let ran = run(cx, &mut pw, c)?;
            Ok(explains(&ran, surprise, cx.pooled, cx.sensors, max_distance)
                .map(|s| Restored { pw, score: w + s }))
        })
        .collect::<Result<_, _>>()?;
    let mut kept: Vec<Restored> = done.into_iter().flatten().collect();
    // Stable: equal scores keep the particles' order.
    kept.sort_by(|a, b| b.score.total_cmp(&a.score));
    kept.truncate(EXPLAINING);
    let reruns = if replay.is_some() { jobs.len() } else { 0 };
    Ok((kept, reruns))
}

/// Expands the net from the particles that explain `surprise` (the belief
/// `before` being the one the surprising link was taken on, or the present
/// one when [`Surprise::Stuck`]). None: nothing explains it, or nothing
/// found leads back into the net with a value.
pub fn expand(
    cx: &Context<'_>,
    before: &Belief,
    surprise: &Surprise<'_>,
) -> Result<Option<Detour>, NavigateError> {
    let (mut kept, mut motions) = explaining(cx, before, surprise)?;
    let Some(best) = kept.first() else { return Ok(None) };
    let end = best.pw.world.model.grip.end;
    let situation = observe(&best.pw, cx.guard);
    let Some(end_state) = situation.end_state(end).cloned() else { return Ok(None) };
    let (p, _) = best.pw.end_point(end);
    let here = key_of(&best.pw, cx.task, &situation, &[0.0; 6]);
    let cands: Vec<Candidate> = candidates(cx.source.nominal(), &end_state, &p, cx.task.grip.distance)
        .into_iter()
        .filter(|c| c.step.command != Command::Open || here.goal)
        .collect();
    if cands.is_empty() {
        return Ok(None);
    }
    let fit = ((MOTION_BUDGET - motions) / cands.len()).max(1);
    kept.truncate(fit);
    let jobs: Vec<(usize, usize)> =
        (0..cands.len()).flat_map(|c| (0..kept.len()).map(move |k| (c, k))).collect();
    let results: Vec<Ran> = jobs
        .par_iter()
        .map(|&(c, k)| {
            let mut pw = cx.source.perturbed_world(
                cx.task.grip,
                &cx.task.start,
                cx.net.header.build.level,
                kept[k].pw.perturbation.seed,
            )?;
            pw.world.state = kept[k].pw.world.state.clone();
            run(cx, &mut pw, &cands[c])
        })
        .collect::<Result<_, _>>()?;
    motions += jobs.len();
    let value_of = |n: usize| if cx.net.nodes[n].goal { 1.0 } else { OFF_WAY * cx.policy.value[n] };
    let mut pick: Option<(f64, f64, Link)> = None;
    for (c, ran) in cands.iter().zip(results.chunks(kept.len())) {
        let mut by_node: BTreeMap<usize, (Vec<[f64; 6]>, Vec<f64>)> = BTreeMap::new();
        let mut risks = Risks::default();
        let mut travel = 0.0;
        for r in ran {
            match r {
                Ran::Reached { key, wrench, distance, travel: t } => {
                    travel += t;
                    if let Some(&n) = cx.keys.get(key) {
                        let e = by_node.entry(n).or_default();
                        e.0.push(*wrench);
                        e.1.push(*distance);
                    }
                }
                Ran::Lost { risk, travel: t } => {
                    travel += t;
                    risks.count(*risk);
                }
            }
        }
        let trials = ran.len();
        let value =
            by_node.iter().map(|(&n, (ws, _))| ws.len() as f64 * value_of(n)).sum::<f64>() / trials as f64;
        let travel = travel / trials as f64;
        if value <= super::policy::TIE
            || pick.as_ref().is_some_and(|(v, t, _)| !better(value, travel, *v, *t))
        {
            continue;
        }
        let outcomes: Vec<Outcome> = by_node
            .iter()
            .map(|(&target, (ws, ds))| {
                let (wrench_mean, wrench_covariance) = moments(ws);
                let (distance_mean, distance_sd) = mean_sd(ds);
                Outcome {
                    target,
                    count: ws.len(),
                    wrench_mean,
                    wrench_covariance,
                    distance_mean,
                    distance_sd,
                    gripper: None,
                }
            })
            .collect();
        let intended = outcomes.iter().max_by(|a, b| {
            (a.count as f64 * value_of(a.target)).total_cmp(&(b.count as f64 * value_of(b.target)))
        });
        let successes = intended.map_or(0, |o| o.count);
        let (lo, hi) = wilson_interval(successes, trials, 1.96);
        let link = Link {
            source: cx.net.start,
            step: c.step.clone(),
            press: c.press.clone(),
            aim: c.target.clone(),
            intended: intended.map(|o| o.target),
            class: None,
            trials,
            outcomes,
            risks,
            successes,
            success_interval: [lo, hi],
            recognition: None,
        };
        pick = Some((value, travel, link));
    }
    Ok(pick.map(|(value, _, link)| Detour { link, value, particles: kept.len(), motions }))
}
