//! In-hand calibration: where the held cable's end is, read from the
//! wrench the cable hangs with at the start.
//!
//! The uncertainty model (DESIGN §6) perturbs the held cable: its rest
//! curvature, its bending stiffness, where along it and at what angle it is
//! held. On paper_block B (held 0.12 m from V_E) a rest curvature of one
//! standard deviation, 2 1/m, alone bends the end 14 mm and 14 degrees
//! away from where the robot's model has it. The net's links were built
//! over that spread, but a world far out in it falls out of the net.
//!
//! - The robot holds still at the start for [`DWELL_SAMPLES`] samples of
//!   its wrench sensor and averages them (each component's noise over
//!   `sqrt(500)`). Nothing touches the cable there, so the wrench is the
//!   hanging cable's weight and its moment about the grip, which says
//!   where the weight hangs: how the cable bends and how it is tilted in
//!   the hand. If the model explains that reading, the robot rolls the
//!   hand by [`ROLL`] about the cable's axis at the grip and reads again:
//!   in one orientation the two moments are two numbers for six unknowns,
//!   and the roll turns the rest curvature against the sag. Where the two
//!   readings are not explained together (the rolled cable touches
//!   something), the first is used alone; a first reading the model does
//!   not explain (the cable rests on something) is not rolled, which would
//!   drag it.
//! - The robot's model of that reading: the nominal cable with six
//!   unknowns, `θ` = (rest curvature offset, 2 components, 1/m; grip tilt
//!   about the gripper's y and z, rad; ln of the bending stiffness factor;
//!   grip point offset along the cable, m), hanging at the start in free
//!   space, simulated by the rod solver. Their prior is the uncertainty
//!   model at the trial's level: a magnitude N(0, s) in a uniform direction
//!   is N(0, s²/2) per component.
//! - The estimate is the maximum a posteriori `θ` (Gauss-Newton on the
//!   whitened residuals and the prior, Jacobians by central differences of
//!   the simulation), and from it the end's pose in the gripper frame.
//! - The correction: a gripper-frame transform `D` such that the gripper at
//!   `P·D` holds the estimated cable with its end where the nominal cable's
//!   end is with the gripper at `P` (position and outward tangent), found
//!   by a few fixed-point steps through the simulation (the hanging shape
//!   changes as the hand turns). The robot then commands `P·D` wherever
//!   its model says `P`: the net's links, built on the nominal cable's end,
//!   start from where they were built. A link that turns the gripper turns
//!   it about the model's origin, `D⁻¹`'s in the real gripper frame, set as
//!   the guarded moves' tool centre point (`skills::GuardSettings::tcp`):
//!   about the real gripper's origin, a 45 degree turn would land the
//!   gripper `|(R1 - R0) t_D|`, about 6 mm, from `P1·D` (`tests/skills_tcp.rs`).
//! - The readings are in the gripper's frame, as a wrist sensor reads
//!   them (the closed loop's link readings, like the net's signatures, are
//!   in the clamped section's frame, which turns with the cable's tilt in
//!   the hand; the calibration does not lean on that).
//! - Readings the hanging model cannot explain (their whitened residual,
//!   the prior's terms left out, beyond the chi-square 0.999 quantile for
//!   six degrees a reading, e.g. the end resting on a face at the start)
//!   give no correction. The prior's terms measure how far out in the spread the
//!   world is, which is what the correction is for: a world 3 sd out in
//!   rest curvature alone sums to 18 (helper-17's review). A cable that
//!   only lightly touches something may pass.
//! - The prior is Gaussian per component, while a magnitude N(0, s) in a
//!   uniform direction has heavier tails (P(|κ| > 3 s) is 0.27 % against
//!   0.011 %): worlds far out are pulled toward the nominal, and their
//!   posterior sd is local.

