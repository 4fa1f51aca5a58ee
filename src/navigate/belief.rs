//! Localisation: a belief over the net's nodes plus an explicit "outside
//! the net" mass (DESIGN §10.2), predicted by the chosen link's outcome
//! model and corrected by the likelihood of what the sensors saw.
//!
//! **Predict** with link `l` (source `s`): the mass on `s` moves along
//! `l`'s outcomes with add-one (Dirichlet) smoothing, with one more
//! category for "left the net":
//!
//! `p(o) = (count_o + 1) / (trials + |O| + 1)`,
//! `p(outside) = (lost + 1) / (trials + |O| + 1)`, `lost = trials - Σ count_o`
//!
//! (the particles the link lost to its risks), so that an outcome seen
//! once is never certain and an unseen way out of the net keeps a mass.
//! Mass on another node `n` moves along `n`'s *twin* of `l`, a link from
//! `n` with the very same motion (same program step, press and aim), when
//! the net has one: the same motion from another node of the belief.
//! Without a twin the motion's effect from `n` is unknown and its mass goes
//! outside. Mass already outside stays outside.
//!
//! **Correct**: every predicted hypothesis (a node reached by a link's
//! outcome, with that outcome's signature) is weighed by the likelihood of
//! the observation:
//! - wrench: Student's t with the outcome's mean and a covariance that
//!   shrinks its particles' own toward the spread pooled over the link's
//!   outcomes ([`Spread`]; over the whole net's when the link has fewer
//!   than [`PRIOR_DOF`] degrees of freedom), the posterior predictive of
//!   a normal under a prior worth [`PRIOR_DOF`] particles:
//!   `((n - 1) S + 7 P) / (n - 1 + 7) x (1 + 1/n)` for `n` particles of
//!   sample covariance `S` and pooled `P`. An outcome seen by a handful of
//!   the net's 32 particles would otherwise claim a precision its worlds
//!   do not have: on paper_block B, 40 trials, the true node was the
//!   belief's most likely one after 74 % of the links without it. Then the
//!   sensor noise's (diagonal, [`SensorModel::force_sd`],
//!   [`SensorModel::torque_sd`]) is added and each diagonal entry floored
//!   at `(floor_factor x sensor sd)^2`. A covariance estimated from
//!   `n - 1 + 7` particles' worth gives the predictive tails of Student's
//!   t of as many degrees of freedom ([`log_student`]; a normal, as the
//!   first version had, called a stiff contact's 4.9 N reading on
//!   paper_block B "outside" at the node the world was in, and the robot
//!   retreated from there);
//!   In a trial at another uncertainty level than the net's build, the
//!   particles' part (before the sensor noise) is scaled by the square of
//!   the levels' ratio ([`SensorModel::spread_scale`]): a world perturbed
//!   twice as much spreads its wrench and distance about twice as far.
//! - distance: the same t with the outcome's mean and variance
//!   `var + r^2`, `var` shrunk (and scaled) as the wrench's, `r` = 1 mm, the resolution
//!   of a guarded move's increments;
//! - the situation observer, when on: `1 - e` when it reports the
//!   hypothesis's situation, `e / (M - 1)` otherwise (`M` the net's
//!   distinct situations, `e` its error rate, 0.1);
//! - outside the net: uniform densities over what the sensors can read
//!   (each force axis in ±force limit, each torque axis in ±force limit x
//!   [`TORQUE_ARM`], the distance in [0, the motion's maximal distance])
//!   and `1 / M` for the observer;
//! - the gripper's position, when read: not a likelihood but a gate
//!   ([`super::stance`]): a hypothesis whose outcome's particles stood
//!   beyond the chi-square 0.999 quantile from it counts as outside.
//!
//! The move's stop status is reported but not weighed: the net records no
//! status per outcome. Everything is computed in logarithms and normalised
//! by log-sum-exp, so that a surprising reading cannot underflow the
//! belief to zero.

use std::collections::HashMap;

use nalgebra::{Matrix3, Matrix6, Vector6};

use crate::net::{Link, Net, Outcome};

