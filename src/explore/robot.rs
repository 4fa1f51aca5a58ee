//! The robot as exploration drives it: its gripper commands in the
//! perturbed world, and what it may read back (its own gripper pose, each
//! guarded move's stop status and distance, and its wrench sensor read at
//! rest), never the world itself. The motion it made is summed as the
//! closed loop sums it (gripper path length, m; robot time at
//! [`crate::exec::ROBOT_SPEED`]), plus the time it held still to read.
//!
//! **The wrench sensor** has the closed loop's noise
//! ([`crate::navigate::SensorModel`]: 0.05 N and 0.002 N m per sample) at
//! [`SENSOR_RATE_HZ`], drawn from the world's seed on its own stream. Held
//! still for [`DWELL_SAMPLES`] samples, the robot averages them: the mean
//! of `k` independent samples has `1/sqrt(k)` of a sample's sd, drawn here
//! as one normal so scaled (the same distribution, `k` times cheaper).

use nalgebra::{Isometry3, Translation3, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;

use super::ExploreError;
use crate::exec::PerturbedWorld;
use crate::sim::{StepStatus, Wrench};
use crate::skills::{GuardSettings, MotionPrimitive, MoveOutcome, MoveStatus, SimCounts};

/// Lift off the face between probes, m: clears the rim an end fell over
/// (its drop is about a millimetre) with margin.
pub const LIFT: f64 = 0.004;
/// Retreat after first contact before the fine press, m.
pub const BACK_OFF: f64 = 0.001;
/// The fine press's increment, m: the straight end is axially stiff
/// (about 10 N per mm at level 1), so the 1 mm increments of a guarded
/// move overshoot any contact force; 0.05 mm keeps the preload near its
/// target.
pub const PRESS_INCREMENT: f64 = 5e-5;
/// The preload the end is pressed onto the face with, N.
pub const PRESS_FORCE: f64 = 1.0;
/// The wrench sensor's sample rate, Hz (force-torque sensors on robot
/// arms stream at 1 to 7 kHz; the lower end).
pub const SENSOR_RATE_HZ: f64 = 1000.0;
/// Samples averaged in a reading at rest: half a second, which brings a
/// contact point located at the 1 N preload to about 0.2 mm (the force's
/// 0.05 N over the 60 mm lever and the torque's 0.002 N m, each over
/// `sqrt(500)`).
pub const DWELL_SAMPLES: usize = 500;
/// The least normal force a sliding contact is located from, N: seven
/// standard deviations of an increment's averaged force noise (0.05 N over
/// `sqrt(50)` samples of a millimetre at 20 mm/s).
pub const MIN_CONTACT_FORCE: f64 = 0.05;
/// The last pressed increments of a slide its contact offset is averaged
/// over: the offset drifts by about a millimetre over 20 mm of sliding.
pub const SLIDE_WINDOW: usize = 5;
/// The ChaCha stream of exploration's wrench noise.
pub const EXPLORE_SENSOR_STREAM: u64 = 0x6578_706c; // "expl"

/// How a press onto a face came out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Gripper travel to the first contact, m.
    pub distance: f64,
    /// Whether the press reached its preload.
    pub pressed: bool,
}

/// The robot: the world it acts in and what it spent.
pub struct Robot<'w> {
    /// The world (the robot only commands it and reads its own pose and
    /// move outcomes).
    pub pw: &'w mut PerturbedWorld,
    /// The guarded moves' settings.
    pub guard: GuardSettings,
    /// Gripper path length so far, m.
    pub motion: f64,
    /// The simulator's work.
    pub counts: SimCounts,
    /// Time held still reading the sensor, s.
    pub dwell_s: f64,
    sensor: crate::navigate::SensorModel,
    noise: ChaCha8Rng,
}

impl<'w> Robot<'w> {
    /// The robot in `pw` with `guard`.
    pub fn new(pw: &'w mut PerturbedWorld, guard: GuardSettings) -> Self {
        let mut noise = ChaCha8Rng::seed_from_u64(pw.perturbation.seed);
        noise.set_stream(EXPLORE_SENSOR_STREAM);
        let sensor = crate::navigate::SensorModel::default();
        Robot { pw, guard, motion: 0.0, counts: SimCounts::default(), dwell_s: 0.0, sensor, noise }
    }

    /// The gripper's position, m.
    pub fn position(&self) -> Vector3<f64> {
        self.pw.gripper_pose().translation.vector
    }

