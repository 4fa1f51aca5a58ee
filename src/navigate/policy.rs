//! Navigation: a policy on the net (DESIGN §10.3), acting on the belief.
//!
//! **Value iteration** for `V(n)`, the probability of reaching a goal node
//! within `H` steps: `V_0(n) = 1` on goal nodes, 0 elsewhere;
//! `V_k(n) = 1` on goal nodes, else `max_l Σ_o p(o) V_{k-1}(o)` over the
//! links `l` leaving `n`, with `p(o) = count_o / trials` (the particles a
//! link lost to its risks reach nothing).
//!
//! A stay at the source is worth the source's best *other* link (its
//! `Q_{k-1}`), not the source's value: in a trial's fixed world the link
//! would do again what it did (the run's cycle rule leaves it out when
//! chosen twice), so retries are not independent draws. Counted as the
//! source's value, a link that stays half the time was worth `1 - 0.5^H`
//! of its other half: paper_block A's net of build seed 2 valued its start
//! at 0.756 on a route through a 16-of-32 stay, and 30 % of 200 trials at
//! level 1 got through on the first attempt; with the rule, 0.555. The
//! other link's own stays are worth nothing there: both have stayed, and
//! the cycle rule leaves out each when chosen again (exact for two
//! staying links of a node, conservative for more; helper-21's review
//! found two links that stay half the time valued `1 - 0.5^H` as
//! retries of each other). The stay is credited in full, as it was
//! before the rule: it leaves the cable in the node it began in.
//!
//! Of the other outcomes, only those that continue their target's own way
//! in count in full: an outcome at a goal node, or one reaching a node
//! whose `via` is this link. A node's links
//! were simulated from the particles of its way in (`net::build`); reached
//! another way, the cable is in another state than they were simulated
//! from, and what they do there is unknown (the pessimism of QMDP below,
//! applied to the net's own semantics, as `net::path::best_path` does).
//! Such an outcome keeps [`OFF_WAY`] of its target's value rather than
//! none: with none, the policy has no second route once a trial's first
//! one failed (on paper_block A at level 1, 40 trials: 0.45 with 0, 0.55
//! with 0.1 to 0.6, 0.20 with 1, i.e. trusting every outcome alike).
//! `H` defaults to twice the length
//! of the net's most reliable path, or 20 without one. Ties (within
//! [`TIE`]) go to the link of least expected motion: its outcomes'
//! distance means plus the expected motion of the nodes they reach, under
//! the same probabilities. The values depend on the net alone: they are
//! computed once per net ([`Policy::new`]), and acting is a pass over the
//! belief.
//!
//! **QMDP** over links: `Q(n, l) = Σ_o p(o) V_{H-1}(o)` when `l` leaves
//! `n`, 0 otherwise, and the chosen link is `argmax_l Σ_n b(n) Q(n, l)`
//! (= `argmax_l b(source(l)) Q(source(l), l)`, so a pass over the nodes'
//! best links). QMDP assumes the state will be known after one step, so it
//! ignores the value of information: it never chooses a motion for what it
//! would reveal. Where the belief is split, the pessimism (a motion taken
//! from the wrong node is worth nothing: its effect there is unknown, as
//! the net never simulated it) keeps it from betting on unlikely nodes: a
//! link scores in proportion to the mass of its own source, so the robot
//! acts from where it most probably is, and the next observation sorts out
//! the rest.

use crate::net::path::best_path;
use crate::net::Net;

use super::belief::Belief;

/// The fraction of a node's value an outcome keeps when it reaches the
/// node another way than the node's own way in (see the module docs).
pub const OFF_WAY: f64 = 0.5;

/// Two values closer than this are a tie.
pub const TIE: f64 = 1e-9;

/// The policy of a net: per-link Q values and per-node best links.
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {
    /// The horizon H.
    pub horizon: usize,
    /// V_H(n).
    pub value: Vec<f64>,
    /// Expected motion to the goal under the policy, m.
    pub motion: Vec<f64>,
    /// Q(source(l), l) for each link.
    pub q: Vec<f64>,
    /// Expected motion of each link (its outcomes' distances plus the
    /// expected motion of what they reach), m.
    pub link_motion: Vec<f64>,
    /// The best link of each node (None: no link leaves it, or it is a goal).
    pub best: Vec<Option<usize>>,
}

/// The default horizon of a net: twice its most reliable path, or 20.
pub fn default_horizon(net: &Net) -> usize {
    best_path(net).map_or(20, |p| (2 * p.links.len()).max(1))
}

/// Whether (q, motion) beats (bq, bmotion).
pub(super) fn better(q: f64, motion: f64, bq: f64, bmotion: f64) -> bool {
    q > bq + TIE || ((q - bq).abs() <= TIE && motion < bmotion)
}

impl Policy {
    /// Value iteration on `net` over `horizon` steps (see the module docs).
    pub fn new(net: &Net, horizon: usize) -> Self {
        Self::without(net, horizon, &[])
    }