use nalgebra::{DMatrix, DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;

use crate::dlo::Grip;
use crate::exec::{Perturbation, PerturbedWorld, SceneSource};
use crate::sim::{RodModel, RodState, StepOptions, StepStatus, Workspace};
use crate::skills::SimCounts;

use super::belief::{Belief, SensorModel};
use super::report::StepRecord;
use super::run::{standard_normal, wrench_of};
use super::run::{Trial, CALIBRATION_STREAM};
use super::NavigateError;

/// Samples of the wrench sensor averaged at the start: half a second at
/// 1 kHz, as exploration reads it at rest
/// ([`crate::explore::probe`]'s dwell).
pub const DWELL_SAMPLES: usize = crate::explore::robot::DWELL_SAMPLES;
/// The chi-square 0.999 quantile for `dof` degrees of freedom
/// (Wilson-Hilferty; 22.68 for 6, the exact 22.46): readings beyond it are
/// not a cable hanging free as modelled.
pub fn chi2_999(dof: usize) -> f64 {
    let k = dof.max(1) as f64;
    let z = 3.0902; // the normal's 0.999 quantile
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}
/// How far the hand rolls about the cable's axis at the grip for the
/// second reading, rad: the rest curvature's two components and the sag
/// load the two moments differently in the rolled hand (on paper_block A
/// and B at level 1, 60 worlds, 30 degrees brings the estimated end's
/// median error from 2.3 to 1.5 mm and from 4.5 to 3.2 mm).
pub const ROLL: f64 = 30.0 * std::f64::consts::PI / 180.0;
/// One averaged reading: where the gripper was, and the wrench (the
/// gripper's frame, N and N m).
pub type Reading = (Isometry3<f64>, [f64; 6]);
/// Unknowns of the hanging cable.
const N: usize = 6;
/// Gauss-Newton iterations at most.
const MAX_ITERATIONS: usize = 6;
/// Fixed-point steps for the correction.
const CORRECTION_STEPS: usize = 3;
/// The longest Gauss-Newton step, in prior sd (a trust region): a step
/// past it leaves the range the linearisation was taken over, and takes
/// the simulated cable to shapes far out in the prior.
const MAX_STEP: f64 = 2.0;

/// The six unknowns of the held cable, in the units of
/// [`crate::exec::Perturbation`] (ln of the stiffness factor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldCable(pub [f64; N]);

impl HeldCable {
    fn perturbation(&self, friction: f64) -> Perturbation {
        let t = &self.0;
        Perturbation {
            rest_curvature_offset: [t[0], t[1]],
            grip_tilt: [0.0, t[2], t[3]],
            bending_stiffness_factor: t[4].exp(),
            grip_distance_offset: t[5],
            ..Perturbation::nominal(friction, 0)
        }
    }
}

/// What the calibration found.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The estimated unknowns.
    pub cable: HeldCable,
    /// Their posterior standard deviations.
    pub sd: [f64; N],
    /// The whitened residual of the readings at the estimate, squared and
    /// summed (chi-square like, at most six degrees of freedom a reading).
    pub chi2: f64,
    /// The estimated end in the gripper frame, m, and its outward tangent.
    pub end: (Point3<f64>, Vector3<f64>),
    /// The nominal cable's end in the gripper frame, m, and its tangent.
    pub nominal_end: (Point3<f64>, Vector3<f64>),
    /// The gripper-frame correction `D` (identity when rejected).
    pub correction: Isometry3<f64>,
    /// Whether the readings were explained (`chi2` below [`chi2_999`] of
    /// their count) and the correction found.
    pub accepted: bool,
}

impl Calibration {
    /// The estimated end's offset from the nominal end, m, and the angle
    /// between their tangents, degrees.
    pub fn offset(&self) -> (f64, f64) {
        let (e, t) = &self.end;
        let (e0, t0) = &self.nominal_end;
        ((e - e0).norm(), t.angle(t0).to_degrees())
    }
}

/// The robot's model of its hanging cable, and the gripper pose its
/// correction is of.
pub struct HandModel<'a> {
    source: &'a SceneSource,
    grip: Grip,
    at: Isometry3<f64>,
    prior_sd: [f64; N],
    noise_sd: [f64; 6],
}

/// A minimum of the whitened objective: `u` (θ over its prior sd), the
/// residuals there and their Jacobian in the free unknowns.
type Minimum = ([f64; N], DVector<f64>, DMatrix<f64>);

/// What the model predicts for one `θ`: the sensor's reading and the end.
struct Hanging {
    wrench: [f64; 6],
    end: (Point3<f64>, Vector3<f64>),
}

impl<'a> HandModel<'a> {
    /// The model of the cable held as `grip` by a gripper at `at`, at
    /// uncertainty `level`, read by `sensors` averaged over
    /// [`DWELL_SAMPLES`].
    pub fn new(
        source: &'a SceneSource,
        grip: Grip,
        at: Isometry3<f64>,
        level: f64,
        sensors: &SensorModel,
    ) -> Self {
        let u = source.nominal().uncertainty();
        let half = std::f64::consts::FRAC_1_SQRT_2;
        let kappa = level * u.rest_curvature_sd * half;
        let tilt = level * u.grip_angle_sd_deg.to_radians() * half;
        let prior_sd =
            [kappa, kappa, tilt, tilt, level * u.bending_stiffness_log_sigma, level * u.grip_distance_sd];
        let (f, t) = averaged_sd(sensors);
        HandModel { source, grip, at, prior_sd, noise_sd: [f, f, f, t, t, t] }
    }