/// Lever over which the outside-the-net torque range is spread from the
/// force limit, m.
pub const TORQUE_ARM: f64 = 0.05;

/// Resolution of a guarded move's distance: its increment, m.
pub const DISTANCE_RESOLUTION: f64 = 1e-3;

/// What the robot's sensors are like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorModel {
    /// Force noise sd, N (DESIGN §10: 0.05).
    pub force_sd: f64,
    /// Torque noise sd, N m (0.002).
    pub torque_sd: f64,
    /// Floor of each wrench variance, as a multiple of the sensor sd.
    pub floor_factor: f64,
    /// The situation observer's error rate (used when it is on).
    pub observer_error: f64,
    /// The force guard's limit, N (the outside range).
    pub force_limit: f64,
    /// The trial's uncertainty level over the net's build level: the
    /// outcomes' spreads of wrench and distance, from the build's worlds,
    /// scale with it (linearly in sd, as a response to perturbations of
    /// that size; the sensor's own noise does not).
    pub spread_scale: f64,
}

impl Default for SensorModel {
    fn default() -> Self {
        SensorModel {
            force_sd: 0.05,
            torque_sd: 0.002,
            floor_factor: 2.0,
            observer_error: 0.1,
            force_limit: 5.0,
            spread_scale: 1.0,
        }
    }
}

/// What the robot saw at the end of one link.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The noisy gripper wrench `[fx, fy, fz, tx, ty, tz]`, N and N m.
    pub wrench: [f64; 6],
    /// Distance the guarded move travelled, m.
    pub distance: f64,
    /// The situation observer's report, when it is on.
    pub situation: Option<String>,
    /// Where the gripper is, in the model's frame (the pose the robot's
    /// model commanded), m; None: not weighed ([`super::stance`]).
    pub gripper: Option<[f64; 3]>,
}

/// The belief: a probability per node and one for "outside the net".
#[derive(Clone, Debug, PartialEq)]
pub struct Belief {
    /// Probability of each node (index into the net's nodes).
    pub nodes: Vec<f64>,
    /// Probability that the world is in no node of the net.
    pub outside: f64,
}

/// One predicted hypothesis: the node, its prior mass, and the outcome
/// signature it would be seen with (None: outside the net).
type Hypothesis<'a> = (Option<usize>, f64, Option<(&'a Outcome, &'a Spread)>);

/// What a belief needs of the net beyond the net itself: twins of each
/// link and the observer's situation count, computed once per net.
#[derive(Clone, Debug)]
pub struct NetIndex {
    /// For each link, its motion group.
    group_of: Vec<usize>,
    /// Each group's links by source node.
    groups: Vec<HashMap<usize, usize>>,
    /// Distinct situations of the net (M).
    pub situations: usize,
    /// Each link's prior spread of its outcomes' signatures.
    spreads: Vec<Spread>,
    /// The whole net's: the prior of a link with too few particles, and of
    /// motions that are no link of the net.
    pub pooled: Spread,
    /// For each link, the links from the same node that move alike up to
    /// their press (the same step and aim).
    approach_of: Vec<usize>,
    approaches: Vec<Vec<usize>>,
}

/// The weight of the pooled spread against an outcome's own particles,
/// in particles: d + 1 = 7 for the wrench's d = 6 components, the least
/// that keeps a scaled-inverse-Wishart prior proper.
pub const PRIOR_DOF: f64 = 7.0;

/// The spread of signatures within outcomes, pooled over outcomes: the
/// prior an outcome's few particles are shrunk toward (see the module
/// docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Spread {
    /// Pooled wrench covariance, N^2 ... N^2 m^2.
    pub wrench: Matrix6<f64>,
    /// Pooled distance variance, m^2.
    pub distance_var: f64,
    /// Its degrees of freedom: the sum of (count - 1) over the outcomes.
    pub dof: f64,
    /// Pooled covariance of the gripper's position at the stop, m^2
    /// ([`super::stance`]; zero where the net recorded none).
    pub gripper: Matrix3<f64>,
}