    /// The robot reading its sensor without noise: the calibration in the
    /// robot's own nominal model, which is computed, not measured.
    pub fn exact(mut self) -> Self {
        self.sensor.force_sd = 0.0;
        self.sensor.torque_sd = 0.0;
        self
    }

    /// `w` (world frame) as the sensor reads it averaged over `samples`
    /// noisy samples.
    fn noisy(&mut self, w: &Wrench, samples: f64) -> Wrench {
        let k = samples.max(1.0).sqrt();
        let (fs, ts) = (self.sensor.force_sd / k, self.sensor.torque_sd / k);
        let noise = &mut self.noise;
        let mut draw = |sd: f64| Vector3::from_fn(|_, _| crate::navigate::run::standard_normal(noise) * sd);
        Wrench { force: w.force + draw(fs), torque: w.torque + draw(ts) }
    }

    /// The wrench read at rest where the gripper is, averaged over
    /// [`DWELL_SAMPLES`] noisy samples (world frame, N and N m).
    pub fn read_wrench(&mut self) -> Result<Wrench, ExploreError> {
        let r = self.pw.settle()?;
        self.counts.add_report(&r);
        if r.status != StepStatus::Converged {
            return Err(ExploreError::Simulation(r.status));
        }
        self.dwell_s += DWELL_SAMPLES as f64 / SENSOR_RATE_HZ;
        let w = self.pw.world_wrench(&r.wrench);
        Ok(self.noisy(&w, DWELL_SAMPLES as f64))
    }

    /// Where the end touched the plane of normal `n` at `height` (m) in
    /// the last increments of slide `o`, which started with the gripper at
    /// `from` (m) along `dir`: each increment's wrench, read as the samples streamed
    /// over it at [`crate::exec::ROBOT_SPEED`] and averaged, located by
    /// [`contact_point`] against `free` (the wrench with the cable hanging
    /// free); their offsets from the gripper averaged with weights of the
    /// normal force squared (a located point's error goes as one over it)
    /// over the last [`SLIDE_WINDOW`] increments pressed by at least
    /// [`MIN_CONTACT_FORCE`]; that mean offset from the gripper of the last
    /// of them, m. None when no increment was pressed so.
    pub fn sliding_contact(
        &mut self,
        from: &Vector3<f64>,
        dir: &Vector3<f64>,
        o: &MoveOutcome,
        free: &Wrench,
        n: &Vector3<f64>,
        height: f64,
    ) -> Option<Vector3<f64>> {
        let dir = dir.try_normalize(1e-12)?;
        // (offset from the gripper, weight, distance along the slide) of
        // the pressed run
        // that ends at the drop.
        let mut run: Vec<(Vector3<f64>, f64, f64)> = Vec::new();
        let (mut previous, mut gap) = (0.0, false);
        for s in &o.wrench_trace {
            let samples = (s.distance - previous).abs() / crate::exec::ROBOT_SPEED * SENSOR_RATE_HZ;
            previous = s.distance;
            let w = self.pw.world_wrench(&s.wrench);
            let w = self.noisy(&w, samples);
            let f_n = (w.force - free.force).dot(n);
            let at = from + dir * s.distance;
            match contact_point(&at, &w, free, n, height).filter(|_| f_n >= MIN_CONTACT_FORCE) {
                Some(c) => {
                    if std::mem::take(&mut gap) {
                        run.clear();
                    }
                    run.push((c - at, f_n * f_n, s.distance));
                }
                None => gap = true,
            }
        }
        let window = &run[run.len().saturating_sub(SLIDE_WINDOW)..];
        let weight: f64 = window.iter().map(|x| x.1).sum();
        let offset = window.iter().map(|x| x.0 * x.1).sum::<Vector3<f64>>() / weight;
        // The end followed the gripper, lightly pressed, from the window's
        // last increment to the last before the drop.
        let n_trace = o.wrench_trace.len();
        let before_drop = o.wrench_trace.get(n_trace.checked_sub(2)?).map_or(0.0, |s| s.distance);
        let last = window.last()?.2.max(0.0);
        Some(from + dir * before_drop.max(last) + offset)
    }