    /// The cable `cable` hanging from a gripper at `at` in free space;
    /// None where the simulator finds no equilibrium or refuses the
    /// cable (a hypothesis, not the robot's input).
    fn hang(&self, cable: &HeldCable, at: &Isometry3<f64>) -> Result<Option<Hanging>, NavigateError> {
        let nominal = self.source.nominal().cable();
        let p = cable.perturbation(nominal.friction);
        let Ok(model) = RodModel::new(&p.cable(nominal), p.grip(self.grip, nominal.length)) else {
            return Ok(None);
        };
        let clamp = at * p.hold();
        let Ok((state, r)) =
            RodState::new_hanging(&model, &clamp, &mut Workspace::new(), &StepOptions::default())
        else {
            return Ok(None);
        };
        if r.status != StepStatus::Converged {
            return Ok(None);
        }
        let (tip, tangent) = state.end_point(&model, self.grip.end);
        let end = (at.inverse() * tip, at.inverse_transform_vector(&tangent));
        Ok(Some(Hanging { wrench: in_gripper_frame(&p.hold(), &wrench_of(&r)), end }))
    }

    /// The whitened residuals of `readings` under `u` (θ over its prior
    /// sd), six a reading, then the prior's six: their squares sum to the
    /// MAP's objective.
    fn residuals(&self, readings: &[Reading], u: &[f64; N]) -> Result<Option<DVector<f64>>, NavigateError> {
        let theta = HeldCable(std::array::from_fn(|i| u[i] * self.prior_sd[i]));
        let mut v = Vec::with_capacity(6 * readings.len() + N);
        for (at, wrench) in readings {
            let Some(h) = self.hang(&theta, at)? else { return Ok(None) };
            v.extend((0..6).map(|i| (wrench[i] - h.wrench[i]) / self.noise_sd[i]));
        }
        v.extend(u.iter().copied());
        Ok(Some(DVector::from_vec(v)))
    }