impl Spread {
    /// The pooled within-outcome spread of `outcomes`.
    pub fn pooled<'a>(outcomes: impl Iterator<Item = &'a Outcome>) -> Spread {
        let outcomes: Vec<&Outcome> = outcomes.collect();
        let mut wrench = Matrix6::zeros();
        let (mut distance_var, mut dof) = (0.0, 0.0);
        for o in outcomes.iter().filter(|o| o.count >= 2 && o.wrench_covariance.len() == 36) {
            let k = (o.count - 1) as f64;
            if o.wrench_covariance.iter().chain([&o.distance_sd]).any(|v| !v.is_finite()) {
                continue;
            }
            wrench += Matrix6::from_row_slice(&o.wrench_covariance) * k;
            distance_var += o.distance_sd.powi(2) * k;
            dof += k;
        }
        if dof > 0.0 {
            wrench /= dof;
            distance_var /= dof;
        }
        let gripper = super::stance::pooled(outcomes.iter().copied());
        Spread { wrench, distance_var, dof, gripper }
    }
}

impl NetIndex {
    /// Indexes `net`.
    pub fn new(net: &Net) -> Self {
        let mut by_motion: HashMap<String, usize> = HashMap::new();
        let mut groups: Vec<HashMap<usize, usize>> = Vec::new();
        let mut group_of = Vec::with_capacity(net.links.len());
        for (i, l) in net.links.iter().enumerate() {
            let sig = motion_signature(l);
            let g = *by_motion.entry(sig).or_insert_with(|| {
                groups.push(HashMap::new());
                groups.len() - 1
            });
            groups[g].entry(l.source).or_insert(i);
            group_of.push(g);
        }
        let mut sits: Vec<&str> = net.nodes.iter().map(|n| n.situation.as_str()).collect();
        sits.sort_unstable();
        sits.dedup();
        let pooled = Spread::pooled(net.links.iter().flat_map(|l| l.outcomes.iter()));
        let spreads = net
            .links
            .iter()
            .map(|l| {
                let own = Spread::pooled(l.outcomes.iter());
                if own.dof >= PRIOR_DOF {
                    own
                } else {
                    pooled.clone()
                }
            })
            .collect();
        let mut by_approach: HashMap<(usize, String), usize> = HashMap::new();
        let mut approaches: Vec<Vec<usize>> = Vec::new();
        let mut approach_of = Vec::with_capacity(net.links.len());
        for (i, l) in net.links.iter().enumerate() {
            let mut step = l.step.clone();
            step.situation.clear();
            step.transition = None;
            let sig = serde_json::to_string(&(step, &l.aim)).unwrap_or_default();
            let a = *by_approach.entry((l.source, sig)).or_insert_with(|| {
                approaches.push(Vec::new());
                approaches.len() - 1
            });
            approaches[a].push(i);
            approach_of.push(a);
        }
        NetIndex { group_of, groups, situations: sits.len().max(1), spreads, pooled, approach_of, approaches }
    }

    /// The links from `link`'s source that move as it does up to their
    /// press (itself included): lost before its press, any of them would
    /// have been lost alike.
    pub fn same_approach(&self, link: usize) -> &[usize] {
        self.approach_of.get(link).map_or(&[], |&a| &self.approaches[a])
    }

    /// The link from `node` with the same motion as `link` (None: none).
    pub fn twin(&self, link: usize, node: usize) -> Option<usize> {
        self.groups[*self.group_of.get(link)?].get(&node).copied()
    }
}

/// The motion of a link, with its situation (the intended target's) left
/// out: two links are twins when they move alike.
fn motion_signature(l: &Link) -> String {
    let mut step = l.step.clone();
    step.situation.clear();
    step.transition = None;
    serde_json::to_string(&(step, &l.press, &l.aim)).unwrap_or_default()
}

/// The smoothed probabilities of a link's outcomes (in its order) and of
/// leaving the net (see the module docs).
pub fn outcome_probabilities(link: &Link) -> (Vec<f64>, f64) {
    let seen: usize = link.outcomes.iter().map(|o| o.count).sum();
    let lost = link.trials.saturating_sub(seen);
    let total = (link.trials.max(seen) + link.outcomes.len() + 1) as f64;
    let p = link.outcomes.iter().map(|o| (o.count as f64 + 1.0) / total).collect();
    (p, (lost as f64 + 1.0) / total)
}