    /// The same with the links marked in `banned` left out (a trial's
    /// links that led it out of the net: its world is deterministic, the
    /// same motion from the same state would do the same again).
    pub fn without(net: &Net, horizon: usize, banned: &[bool]) -> Self {
        let off_way = OFF_WAY;
        let n = net.nodes.len();
        let goal: Vec<bool> = net.nodes.iter().map(|x| x.goal).collect();
        let mut value: Vec<f64> = goal.iter().map(|&g| if g { 1.0 } else { 0.0 }).collect();
        let mut motion = vec![0.0; n];
        let mut by_source: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, l) in net.links.iter().enumerate() {
            if l.source < n && !banned.get(i).copied().unwrap_or(false) {
                by_source[l.source].push(i);
            }
        }
        // A stay continues with the source's best other link, its own stays
        // worth nothing (`q0` of the last iteration; see the module docs).
        let other_best = |node: usize, link: usize, q: &[f64], m: &[f64]| -> (f64, f64) {
            let mut b: Option<usize> = None;
            for &k in by_source[node].iter().filter(|&&k| k != link) {
                if b.is_none_or(|b| better(q[k], m[k], q[b], m[b])) {
                    b = Some(k);
                }
            }
            b.map_or((0.0, 0.0), |b| (q[b], m[b]))
        };
        // (Q, motion) and the same with stays worth nothing (q0, m0).
        type Backup = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);
        let backup = |value: &[f64], motion: &[f64], q0_last: &[f64], m0_last: &[f64]| -> Backup {
            let nl = net.links.len();
            let (mut q, mut m, mut q0, mut m0) = (vec![0.0; nl], vec![0.0; nl], vec![0.0; nl], vec![0.0; nl]);
            for (i, l) in net.links.iter().enumerate() {
                let trials = l.trials.max(1) as f64;
                for o in l.outcomes.iter().filter(|o| o.target < n) {
                    let p = o.count as f64 / trials;
                    if o.target == l.source && !goal[o.target] {
                        let (v, rest) = other_best(l.source, i, q0_last, m0_last);
                        q[i] += p * v;
                        m[i] += p * (o.distance_mean + rest);
                        m0[i] += p * o.distance_mean;
                    } else {
                        // Only along a node's own way in do its links
                        // continue the states they were simulated from.
                        let along = goal[o.target] || net.nodes[o.target].via == Some(i);
                        let v = if along { 1.0 } else { off_way } * value[o.target];
                        let rest = o.distance_mean + motion[o.target];
                        q[i] += p * v;
                        m[i] += p * rest;
                        q0[i] += p * v;
                        m0[i] += p * rest;
                    }
                }
            }
            (q, m, q0, m0)
        };
        let mut best = vec![None; n];
        let (mut q, mut link_motion) = (vec![0.0; net.links.len()], vec![0.0; net.links.len()]);
        let (mut q0, mut m0) = (vec![0.0; net.links.len()], vec![0.0; net.links.len()]);
        for _ in 0..horizon {
            // Q from V_{k-1}; V_k from Q.
            (q, link_motion, q0, m0) = backup(&value, &motion, &q0, &m0);
            for node in 0..n {
                if goal[node] {
                    continue;
                }
                let mut b: Option<usize> = None;
                for &l in &by_source[node] {
                    if b.is_none_or(|b| better(q[l], link_motion[l], q[b], link_motion[b])) {
                        b = Some(l);
                    }
                }
                best[node] = b;
            }
            for node in 0..n {
                if let (false, Some(b)) = (goal[node], best[node]) {
                    value[node] = q[b];
                    motion[node] = link_motion[b];
                }
            }
        }
        Policy { horizon, value, motion, q, link_motion, best }
    }

    /// The link QMDP chooses on `belief` and its score `Σ_n b(n) Q(n, l)`
    /// (None: no link has a positive score).
    pub fn choose(&self, belief: &Belief) -> Option<(usize, f64)> {
        let mut pick: Option<(usize, f64, f64)> = None;
        for (node, &b) in belief.nodes.iter().enumerate() {
            let Some(l) = self.best.get(node).copied().flatten() else { continue };
            if b <= 0.0 {
                continue;
            }
            let score = b * self.q[l];
            if score <= 0.0 {
                continue;
            }
            let m = self.link_motion[l];
            if pick.is_none_or(|(_, s, pm)| better(score, m, s, pm)) {
                pick = Some((l, score, m));
            }
        }
        pick.map(|(l, s, _)| (l, s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn better_orders_by_value_then_motion() {
        assert!(better(0.5, 1.0, 0.4, 0.0));
        assert!(!better(0.4, 0.0, 0.5, 1.0));
        assert!(better(0.5, 0.1, 0.5 + TIE / 2.0, 0.2));
        assert!(!better(0.5, 0.3, 0.5, 0.2));
    }

    #[test]
    fn an_empty_belief_chooses_nothing() {
        let p = Policy {
            horizon: 1,
            value: vec![0.0],
            motion: vec![0.0],
            q: vec![],
            link_motion: vec![],
            best: vec![None],
        };
        assert_eq!(p.choose(&Belief { nodes: vec![1.0], outside: 0.0 }), None);
    }
}
