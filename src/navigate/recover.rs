//! Recovery (DESIGN §10, issue 13), when the world has left the net: the
//! belief's outside mass above 0.5, a motion lost to a risk such as the
//! force limit, or no link with a positive value.
//!
//! - Blame: the first link since the last (re)start that left its target's
//!   own way in (after it the cable was in a state the net never simulated
//!   from), else the last one. It is left out of the policy for the rest of
//!   the trial (values recomputed): the world is deterministic, and the
//!   same motion from the same start would lead out again. A link lost to a
//!   risk takes its press variants (the same step and aim from the same
//!   node) with it: they were lost before their press would have begun.
//! - Retreat: straight up [`RETREAT_UP`], across to that height above the
//!   start pose in free space (the simulator moves in its own increments
//!   of at most 1 mm), down onto the start guarded, settle, and start
//!   again from the start node; at most
//!   [`super::RunOptions::max_recoveries`] times. A descent that the end's
//!   touch stops is a world whose cable rests on a face at the start: the
//!   start moves up (`Trial::retreat_to_start`; paper_block B at level 2,
//!   200 trials: the end rests on F1 at the start in 16, on F4 in 2).
//! - With [`super::RunOptions::expand`], the last recovery first expands
//!   the net online where the robot is ([`super::expand`]): simulates
//!   candidates from the particles that explain the surprise and runs the
//!   one that leads back into the net with the most value; a retreat if
//!   none does.

use nalgebra::{Isometry3, Translation3, Vector3};

use super::belief::{Belief, Observation, DISTANCE_RESOLUTION};
use super::expand::{self, Surprise};
use super::policy::Policy;
use super::report::StepRecord;
use super::run::{detour_words, risk_name, wrench_of, Drive, Trial};
use super::NavigateError;
use crate::contact::{ContactSituation, EnvPrimitive};
use crate::exec::motion::Risk;
use crate::sim::StepStatus;
use crate::skills::{MotionPrimitive, MoveStatus, Slope};

/// Where the particles of a free node in open space were (see
/// `Navigator::home`). An end free inside a bore is held by the bore's
/// walls around it: reached another way, it is not a motion in free space.
pub(super) fn home_of(node: &crate::net::Node) -> Option<(Isometry3<f64>, f64)> {
    let free = end_free(node);
    let outside = matches!(node.region, crate::net::Region::Open | crate::net::Region::Mouth(_));
    let first = node.particles.first().filter(|_| free && outside)?;
    let rotation = first.gripper.to_isometry().rotation;
    // One orientation (1e-6 rad): the return moves without turning.
    if node.particles.iter().any(|p| p.gripper.to_isometry().rotation.angle_to(&rotation) > 1e-6) {
        return None;
    }
    let n = node.particles.len() as f64;
    let at = |p: &crate::net::Particle| Vector3::from(p.gripper.position);
    let mean = node.particles.iter().map(at).sum::<Vector3<f64>>() / n;
    let spread = node.particles.iter().map(|p| (at(p) - mean).norm()).fold(0.0, f64::max);
    Some((Isometry3::from_parts(Translation3::from(mean), rotation), spread + DISTANCE_RESOLUTION))
}

/// Whether `node`'s manipulated part touches nothing but the gripper.
pub(super) fn end_free(node: &crate::net::Node) -> bool {
    node.situation.parse::<ContactSituation>().is_ok_and(|situation| {
        situation.states().iter().all(|s| matches!(s.env(), EnvPrimitive::Nothing | EnvPrimitive::Gripper))
    })
}

/// Whether the manipulated `end` touches nothing in `situation`.
pub(super) fn end_touches_nothing(situation: &ContactSituation, end: crate::dlo::CableEnd) -> bool {
    situation.end_state(end).is_none_or(|e| matches!(e.env(), EnvPrimitive::Nothing))
}

/// The retreat's first move: straight up, m.
pub const RETREAT_UP: f64 = 0.03;

/// A step of the trace that ran no link of the net: what it was, why it
/// stopped, how far its guarded move went (m) and the gripper's travel (m).
pub(super) struct StillStep {
    pub(super) kind: &'static str,
    pub(super) motion: String,
    pub(super) status: String,
    pub(super) distance: f64,
    pub(super) travel: f64,
}