/// The log-density of the observed wrench and distance under `o`, its
/// particles' spread shrunk toward `prior` when given (see the module
/// docs).
pub fn log_likelihood_outcome(
    o: &Outcome,
    prior: Option<&Spread>,
    obs: &Observation,
    sensors: &SensorModel,
) -> f64 {
    let mut cov = Matrix6::<f64>::zeros();
    if o.wrench_covariance.len() == 36 {
        for i in 0..6 {
            for j in 0..6 {
                let v = o.wrench_covariance[6 * i + j];
                cov[(i, j)] = if v.is_finite() { v } else { 0.0 };
            }
        }
    }
    let mut distance_var = o.distance_sd.powi(2);
    // The covariance estimated from this many particles' worth: the
    // predictive's tails are Student's t of as many degrees of freedom.
    let mut dof = f64::INFINITY;
    if let Some(p) = prior.filter(|p| p.dof > 0.0) {
        // The posterior predictive of a normal with a scaled-inverse-
        // Wishart prior of PRIOR_DOF particles: the spread shrunk toward
        // the pooled one, widened by the mean's own uncertainty.
        let k = o.count.saturating_sub(1) as f64;
        let n = o.count.max(1) as f64;
        let widen = (1.0 + 1.0 / n) / (k + PRIOR_DOF);
        cov = (cov * k + p.wrench * PRIOR_DOF) * widen;
        distance_var = (distance_var * k + p.distance_var * PRIOR_DOF) * widen;
        dof = k + PRIOR_DOF;
    }
    let scale = sensors.spread_scale.powi(2);
    cov *= scale;
    distance_var *= scale;
    for i in 0..6 {
        let sd = if i < 3 { sensors.force_sd } else { sensors.torque_sd };
        cov[(i, i)] += sd * sd;
        cov[(i, i)] = cov[(i, i)].max((sensors.floor_factor * sd).powi(2));
    }
    let r = Vector6::from_fn(|i, _| obs.wrench[i] - o.wrench_mean[i]);
    let wrench = match cov.cholesky() {
        Some(ch) => {
            let z = ch.l().solve_lower_triangular(&r).unwrap_or(r);
            let log_det: f64 = (0..6).map(|i| ch.l()[(i, i)].ln()).sum::<f64>() * 2.0;
            log_student(z.norm_squared(), log_det, 6.0, dof)
        }
        // Not positive definite (a covariance that is not one): its diagonal.
        None => (0..6)
            .map(|i| {
                let v = cov[(i, i)];
                -0.5 * (r[i] * r[i] / v + (std::f64::consts::TAU * v).ln())
            })
            .sum(),
    };
    let var = distance_var + DISTANCE_RESOLUTION.powi(2);
    let d = obs.distance - o.distance_mean;
    wrench + log_student(d * d / var, var.ln(), 1.0, dof)
}