    /// Gauss-Newton on the whitened objective from `u` (θ over its prior
    /// sd) on the unknowns `free`: the minimum found, its residuals and
    /// their Jacobian there. None when the simulator finds no equilibrium
    /// at `u`.
    fn descend(
        &self,
        readings: &[Reading],
        mut u: [f64; N],
        free: &[usize],
    ) -> Result<Option<Minimum>, NavigateError> {
        let Some(mut r) = self.residuals(readings, &u)? else { return Ok(None) };
        let mut jac = DMatrix::zeros(r.len(), free.len());
        let iterations = if free.is_empty() { 0 } else { MAX_ITERATIONS };
        'iterations: for _ in 0..iterations {
            // Central differences a tenth of a prior sd wide.
            const H: f64 = 0.1;
            for (c, &i) in free.iter().enumerate() {
                let (mut up, mut down) = (u, u);
                up[i] += H;
                down[i] -= H;
                let (Some(a), Some(b)) = (self.residuals(readings, &up)?, self.residuals(readings, &down)?)
                else {
                    break 'iterations;
                };
                jac.set_column(c, &((a - b) / (2.0 * H)));
            }
            let jt = jac.transpose();
            let Some(step) = (&jt * &jac).cholesky().map(|c| c.solve(&(-(&jt * &r)))) else { break };
            // Halve the step until the objective falls (at most 5 times),
            // from at most MAX_STEP.
            let mut scale = (MAX_STEP / step.amax()).min(1.0);
            let mut moved = false;
            for _ in 0..5 {
                let mut next = u;
                free.iter().enumerate().for_each(|(c, &i)| next[i] += scale * step[c]);
                match self.residuals(readings, &next)? {
                    Some(rn) if rn.norm_squared() < r.norm_squared() => {
                        (u, r, moved) = (next, rn, true);
                        break;
                    }
                    _ => scale *= 0.5,
                }
            }
            // Converged to a hundredth of a prior sd, or stuck.
            if !moved || scale * step.amax() < 1e-2 {
                break;
            }
        }
        Ok(Some((u, r, jac)))
    }

    /// The MAP estimate from averaged `readings`, and the correction of
    /// the model's pose. None when the simulator finds no equilibrium for
    /// the nominal cable.
    ///
    /// The descent starts at the prior's mean; a minimum that does not
    /// explain the reading is tried again from two prior sd out along each
    /// rest curvature component (the hanging shape is far from linear in
    /// curvature), and the best kept.
    pub fn calibrate(&self, readings: &[Reading]) -> Result<Option<Calibration>, NavigateError> {
        // Unknowns without spread (level 0) are known: kept at zero.
        let free: Vec<usize> = (0..N).filter(|&i| self.prior_sd[i] > 0.0).collect();
        let measured = 6 * readings.len();
        let Some(mut best) = self.descend(readings, [0.0; N], &free)? else { return Ok(None) };
        let starts = [(0, 2.0), (0, -2.0), (1, 2.0), (1, -2.0)];
        for (i, x) in starts.into_iter().filter(|(i, _)| free.contains(i)) {
            if best.1.norm_squared() < chi2_999(measured) {
                break;
            }
            let mut u = [0.0; N];
            u[i] = x;
            if let Some(found) = self.descend(readings, u, &free)? {
                if found.1.norm_squared() < best.1.norm_squared() {
                    best = found;
                }
            }
        }
        let (u, r, jac) = best;
        // Without a Jacobian (the first differences failed) nothing was
        // learnt: the prior's sd.
        let mut sd = self.prior_sd;
        if let Some(inv) = (jac.transpose() * &jac).try_inverse() {
            free.iter()
                .enumerate()
                .for_each(|(c, &i)| sd[i] = inv[(c, c)].max(0.0).sqrt() * self.prior_sd[i]);
        }
        let cable = HeldCable(std::array::from_fn(|i| u[i] * self.prior_sd[i]));
        let chi2 = r.rows(0, measured).norm_squared();
        let Some(nominal) = self.hang(&HeldCable([0.0; N]), &self.at)? else { return Ok(None) };
        let estimated = self.hang(&cable, &self.at)?;
        let correction = match (chi2 < chi2_999(measured), &estimated) {
            (true, Some(_)) => self.correction(&cable, &nominal.end)?,
            _ => None,
        };
        Ok(Some(Calibration {
            cable,
            sd,
            chi2,
            end: estimated.map_or(nominal.end, |h| h.end),
            nominal_end: nominal.end,
            accepted: correction.is_some(),
            correction: correction.unwrap_or_else(Isometry3::identity),
        }))
    }

    /// The gripper-frame `D` that puts `cable`'s end at `target` (gripper
    /// frame of the model's pose): the rigid motion about the end that
    /// brings its pose onto the target's, repeated as the hanging shape
    /// follows the turned hand.
    /// None where the simulator finds no equilibrium on the way.
    fn correction(
        &self,
        cable: &HeldCable,
        target: &(Point3<f64>, Vector3<f64>),
    ) -> Result<Option<Isometry3<f64>>, NavigateError> {
        let mut d = Isometry3::identity();
        for _ in 0..CORRECTION_STEPS {
            let Some(Hanging { end: (e, t), .. }) = self.hang(cable, &(self.at * d))? else {
                return Ok(None);
            };
            // In the frame of the model's gripper pose `at`: the end is at
            // d·e, pointing d·t; turn and shift it onto the target.
            let (e, t) = (d * e, d * t);
            let turn =
                UnitQuaternion::rotation_between(&t, &target.1).unwrap_or_else(UnitQuaternion::identity);
            let fix = Isometry3::from_parts(Translation3::from(target.0.coords - turn * e.coords), turn);
            d = fix * d;
        }
        Ok(Some(d))
    }
}

/// The standard deviations of a force and of a torque component read by
/// `sensors` averaged over [`DWELL_SAMPLES`], N and N m.
fn averaged_sd(sensors: &SensorModel) -> (f64, f64) {
    let k = (DWELL_SAMPLES as f64).sqrt();
    (sensors.force_sd / k, sensors.torque_sd / k)
}

/// A wrench `w` of the clamped section's frame (as the simulator reports
/// it) in the gripper's frame, the cable held turned by `hold` in it.
fn in_gripper_frame(hold: &UnitQuaternion<f64>, w: &[f64; 6]) -> [f64; 6] {
    let f = hold * Vector3::new(w[0], w[1], w[2]);
    let t = hold * Vector3::new(w[3], w[4], w[5]);
    [f.x, f.y, f.z, t.x, t.y, t.z]
}

/// The averaged reading of `pw`'s wrist sensor at rest (the gripper's
/// frame), with `sensors`' noise over [`DWELL_SAMPLES`] drawn from `rng`;
/// the settle's work is added to `counts`.
pub fn read_at_rest(
    pw: &mut PerturbedWorld,
    sensors: &SensorModel,
    rng: &mut ChaCha8Rng,
    counts: &mut SimCounts,
) -> Result<Option<[f64; 6]>, NavigateError> {
    let r = pw.settle()?;
    counts.add_report(&r);
    if r.status != StepStatus::Converged {
        return Ok(None);
    }
    // The world's own hold turns the reading: that is the sensor, not the
    // robot's knowledge.
    let w = in_gripper_frame(&pw.hold, &wrench_of(&r));
    let (f, t) = averaged_sd(sensors);
    Ok(Some(std::array::from_fn(|i| w[i] + standard_normal(rng) * if i < 3 { f } else { t })))
}