/// What the last link showed, for an expansion ([`expand::Surprise`]): the
/// link, the belief it was taken on, and whether it was lost (risk, travel)
/// or what the sensors read.
pub(super) struct LastLink {
    pub(super) link: usize,
    pub(super) before: Belief,
    pub(super) lost: Option<(Risk, f64)>,
    pub(super) obs: Option<Observation>,
}

impl Trial<'_, '_> {
    /// Recovers from `cause` (see the module docs): Ok(None) to go on from
    /// the start (or from where an expansion's detour left the robot),
    /// Ok(Some(failure)) when the trial ends.
    pub(super) fn recover(&mut self, s: &mut Drive, cause: String) -> Result<Option<String>, NavigateError> {
        let nav = self.nav;
        let net = nav.net;
        if s.recoveries >= self.opts.max_recoveries {
            return Ok(Some("recoveries_exhausted".into()));
        }
        s.recoveries += 1;
        let lost_last = s.last.as_ref().filter(|x| x.lost.is_some()).map(|x| x.link);
        // The last recovery expands the net where the robot is (a retreat
        // would leave it one more attempt from the start).
        let last_resort = s.recoveries == self.opts.max_recoveries;
        if self.opts.expand && last_resort {
            let policy = s.replanned.as_ref().unwrap_or(&nav.policy);
            if self.detour(&mut s.belief, s.last.take(), policy, &cause, &mut s.pending)? {
                return Ok(None);
            }
        }
        let blame = s
            .chain
            .iter()
            .find(|(l, n)| n.is_some_and(|n| !net.nodes[n].goal && net.nodes[n].via != Some(*l)))
            .or(s.chain.last())
            .map(|(l, _)| *l);
        s.chain.clear();
        s.tried.clear();
        if let Some(l) = blame {
            s.banned[l] = true;
            if lost_last == Some(l) {
                // Lost before its press: its press variants would be too.
                nav.index.same_approach(l).iter().for_each(|&a| s.banned[a] = true);
            }
            s.replanned = Some(Policy::without(net, nav.policy.horizon, &s.banned));
        }
        let before = self.motion;
        let moved = match self.retreat_to_start()? {
            Ok(moved) => moved,
            Err(e) => return Ok(Some(e.into())),
        };
        s.belief = Belief::at(net.nodes.len(), net.start);
        s.last = None;
        if moved.is_some() {
            self.new_start(s);
        }
        let mut motion = format!("retreat up {} mm, to the start ({cause})", RETREAT_UP * 1e3);
        if let Some(up) = moved {
            motion.push_str(&format!(
                "; the end met a face coming down, the start is {:.0} mm higher",
                up * 1e3
            ));
        }
        self.record_at_rest("recovery", motion, cause, self.motion - before, &s.belief);
        Ok(None)
    }

    /// After the start moved: what the start's links did from the old one
    /// (a recovery's blame, a search's ban) says nothing of the new one,
    /// so they are back in the policy, and where the gripper stood at the
    /// nodes reached from the old one is forgotten.
    pub(super) fn new_start(&self, s: &mut Drive) {
        let net = self.nav.net;
        // Where the gripper stood at the nodes was reached from the old one.
        s.stood.clear();
        for (l, banned) in net.links.iter().zip(s.banned.iter_mut()) {
            if l.source == net.start {
                *banned = false;
            }
        }
        s.replanned = Some(Policy::without(net, self.nav.policy.horizon, &s.banned));
    }

    /// How far the end of the net's start particles hung above the face
    /// below along unit direction `d`: the mean landing distance of the
    /// start's plain approach along `d` (its intended outcome's, the
    /// least over such approaches), m; 0 without one.
    pub(super) fn start_landing(&self, d: &Vector3<f64>) -> f64 {
        let net = self.nav.net;
        net.links
            .iter()
            .filter(|l| l.source == net.start && l.step.slope == Slope::None)
            .filter(|l| l.step.primitive().is_some_and(|m| m.orientation.is_none()))
            .filter(|l| Vector3::from(l.step.direction).normalize().dot(d) > 1.0 - 1e-9)
            .filter_map(|l| l.outcomes.iter().find(|o| Some(o.target) == l.intended))
            .map(|o| o.distance_mean)
            .reduce(f64::min)
            .unwrap_or(0.0)
    }