/// The log-density of a `d`-dimensional Student's t of `dof` degrees of
/// freedom with covariance `C` (finite for `dof` > 2; a normal for `dof`
/// infinite), at a point of squared Mahalanobis distance `q` under `C`,
/// `log_det` = ln |C|. Its scale is `C (dof - 2) / dof`.
pub fn log_student(q: f64, log_det: f64, d: f64, dof: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    if !dof.is_finite() {
        return -0.5 * (q + log_det + d * tau.ln());
    }
    let nu = dof.max(2.5);
    // The scale's: Mahalanobis distance and determinant.
    let c = nu / (nu - 2.0);
    let (q, log_det) = (q * c, log_det - d * c.ln());
    ln_gamma(0.5 * (nu + d))
        - ln_gamma(0.5 * nu)
        - 0.5 * d * (nu * 0.5 * tau).ln()
        - 0.5 * log_det
        - 0.5 * (nu + d) * (q / nu).ln_1p()
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, nine terms: about 15 digits).
pub fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 - x) = π / sin(π x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let a = G[1..].iter().enumerate().fold(G[0], |a, (i, g)| a + g / (x + i as f64 + 1.0));
    0.5 * std::f64::consts::TAU.ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The log-density of the observed wrench and distance outside the net
/// (uniform, see the module docs), for a motion of at most `max_distance`.
pub fn log_likelihood_outside(sensors: &SensorModel, max_distance: f64) -> f64 {
    let f = 2.0 * sensors.force_limit;
    let t = 2.0 * sensors.force_limit * TORQUE_ARM;
    -(3.0 * f.ln() + 3.0 * t.ln() + max_distance.max(DISTANCE_RESOLUTION).ln())
}

fn observer_log(report: Option<&str>, situation: Option<&str>, m: usize, e: f64) -> f64 {
    let Some(report) = report else { return 0.0 };
    match situation {
        None => -(m as f64).ln(),
        Some(s) if s == report => (1.0 - e).ln(),
        Some(_) if m > 1 => (e / (m - 1) as f64).ln(),
        Some(_) => f64::NEG_INFINITY,
    }
}

/// Weighs predicted hypotheses by the likelihood of `obs` and normalises
/// (see the module docs); all zero: certainly outside the net.
fn correct(
    net: &Net,
    index: &NetIndex,
    hyp: &[Hypothesis<'_>],
    max_distance: f64,
    obs: &Observation,
    sensors: &SensorModel,
) -> Belief {
    let m = index.situations;
    let report = obs.situation.as_deref();
    let logs: Vec<f64> = hyp
        .iter()
        .map(|&(node, prior, o)| {
            if prior <= 0.0 {
                return f64::NEG_INFINITY;
            }
            let sig = match o {
                Some((o, prior)) => log_likelihood_outcome(o, Some(prior), obs, sensors),
                None => log_likelihood_outside(sensors, max_distance),
            };
            let sit = node.map(|n| net.nodes[n].situation.as_str());
            prior.ln() + sig + observer_log(report, sit, m, sensors.observer_error)
        })
        .collect();
    let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut out = Belief { nodes: vec![0.0; net.nodes.len()], outside: 0.0 };
    if !top.is_finite() {
        out.outside = 1.0;
        return out;
    }
    // A hypothesis whose particles stood far from the gripper joins the
    // outside ([`super::stance`]).
    let gated = |o: Option<(&Outcome, &Spread)>| match (o, &obs.gripper) {
        (Some((o, prior)), Some(at)) => super::stance::beyond(o, &prior.gripper, at, sensors),
        _ => false,
    };
    let mut total = 0.0;
    for (&(node, _, o), &lg) in hyp.iter().zip(&logs) {
        let w = (lg - top).exp();
        total += w;
        match node.filter(|_| !gated(o)) {
            Some(n) => out.nodes[n] += w,
            None => out.outside += w,
        }
    }
    out.nodes.iter_mut().for_each(|p| *p /= total);
    out.outside /= total;
    out
}

impl Belief {
    /// Certainty at node `node` of a net of `n` nodes.
    pub fn at(n: usize, node: usize) -> Self {
        let mut nodes = vec![0.0; n];
        if let Some(p) = nodes.get_mut(node) {
            *p = 1.0;
        }
        Belief { nodes, outside: 0.0 }
    }

    /// The predicted hypotheses of taking `link` (see the module docs).
    fn predict<'a>(&self, net: &'a Net, index: &'a NetIndex, link: usize) -> Vec<Hypothesis<'a>> {
        let mut hyp: Vec<Hypothesis<'a>> = Vec::new();
        let mut outside = self.outside;
        for (n, &b) in self.nodes.iter().enumerate() {
            if b <= 0.0 {
                continue;
            }
            let l = if net.links.get(link).is_some_and(|l| l.source == n) {
                Some(link)
            } else {
                index.twin(link, n)
            };
            let Some(l) = l else {
                outside += b;
                continue;
            };
            let spread = &index.spreads[l];
            let l = &net.links[l];
            let (p, lost) = outcome_probabilities(l);
            for (o, p) in l.outcomes.iter().zip(p) {
                hyp.push((Some(o.target), b * p, Some((o, spread))));
            }
            outside += b * lost;
        }
        hyp.push((None, outside, None));
        hyp
    }

    /// The belief after taking `link` and seeing `obs` (see the module
    /// docs): predict, then correct. A belief whose every hypothesis has
    /// zero likelihood becomes certain that the world is outside the net.
    pub fn update(
        &self,
        net: &Net,
        index: &NetIndex,
        link: usize,
        obs: &Observation,
        sensors: &SensorModel,
    ) -> Belief {
        let hyp = self.predict(net, index, link);
        let max_distance = net.links.get(link).map_or(0.2, |l| l.step.max_distance_m);
        correct(net, index, &hyp, max_distance, obs, sensors)
    }

    /// The belief after a motion that is no link of the net but was
    /// simulated from the state the robot is in (an online expansion's
    /// `detour`, whose outcomes are nodes of `net`), seeing `obs`: all the
    /// mass moves along the detour's outcomes, smoothed as a link's, then
    /// the same correction.
    pub fn after_detour(
        net: &Net,
        index: &NetIndex,
        detour: &Link,
        obs: &Observation,
        sensors: &SensorModel,
    ) -> Belief {
        let (p, lost) = outcome_probabilities(detour);
        let mut hyp: Vec<Hypothesis<'_>> = detour
            .outcomes
            .iter()
            .zip(p)
            .map(|(o, p)| (Some(o.target), p, Some((o, &index.pooled))))
            .collect();
        hyp.push((None, lost, None));
        correct(net, index, &hyp, detour.step.max_distance_m, obs, sensors)
    }

    /// The `k` most likely nodes with their probabilities, most likely
    /// first (ties: the lower index).
    pub fn top(&self, k: usize) -> Vec<(usize, f64)> {
        let mut v: Vec<(usize, f64)> =
            self.nodes.iter().copied().enumerate().filter(|(_, p)| *p > 0.0).collect();
        let by = |a: &(usize, f64), b: &(usize, f64)| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0));
        if v.len() > k {
            v.select_nth_unstable_by(k, by);
            v.truncate(k);
        }
        v.sort_by(by);
        v
    }

    /// Shannon entropy of the belief (outside counted as one more
    /// state), bits.
    pub fn entropy(&self) -> f64 {
        self.nodes
            .iter()
            .chain(std::iter::once(&self.outside))
            .filter(|p| **p > 0.0)
            .map(|p| -p * p.log2())
            .sum()
    }

    /// The probability that a goal node is reached.
    pub fn goal_mass(&self, net: &Net) -> f64 {
        self.nodes.iter().zip(&net.nodes).filter(|(_, n)| n.goal).map(|(p, _)| p).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(target: usize, count: usize, fz: f64, d: f64) -> Outcome {
        Outcome {
            target,
            count,
            wrench_mean: [0.0, 0.0, fz, 0.0, 0.0, 0.0],
            wrench_covariance: vec![0.0; 36],
            distance_mean: d,
            distance_sd: 0.0,
            gripper: None,
        }
    }

    #[test]
    fn smoothing_sums_to_one_and_keeps_a_lost_mass() {
        let mut l: Link = serde_json::from_value(serde_json::json!({
            "source": 0, "step": crate::pbd::ProgramStep::still(crate::pbd::Command::Nop, String::new(), None),
            "intended": null, "class": null, "trials": 10, "outcomes": [], "risks": {
                "force_limit": 0, "gripper_collision": 0, "cable_lost": 0, "simulation_failed": 0},
            "successes": 0, "success_interval": [0.0, 1.0]
        }))
        .unwrap();
        l.outcomes = vec![outcome(1, 6, 0.0, 0.0), outcome(2, 2, 0.0, 0.0)];
        let (p, lost) = outcome_probabilities(&l);
        assert!((p[0] - 7.0 / 13.0).abs() < 1e-12 && (p[1] - 3.0 / 13.0).abs() < 1e-12);
        assert!((lost - 3.0 / 13.0).abs() < 1e-12);
    }

    #[test]
    fn likelihood_prefers_the_nearer_outcome_and_beats_outside_near_it() {
        let s = SensorModel::default();
        let obs = Observation {
            wrench: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            distance: 0.01,
            situation: None,
            gripper: None,
        };
        let near = log_likelihood_outcome(&outcome(1, 1, 1.02, 0.01), None, &obs, &s);
        let far = log_likelihood_outcome(&outcome(2, 1, 2.0, 0.01), None, &obs, &s);
        assert!(near > far);
        assert!(near > log_likelihood_outside(&s, 0.05));
        assert!(far < log_likelihood_outside(&s, 0.05));
    }

    #[test]
    fn a_trial_at_twice_the_level_spreads_the_outcome_twice_as_far() {
        // Two particles of variance 0.04 N^2 on each force axis (torques
        // 1e-6 N^2 m^2), distance sd 2 mm; no prior: a normal. The sensor
        // noise (0.05 N, 0.002 N m) adds to the scaled spread and the
        // floors (twice the sensor sd) bound it below.
        let mut o = with_cov(2, 0.04, 0.002);
        o.distance_mean = 0.01;
        for i in 3..6 {
            o.wrench_covariance[7 * i] = 1e-6;
        }
        let obs = Observation {
            wrench: [0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
            distance: 0.013,
            situation: None,
            gripper: None,
        };
        let normal = |x: f64| {
            let (f, t) =
                (x * x * 0.04 + 0.05f64.powi(2), (x * x * 1e-6 + 0.002f64.powi(2)).max(0.004f64.powi(2)));
            let d = x * x * 0.002f64.powi(2) + 1e-6;
            let n = |r: f64, v: f64| -0.5 * (r * r / v + (std::f64::consts::TAU * v).ln());
            n(0.3, f) + 2.0 * n(0.0, f) + 3.0 * n(0.0, t) + n(0.003, d)
        };
        for x in [1.0, 2.0] {
            let s = SensorModel { spread_scale: x, ..SensorModel::default() };
            let got = log_likelihood_outcome(&o, None, &obs, &s);
            assert!((got - normal(x)).abs() < 1e-9, "level ratio {x}: {got} against {}", normal(x));
        }
    }

    fn with_cov(count: usize, var: f64, dsd: f64) -> Outcome {
        let mut o = outcome(0, count, 0.0, 0.0);
        for i in 0..6 {
            o.wrench_covariance[7 * i] = var;
        }
        o.distance_sd = dsd;
        o
    }

    #[test]
    fn pooled_spread_weighs_outcomes_by_their_degrees_of_freedom() {
        // (3 - 1) x 1 and (5 - 1) x 4 over 2 + 4 = 6 degrees of freedom: 3;
        // the single particle adds none.
        let os = [with_cov(3, 1.0, 0.001), with_cov(5, 4.0, 0.002), with_cov(1, 100.0, 0.1)];
        let p = Spread::pooled(os.iter());
        assert_eq!(p.dof, 6.0);
        assert!((p.wrench[(0, 0)] - 3.0).abs() < 1e-12 && p.wrench[(0, 1)] == 0.0);
        assert!((p.distance_var - (2.0 * 1e-6 + 4.0 * 4e-6) / 6.0).abs() < 1e-18);
    }

    #[test]
    fn ln_gamma_and_student_against_closed_forms() {
        let mut fact: f64 = 1.0;
        for n in 1..25 {
            // Γ(n) = (n - 1)!
            assert!((ln_gamma(f64::from(n)) - fact.ln()).abs() < 1e-10, "{n}");
            fact *= f64::from(n);
        }
        let pi = std::f64::consts::PI;
        assert!((ln_gamma(0.5) - pi.sqrt().ln()).abs() < 1e-12);
        assert!((ln_gamma(0.25) - 3.625_609_908_221_908_f64.ln()).abs() < 1e-10);
        // 1-D: integrates to one, has the variance asked (3 dof, variance
        // 2: the trapezoid over +-400 leaves tails of about 3e-5 and 0.15
        // of the variance), and is the normal for infinite dof.
        let (var, nu) = (2.0_f64, 3.0);
        let h = 0.01;
        let xs = (-40_000..=40_000).map(|i| f64::from(i) * h);
        let (mass, second) = xs.fold((0.0, 0.0), |(m, s), x| {
            let p = log_student(x * x / var, var.ln(), 1.0, nu).exp() * h;
            (m + p, s + p * x * x)
        });
        assert!((mass - 1.0).abs() < 1e-4, "{mass}");
        assert!((second - var).abs() < 0.2, "{second}");
        let normal = -0.5 * (0.7 + var.ln() + (2.0 * pi).ln());
        assert!((log_student(0.7, var.ln(), 1.0, f64::INFINITY) - normal).abs() < 1e-12);
        assert!((log_student(0.7, var.ln(), 1.0, 1e9) - normal).abs() < 1e-6);
    }

    #[test]
    fn a_single_particle_is_read_with_the_pooled_spread() {
        // One particle (no spread of its own) under a pooled variance v:
        // the predictive variance is v (1 + 1/1) = 2 v per axis, on top of
        // the sensor noise; the 6-D Student's t written by hand beside it.
        let s = SensorModel::default();
        let v = 0.04;
        let prior = Spread {
            wrench: Matrix6::identity() * v,
            distance_var: 1e-6,
            dof: 20.0,
            gripper: Matrix3::zeros(),
        };
        let o = outcome(0, 1, 0.0, 0.01);
        let obs = Observation {
            wrench: [0.1, 0.0, 0.3, 0.0, 0.0, 0.0],
            distance: 0.0105,
            situation: None,
            gripper: None,
        };
        let got = log_likelihood_outcome(&o, Some(&prior), &obs, &s);
        // Student's t of 0 + 7 degrees of freedom, scale var (7 - 2) / 7:
        // Γ(6.5) / Γ(3.5) = 5.5 4.5 3.5 (6-D) and Γ(4) / Γ(3.5) (1-D).
        let nu: f64 = 7.0;
        let c = (nu - 2.0) / nu;
        let (fv, tv) = (2.0 * v + s.force_sd.powi(2), 2.0 * v + s.torque_sd.powi(2));
        let dv = 2.0 * 1e-6 + DISTANCE_RESOLUTION.powi(2);
        let q = (0.1f64.powi(2) + 0.3f64.powi(2)) / (fv * c);
        let log_det = 3.0 * (fv * c).ln() + 3.0 * (tv * c).ln();
        let pi = std::f64::consts::PI;
        let wrench =
            (5.5f64 * 4.5 * 3.5).ln() - 3.0 * (nu * pi).ln() - 0.5 * log_det - 6.5 * (1.0 + q / nu).ln();
        let gamma_4_over_3_5 = 6.0 / (15.0 / 8.0 * pi.sqrt());
        let distance = gamma_4_over_3_5.ln()
            - 0.5 * (nu * pi * dv * c).ln()
            - 4.0 * (1.0 + 0.0005f64.powi(2) / (dv * c) / nu).ln();
        let want = wrench + distance;
        assert!((got - want).abs() < 1e-9, "{got} against {want}");
        // Without the prior the same particle claims the sensor's
        // precision: the same residual costs it more.
        let exact = Observation { wrench: [0.0; 6], distance: 0.01, ..obs.clone() };
        let drop = |p: Option<&Spread>| {
            log_likelihood_outcome(&o, p, &exact, &s) - log_likelihood_outcome(&o, p, &obs, &s)
        };
        // By hand, a normal at the floors (0.1 N)^2 and the distance's 1 mm:
        // (0.1^2 + 0.3^2) / 0.01 / 2 + 0.5^2 / 1 / 2 = 5.125.
        assert!((drop(None) - 5.125).abs() < 1e-9, "{}", drop(None));
        assert!(drop(None) > 3.0 * drop(Some(&prior)), "{} {}", drop(None), drop(Some(&prior)));
    }

    #[test]
    fn top_and_entropy() {
        let b = Belief { nodes: vec![0.25, 0.5, 0.0, 0.25], outside: 0.0 };
        assert_eq!(b.top(2), vec![(1, 0.5), (0, 0.25)]);
        assert!((b.entropy() - 1.5).abs() < 1e-12);
    }
}