/// The true end's pose in `pw`'s gripper frame (for tests and reports).
pub fn true_end(pw: &PerturbedWorld, grip: Grip) -> (Point3<f64>, Vector3<f64>) {
    let (tip, tangent) = pw.end_point(grip.end);
    let g = pw.gripper_pose();
    (g.inverse() * tip, g.inverse_transform_vector(&tangent))
}

impl Trial<'_, '_> {
    /// The in-hand calibration (this module's): the robot holds still at
    /// the start and reads its averaged wrench; if that is a free hanging
    /// cable's, it rolls the hand by [`ROLL`] about the cable's axis and
    /// reads again, and estimates the held cable from both readings (from
    /// the first alone if the two are not explained together: the rolled
    /// cable may touch the environment); then it moves to the corrected
    /// start. A `calibrate` step of the trace. Err(cause) when the
    /// simulator cannot go on.
    pub(super) fn calibrate(&mut self) -> Result<Result<(), &'static str>, NavigateError> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.pw.perturbation.seed);
        rng.set_stream(CALIBRATION_STREAM);
        let start = self.start();
        let model = HandModel::new(self.source, self.task.grip, start, self.level, &self.opts.sensors);
        let Some(reading) = read_at_rest(&mut self.pw, &self.opts.sensors, &mut rng, &mut self.counts)?
        else {
            return Ok(Err("start_failed"));
        };
        self.dwell_s += DWELL_SAMPLES as f64 / crate::explore::robot::SENSOR_RATE_HZ;
        let mut c = model.calibrate(&[(start, reading)])?;
        let mut used = "one reading";
        // A cable that does not hang free is not rolled: the roll would
        // drag what touches, and a second reading cannot mend the first.
        if c.as_ref().is_some_and(|c| c.accepted) {
            let rolled = start * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), ROLL);
            if let Err(cause) = self.go_via(&[rolled]) {
                return Ok(Err(cause));
            }
            let Some(second) = read_at_rest(&mut self.pw, &self.opts.sensors, &mut rng, &mut self.counts)?
            else {
                return Ok(Err("start_failed"));
            };
            self.dwell_s += DWELL_SAMPLES as f64 / crate::explore::robot::SENSOR_RATE_HZ;
            let both = model.calibrate(&[(start, reading), (rolled, second)])?;
            if both.as_ref().is_some_and(|c| c.accepted) {
                (c, used) = (both, "two readings");
            } else {
                used = "the first reading (the rolled one is not a free cable's)";
            }
        }
        let before = self.motion;
        let accepted = c.as_ref().is_some_and(|c| c.accepted);
        let motion = match &c {
            Some(c) if c.accepted => {
                let (offset, angle) = c.offset();
                self.hand = c.correction;
                // The model's gripper origin, where its turns turn about.
                self.guard.tcp = Some(c.correction.inverse().translation.vector);
                format!(
                    "calibrate: from {used}, the end hangs {:.1} mm and {:.1} deg from the model's; the start corrected",
                    offset * 1e3,
                    angle
                )
            }
            Some(c) => {
                format!(
                    "calibrate: the hanging wrench is not a free cable's (chi2 {:.0}); no correction",
                    c.chi2
                )
            }
            None => "calibrate: the model's cable finds no equilibrium; no correction".to_string(),
        };
        if let Err(cause) = self.go_via(&[self.start()]) {
            return Ok(Err(cause));
        }
        // The step reads the averaged wrench, drawing nothing from the
        // loop's sensor and observer streams.
        let r = self.pw.settle()?;
        self.counts.add_report(&r);
        let true_wrench = wrench_of(&r);
        let (true_situation, true_node) = self.truth(&true_wrench);
        let belief = Belief::at(self.nav.net.nodes.len(), self.nav.net.start);
        let record = StepRecord {
            index: self.steps.len(),
            kind: "calibrate",
            link: None,
            motion,
            score: 0.0,
            status: if accepted { "corrected" } else { "rejected" }.into(),
            distance_m: 0.0,
            travel_m: self.motion - before,
            wrench: reading,
            observed_situation: None,
            true_node,
            true_situation,
            belief: self.nav.belief_entries(&belief, self.opts.top),
            outside: belief.outside,
            entropy_bits: belief.entropy(),
        };
        self.record(record, &belief, &true_wrench);
        Ok(Ok(()))
    }
}