    /// The retreat (module docs): up [`RETREAT_UP`], across to above the
    /// start (unguarded, in free space), and down onto it guarded. A
    /// descent the end's touch stops is a world whose cable rests on a
    /// face at the start (the start check of [`super::search`] from
    /// above) when the end was free before the stop and touches after it:
    /// the robot goes back up by the start's landing distance
    /// ([`Trial::start_landing`]) and that pose becomes the start. Any
    /// other stop: on down to the start unguarded, as before the check.
    /// Ok(Ok(Some(m))): the start moved up by m; Ok(Ok(None)): at the
    /// start; Ok(Err(cause)) when a move failed.
    fn retreat_to_start(&mut self) -> Result<Result<Option<f64>, &'static str>, NavigateError> {
        let start = self.start();
        let from = self.pw.gripper_pose();
        let up = Vector3::z();
        let lifted = Isometry3::from_parts(
            Translation3::from(from.translation.vector + up * RETREAT_UP),
            from.rotation,
        );
        let above = Translation3::from(up * RETREAT_UP) * start;
        if let Err(e) = self.go_via(&[lifted, above]) {
            return Ok(Err(e));
        }
        let down = self.pw.guarded_move(&MotionPrimitive::guarded(-up, 0.0, RETREAT_UP), &self.guard)?;
        self.motion += down.distance;
        self.counts += down.counts;
        let end = self.task.grip.end;
        // The end touched something on the way down (not the cable's body,
        // not a contact left behind).
        let touched = down.status == MoveStatus::SituationChanged
            && end_touches_nothing(&down.start, end)
            && !end_touches_nothing(&down.situation, end);
        match down.status {
            MoveStatus::SimulationFailed if down.sim_status != StepStatus::GripperCollision => {
                Ok(Err("simulation_failed"))
            }
            _ if touched => {
                // Back the way it came down (unguarded: its first increment
                // lifts the end off, a change the guard would stop at).
                let on = self.start_landing(&-up).max(DISTANCE_RESOLUTION);
                let here = self.pw.gripper_pose();
                if let Err(e) = self.go_via(&[Translation3::from(up * on) * here]) {
                    return Ok(Err(e));
                }
                let moved = self.pw.gripper_pose().translation.vector - start.translation.vector;
                self.start_shift += moved;
                self.start_moved = Some(moved);
                Ok(Ok(Some(moved.dot(&up))))
            }
            // Whatever else stopped it (the body's touch, the force guard):
            // on down to the start, unguarded, as the retreat always went.
            _ => Ok(self.go_via(&[start]).map(|()| None)),
        }
    }

    /// In free space, back to where the net's particles of free node
    /// `node` were (`home`, see `Navigator::home`) before running one of
    /// its links: nothing guides a free cable, so a free node's links are
    /// motions from its particles' gripper poses, and run from elsewhere
    /// they would miss what they aim at (paper_block A, level 1: after a
    /// motion that left the end free, +y toward F4 ran its whole 41 mm past
    /// the face while the belief, fooled by a free cable's wrench that
    /// looks like a light contact's, put the end on it).
    ///
    /// Three guarded moves: up [`RETREAT_UP`] above the higher of the two
    /// poses, across at that height, down onto `home`. Each stops at a
    /// contact (a change of situation), as every guarded move does. When
    /// none does, the cable is free where the node's particles were: the
    /// belief becomes certain of `node`. Ok(Err(cause)) when one stopped
    /// (`return_blocked`, or `simulation_failed`); the belief is kept.
    /// A touch-down search ([`super::search`]) returns the same way to a
    /// pose beside `home`; `note` ends the trace step's words.
    pub(super) fn go_home(
        &mut self,
        s: &mut Drive,
        node: usize,
        home: &Isometry3<f64>,
        note: &str,
    ) -> Result<Result<(), &'static str>, NavigateError> {
        let before = self.motion;
        let from = self.pw.gripper_pose().translation.vector;
        let to = home.translation.vector;
        let height = from.z.max(to.z) + RETREAT_UP;
        let legs = [
            Vector3::new(0.0, 0.0, height - from.z),
            Vector3::new(to.x - from.x, to.y - from.y, 0.0),
            Vector3::new(0.0, 0.0, to.z - height),
        ];
        let mut stop = Ok(());
        for leg in legs {
            let length = leg.norm();
            if length < 1e-9 {
                continue;
            }
            let o =
                self.pw.guarded_move(&MotionPrimitive::guarded(leg / length, 0.0, length), &self.guard)?;
            self.motion += o.distance;
            self.counts += o.counts;
            stop = match o.status {
                MoveStatus::MaxDistance => Ok(()),
                MoveStatus::SimulationFailed if o.sim_status != StepStatus::GripperCollision => {
                    Err("simulation_failed")
                }
                _ => Err("return_blocked"),
            };
            if stop.is_err() {
                break;
            }
        }
        if stop.is_ok() {
            s.belief = Belief::at(self.nav.net.nodes.len(), node);
            if node == self.nav.net.start {
                // Back at the start, an attempt begins: what the links
                // before did is no recovery's to blame (the last one that
                // left the cable free is the policy's to weigh again, and
                // left out if it repeats: `Drive::tried`).
                s.chain.clear();
            }
        }
        let motion =
            format!("return to n{node}'s pose in free space ({:.0} mm away){note}", (to - from).norm() * 1e3);
        let status = stop.err().unwrap_or("returned").to_string();
        self.record_at_rest("return", motion, status, self.motion - before, &s.belief);
        Ok(stop)
    }

    /// Through `poses` in straight lines, unguarded, and settle; Err(cause)
    /// when it fails.
    pub(super) fn go_via(&mut self, poses: &[Isometry3<f64>]) -> Result<(), &'static str> {
        for target in poses {
            let before = self.pw.gripper_pose();
            let r = self.pw.move_gripper(target).map_err(|_| "simulation_failed")?;
            self.counts.add_report(&r);
            self.motion += (target.translation.vector - before.translation.vector).norm();
            if r.status != StepStatus::Converged {
                return Err("retreat_failed");
            }
        }
        let r = self.pw.settle().map_err(|_| "simulation_failed")?;
        self.counts.add_report(&r);
        if r.status != StepStatus::Converged {
            return Err("retreat_failed");
        }
        Ok(())
    }

    /// Records a step that ran no link (a recovery's retreat, a return):
    /// the sensors read at rest, `belief` after it.
    pub(super) fn record_at_rest(
        &mut self,
        kind: &'static str,
        motion: String,
        status: String,
        travel: f64,
        belief: &Belief,
    ) {
        let w = self.pw.settle().map(|r| wrench_of(&r)).unwrap_or_default();
        self.record_still(StillStep { kind, motion, status, distance: 0.0, travel }, &w, belief);
    }

    /// Records a step that ran no link of the net, the gripper feeling
    /// `true_wrench` after it (the sensors read it with their noise).
    pub(super) fn record_still(&mut self, step: StillStep, true_wrench: &[f64; 6], belief: &Belief) {
        let (true_situation, true_node) = self.truth(true_wrench);
        let wrench = self.noisy(true_wrench);
        let observed_situation = self.report(&true_situation);
        let record = StepRecord {
            index: self.steps.len(),
            kind: step.kind,
            link: None,
            motion: step.motion,
            score: 0.0,
            status: step.status,
            distance_m: step.distance,
            travel_m: step.travel,
            wrench,
            observed_situation,
            true_node,
            true_situation,
            belief: self.nav.belief_entries(belief, self.opts.top),
            outside: belief.outside,
            entropy_bits: belief.entropy(),
        };
        self.record(record, belief, true_wrench);
    }

    /// Recovery by online expansion ([`expand`]): finds a detour from the
    /// particles that explain the surprise of `last` (or, stuck with no
    /// valued link, from the belief's own particles), runs it and updates
    /// `belief`. False when no detour was found (the caller retreats).
    fn detour(
        &mut self,
        belief: &mut Belief,
        last: Option<LastLink>,
        policy: &Policy,
        cause: &str,
        pending: &mut Option<String>,
    ) -> Result<bool, NavigateError> {
        let nav = self.nav;
        let (before, surprise) = match &last {
            Some(LastLink { link, before, lost: Some((risk, travel)), .. }) => {
                (before, Surprise::Lost { link: *link, risk: *risk, travel: *travel })
            }
            Some(LastLink { link, before, obs: Some(obs), .. }) if belief.outside > 0.5 => {
                (before, Surprise::Unexplained { link: *link, obs })
            }
            _ if belief.outside <= 0.5 => (&*belief, Surprise::Stuck),
            _ => return Ok(false),
        };
        let cx = expand::Context {
            source: self.source,
            net: nav.net,
            keys: &nav.keys,
            policy,
            task: &self.task,
            guard: &self.guard,
            sensors: &self.opts.sensors,
            pooled: &nav.index.pooled,
        };
        let Some(d) = expand::expand(&cx, before, &surprise)? else { return Ok(false) };
        let seen = self.motion_of(&d.link.step, d.link.press.as_ref(), d.link.aim.as_deref())?;
        if seen.lost == Some(Risk::SimulationFailed) {
            *pending = Some("simulation_failed".into());
            *belief = Belief { nodes: vec![0.0; nav.net.nodes.len()], outside: 1.0 };
        } else if let Some(risk) = seen.lost {
            *pending = Some(risk_name(risk).to_string());
        } else {
            *belief = Belief::after_detour(nav.net, &nav.index, &d.link, &seen.obs, &self.opts.sensors);
        }
        let mut words = detour_words(&d.link);
        words.push_str(&format!(
            " (expansion after {cause}: {} particles, {} motions, value {:.2})",
            d.particles, d.motions, d.value
        ));
        let step = self.step_record("expansion", None, words, d.value, &seen, belief);
        self.record(step, belief, &seen.true_wrench);
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(situation: &str, positions: &[[f64; 3]]) -> crate::net::Node {
        // The gripper of the paper's task A start: pitched 45 degrees.
        let (w, y) = (std::f64::consts::FRAC_PI_8.cos(), std::f64::consts::FRAC_PI_8.sin());
        crate::net::Node {
            situation: situation.into(),
            region: crate::net::Region::Open,
            pressed: false,
            goal: false,
            turn_deg: [0; 3],
            depth: 1,
            via: Some(0),
            particles: positions
                .iter()
                .map(|&position| crate::net::Particle {
                    seed: 0,
                    nodes: Vec::new(),
                    gripper: crate::pbd::PoseRecord { position, quaternion: [w, 0.0, y, 0.0] },
                })
                .collect(),
        }
    }

    #[test]
    fn a_free_node_is_at_home_where_its_particles_were() {
        // Three particles 3-4-5 around their mean: home at the mean, the
        // farthest 5 mm away, plus the 1 mm of a guarded move's increment.
        let free = node("V_S/N ∧ E/N ∧ E/G", &[[0.103, 0.204, 0.3], [0.097, 0.196, 0.3], [0.1, 0.2, 0.3]]);
        let (pose, reach) = home_of(&free).expect("a free node has a home");
        assert!((pose.translation.vector - Vector3::new(0.1, 0.2, 0.3)).norm() < 1e-12);
        assert!((reach - 0.006).abs() < 1e-12, "{reach}");
        let q = pose.rotation.quaternion();
        assert!((q.j - std::f64::consts::FRAC_PI_8.sin()).abs() < 1e-12);
        // An end on a face is guided by it: no home.
        assert!(home_of(&node("V_S/F1 ∧ E/N ∧ E/G", &[[0.1, 0.2, 0.3]])).is_none());
        // The body on a face and the end free: not free either.
        assert!(home_of(&node("V_S/N ∧ E/F4 ∧ E/N ∧ E/G", &[[0.1, 0.2, 0.3]])).is_none());
        // Free inside a bore: the bore's walls hold it, no motion in free space.
        let mut in_bore = free.clone();
        in_bore.region = crate::net::Region::InHole("A".into());
        assert!(home_of(&in_bore).is_none());
        // Particles held at two orientations: no one pose to return to.
        let mut turned = free.clone();
        turned.particles[1].gripper.quaternion = [1.0, 0.0, 0.0, 0.0];
        assert!(home_of(&turned).is_none());
    }
}