    /// A guarded move with `guard`.
    pub fn guarded_with(
        &mut self,
        p: &MotionPrimitive,
        guard: &GuardSettings,
    ) -> Result<MoveOutcome, ExploreError> {
        let o = self.pw.guarded_move(p, guard)?;
        self.motion += o.distance.abs();
        self.counts += o.counts;
        if o.status == MoveStatus::SimulationFailed {
            return Err(ExploreError::Simulation(o.sim_status));
        }
        Ok(o)
    }

    /// A guarded move with the robot's settings.
    pub fn guarded(&mut self, p: &MotionPrimitive) -> Result<MoveOutcome, ExploreError> {
        let g = self.guard;
        self.guarded_with(p, &g)
    }

    /// Moves the gripper straight to `to` (same orientation) in free space.
    pub fn move_to(&mut self, to: Vector3<f64>) -> Result<(), ExploreError> {
        let from = self.pw.gripper_pose();
        let target = Isometry3::from_parts(Translation3::from(to), from.rotation);
        let r = self.pw.move_gripper(&target)?;
        self.counts.add_report(&r);
        self.motion += (to - from.translation.vector).norm();
        if r.status != StepStatus::Converged {
            return Err(ExploreError::Simulation(r.status));
        }
        Ok(())
    }

    /// Moves the gripper by `by` in free space.
    pub fn move_by(&mut self, by: Vector3<f64>) -> Result<(), ExploreError> {
        let p = self.position();
        self.move_to(p + by)
    }

    /// Descends along `down` (unit) at most `max` (m) until the end meets
    /// something (the situation changes or the force guard trips), then
    /// backs off [`BACK_OFF`] and presses on with [`PRESS_INCREMENT`] to
    /// [`PRESS_FORCE`]. None when nothing was met.
    pub fn press_on(&mut self, down: Vector3<f64>, max: f64) -> Result<Option<Contact>, ExploreError> {
        let o = self.guarded(&MotionPrimitive::guarded(down, 0.0, max))?;
        if !matches!(o.status, MoveStatus::SituationChanged | MoveStatus::WrenchLimit) {
            return Ok(None);
        }
        let distance = o.distance;
        self.guarded(&MotionPrimitive::transfer(-down, BACK_OFF))?;
        let fine = GuardSettings { increment: PRESS_INCREMENT, ..self.guard };
        let p = self.guarded_with(&MotionPrimitive::press(down, PRESS_FORCE, 3.0 * BACK_OFF), &fine)?;
        Ok(Some(Contact { distance, pressed: p.status == MoveStatus::ForceReached }))
    }

    /// Pushes the end along `down` in steps until the gripper went `depth`
    /// (m) or the end is stuck (a step that moves less than a millimetre):
    /// the gripper travel made.
    pub fn push_in(&mut self, down: Vector3<f64>, depth: f64) -> Result<f64, ExploreError> {
        // The travel is read as the end's depth: a loaded end is held.
        let absolute = GuardSettings { unload: 0.0, ..self.guard };
        let mut done = 0.0;
        while done < depth - 1e-9 {
            let o = self.guarded_with(&MotionPrimitive::guarded(down, 0.0, depth - done), &absolute)?;
            done += o.distance;
            if o.status == MoveStatus::WrenchLimit || o.distance < 1e-3 {
                break;
            }
        }
        Ok(done)
    }
}

/// Where a single contact force acts, from the gripper wrench (intrinsic
/// contact sensing): the wrench `w` read with the gripper at `g` minus the
/// wrench `free` read with the cable hanging free is the contact force `f`
/// and its moment `(p - g) x f` about the grip point (world frame; the
/// cable's weight and shape barely change between the two). The moment
/// fixes the force's line of action, `p - g = (f x tau) / |f|^2 + t f`;
/// the point is where that line meets the plane of normal `n` at `height`
/// (m, along `n`). None when the force does not push along `n` (no
/// contact, or one the line meets at a grazing angle).
pub fn contact_point(
    g: &Vector3<f64>,
    w: &Wrench,
    free: &Wrench,
    n: &Vector3<f64>,
    height: f64,
) -> Option<Vector3<f64>> {
    let f = w.force - free.force;
    let tau = w.torque - free.torque;
    let fn_ = f.dot(n);
    if fn_ < 0.5 * f.norm() || f.norm() < 1e-6 {
        return None;
    }
    let r0 = f.cross(&tau) / f.norm_squared();
    let t = (height - g.dot(n) - r0.dot(n)) / fn_;
    Some(g + r0 + f * t)
}
