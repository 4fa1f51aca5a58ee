//! Perturbation sampling: one seeded draw of the uncertainty model of DESIGN
//! §6, scaled by a level X, turned into a simulated "real" world.
//!
//! Every later stage that needs a world that differs from the model (open
//! loop here, the net's outcome samples, closed-loop runs, sweeps) gets it
//! from [`SceneSource::perturbed_world`], so that the same (scene, level,
//! seed) is the same world everywhere.
//!
//! What X does to each quantity (X = 0 is exactly the nominal world):
//! - environment: the whole scene moved rigidly, translation N(0, X sd) per
//!   axis, rotation N(0, X sd) per axis as a rotation vector (the rotation
//!   about the unit axis r/|r| by |r|), about the origin of the scene file's
//!   frame, then the translation;
//! - rest curvature: the nominal plus N(0, X sd) 1/m in a uniformly random
//!   direction of the plane normal to the cable;
//! - bending stiffness: the nominal times exp(N(0, X sigma)), a log-normal
//!   with median the nominal;
//! - friction: uniform in the scene's range scaled about the nominal mu by X,
//!   [mu0 + X (lo - mu0), mu0 + X (hi - mu0)], clamped at 0: X = 0 gives mu0,
//!   X = 1 the scene's range, X = 2 a range twice as wide about mu0;
//! - grip point: the nominal distance plus N(0, X sd) along the cable,
//!   clamped onto the cable;
//! - grip angle: the cable held tilted in the gripper by N(0, X sd) about a
//!   uniformly random axis normal to the gripper's +x (the nominal cable
//!   tangent): the gripper goes where the program says, the clamped section
//!   of the cable points slightly elsewhere.
//!
//! The draws come in a fixed order from a ChaCha8 generator seeded with
//! `seed_from_u64(seed)` on stream [`PERTURBATION_STREAM`] (later issues draw
//! sensor noise and the like from other streams of the same seed), and every
//! quantity is drawn at every level: a seed gives the same standard normals
//! at every X, only scaled. Nothing depends on threads.

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::Serialize;

use crate::dlo::{CableEnd, Dlo, Grip};
use crate::scene::{Scene, SceneError, SceneSpec, Uncertainty};
use crate::sim::{RodModel, SimError, StepReport, World, Wrench};
use crate::skills::{guarded_move, GuardSettings, MotionPrimitive, MoveOutcome, SkillError};

/// The ChaCha stream the perturbation of a seed is drawn from.
pub const PERTURBATION_STREAM: u64 = 0x7065_7274; // "pert"

/// A perturbation that cannot be sampled or applied.
#[derive(Debug, thiserror::Error)]
pub enum PerturbError {
    /// The uncertainty level is negative or not finite.
    #[error("uncertainty level {0}: expected a finite number >= 0")]
    Level(f64),
    /// The uncertainty level is beyond what the model means ([`max_level`]).
    #[error("uncertainty level {level}: expected at most {max:.3} for this scene (beyond, {why})")]
    LevelTooHigh {
        /// The level asked for.
        level: f64,
        /// The largest level of the scene's model.
        max: f64,
        /// What goes wrong beyond it.
        why: String,
    },
    /// The scene could not be built in its perturbed pose.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The perturbed cable or grip is not a valid simulator input.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// One sample of the uncertainty model: how the simulated "real" world
/// differs from the nominal one. SI units, angles in radians.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Perturbation {
    /// The level X the model was scaled by.
    pub level: f64,
    /// The seed it was drawn from.
    pub seed: u64,
    /// Translation of the whole environment, m (scene file frame).
    pub environment_translation: [f64; 3],
    /// Rotation of the whole environment about the scene file's origin, as
    /// a rotation vector, rad.
    pub environment_rotation: [f64; 3],
    /// Added to the cable's nominal rest curvature, 1/m.
    pub rest_curvature_offset: [f64; 2],
    /// Factor on the bending stiffness EI.
    pub bending_stiffness_factor: f64,
    /// The friction coefficient mu of the world.
    pub friction: f64,
    /// Added to the nominal grip distance, m (before clamping onto the cable).
    pub grip_distance_offset: f64,
    /// Tilt of the cable's clamped section in the gripper frame, as a
    /// rotation vector normal to the gripper's +x, rad.
    pub grip_tilt: [f64; 3],
}

/// The largest level X at which `model` is still an uncertainty of the
/// task's world, and why: three standard deviations of its largest angle
/// (environment rotation, grip angle) stay within a quarter turn, beyond
/// which rotation vectors wrap around and the grip points the cable
/// anywhere, and three of its largest translation (environment, grip
/// point) within the cable's length `cable_length` (m), beyond which the
/// environment moves out of the cable's reach. paper_block's 3 degree grip
/// angle makes it 10.
pub fn max_level(model: &Uncertainty, cable_length: f64) -> (f64, String) {
    let env = &model.environment;
    let angle = env.rotation_sd_deg.iter().copied().fold(model.grip_angle_sd_deg, f64::max);
    let shift = env.translation_sd.iter().copied().fold(model.grip_distance_sd, f64::max);
    let by_angle = if angle > 0.0 { 90.0 / (3.0 * angle) } else { f64::INFINITY };
    let by_shift = if shift > 0.0 { cable_length / (3.0 * shift) } else { f64::INFINITY };
    if by_angle <= by_shift {
        (by_angle, format!("3 sd of its largest angular uncertainty, {angle}°, pass a quarter turn"))
    } else {
        (
            by_shift,
            format!("3 sd of its largest translation, {shift} m, pass the cable's length {cable_length} m"),
        )
    }
}

/// A standard normal by Box-Muller (one of the pair; the draw count per
/// quantity stays fixed, which keeps seeds comparable across levels).
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    // 1 - u is in (0, 1], so the logarithm is finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
}

impl Perturbation {
    /// No perturbation: the nominal world (level 0).
    pub fn nominal(nominal_friction: f64, seed: u64) -> Self {
        Perturbation {
            level: 0.0,
            seed,
            environment_translation: [0.0; 3],
            environment_rotation: [0.0; 3],
            rest_curvature_offset: [0.0; 2],
            bending_stiffness_factor: 1.0,
            friction: nominal_friction,
            grip_distance_offset: 0.0,
            grip_tilt: [0.0; 3],
        }
    }

    /// Draws the perturbation of `seed` from `model` scaled by `level`
    /// (see the module documentation); `nominal_friction` is the cable's mu.
    pub fn sample(
        model: &Uncertainty,
        nominal_friction: f64,
        level: f64,
        seed: u64,
    ) -> Result<Self, PerturbError> {
        if !(level.is_finite() && level >= 0.0) {
            return Err(PerturbError::Level(level));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(PERTURBATION_STREAM);
        let x = level;
        let env = &model.environment;
        let environment_translation: [f64; 3] =
            std::array::from_fn(|i| x * env.translation_sd[i] * standard_normal(&mut rng));
        let environment_rotation: [f64; 3] =
            std::array::from_fn(|i| x * env.rotation_sd_deg[i].to_radians() * standard_normal(&mut rng));
        let kappa = x * model.rest_curvature_sd * standard_normal(&mut rng);
        let phi = TAU * rng.random::<f64>();
        let rest_curvature_offset = [kappa * phi.cos(), kappa * phi.sin()];
        let bending_stiffness_factor =
            (x * model.bending_stiffness_log_sigma * standard_normal(&mut rng)).exp();
        let u = rng.random::<f64>();
        let [lo, hi] = friction_range(model, nominal_friction, x);
        let friction = (lo + u * (hi - lo)).max(0.0);
        let grip_distance_offset = x * model.grip_distance_sd * standard_normal(&mut rng);
        let tilt = x * model.grip_angle_sd_deg.to_radians() * standard_normal(&mut rng);
        let psi = TAU * rng.random::<f64>();
        let grip_tilt = [0.0, tilt * psi.cos(), tilt * psi.sin()];
        Ok(Perturbation {
            level,
            seed,
            environment_translation,
            environment_rotation,
            rest_curvature_offset,
            bending_stiffness_factor,
            friction,
            grip_distance_offset,
            grip_tilt,
        })
    }

    /// The rigid motion of the environment (scene file frame to world).
    pub fn environment(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.environment_translation)),
            UnitQuaternion::from_scaled_axis(Vector3::from(self.environment_rotation)),
        )
    }

    /// The world's cable: the nominal one with rest curvature, bending
    /// stiffness and friction perturbed.
    pub fn cable(&self, nominal: &Dlo) -> Dlo {
        let mut d = nominal.clone();
        d.rest_curvature = [
            nominal.rest_curvature[0] + self.rest_curvature_offset[0],
            nominal.rest_curvature[1] + self.rest_curvature_offset[1],
        ];
        d.bending_stiffness = nominal.bending_stiffness * self.bending_stiffness_factor;
        d.friction = self.friction;
        d
    }

    /// Where the world's gripper really holds the cable of length `length` (m).
    pub fn grip(&self, nominal: Grip, length: f64) -> Grip {
        Grip { end: nominal.end, distance: (nominal.distance + self.grip_distance_offset).clamp(0.0, length) }
    }

    /// The pose of the cable's clamped section relative to the gripper frame.
    pub fn hold(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_scaled_axis(Vector3::from(self.grip_tilt))
    }
}

/// A scene file parsed once, built as often as needed in any rigid pose.
#[derive(Debug)]
pub struct SceneSource {
    spec: SceneSpec,
    text: String,
    file: String,
    base_dir: PathBuf,
    nominal: Scene,
}

impl SceneSource {
    /// Reads a scene file (or a folder's `scene.toml`) and builds its nominal scene.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let path = &crate::scene::scene_file(path);
        let (spec, text) = SceneSpec::read(path)?;
        let file = path.display().to_string();
        let base_dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let nominal = Scene::build(&spec, &text, &file, &base_dir, &Isometry3::identity())?;
        Ok(SceneSource { spec, text, file, base_dir, nominal })
    }

    /// The scene as the file describes it: the robot's model of the world.
    pub fn nominal(&self) -> &Scene {
        &self.nominal
    }

    /// The scene moved rigidly by `world` (names and tasks kept).
    pub fn build(&self, world: &Isometry3<f64>) -> Result<Scene, SceneError> {
        Scene::build(&self.spec, &self.text, &self.file, &self.base_dir, world)
    }

    /// Draws the perturbation of (`level`, `seed`) from this scene's
    /// uncertainty model.
    pub fn sample(&self, level: f64, seed: u64) -> Result<Perturbation, PerturbError> {
        let s = &self.nominal;
        let (max, why) = max_level(s.uncertainty(), s.cable().length);
        if level.is_finite() && level > max {
            return Err(PerturbError::LevelTooHigh { level, max, why });
        }
        Perturbation::sample(s.uncertainty(), s.cable().friction, level, seed)
    }

    /// The largest uncertainty level of this scene, and why ([`max_level`]).
    pub fn max_level(&self) -> (f64, String) {
        max_level(self.nominal.uncertainty(), self.nominal.cable().length)
    }

    /// The perturbed world of (`level`, `seed`) with the cable held as
    /// `grip` (nominally) and the gripper at `start` (nominal frame), the
    /// cable straight there and not yet in equilibrium (see
    /// [`PerturbedWorld::settle`]).
    pub fn perturbed_world(
        &self,
        grip: Grip,
        start: &Isometry3<f64>,
        level: f64,
        seed: u64,
    ) -> Result<PerturbedWorld, PerturbError> {
        let perturbation = self.sample(level, seed)?;
        self.world_with(grip, start, perturbation)
    }

    /// The world of a given perturbation (see [`SceneSource::perturbed_world`]).
    pub fn world_with(
        &self,
        grip: Grip,
        start: &Isometry3<f64>,
        perturbation: Perturbation,
    ) -> Result<PerturbedWorld, PerturbError> {
        let env = self.build(&perturbation.environment())?;
        let cable = perturbation.cable(self.nominal.cable());
        let grip = perturbation.grip(grip, cable.length);
        let model = RodModel::new(&cable, grip)?;
        let hold = perturbation.hold();
        let world = World::new(env, model, &(start * hold))?;
        Ok(PerturbedWorld { world, perturbation, hold })
    }
}

/// The range mu is drawn from at `level`: the scene's range scaled about
/// the cable's nominal mu (the largest is where a pushed end may jam).
pub fn friction_range(model: &Uncertainty, nominal_friction: f64, level: f64) -> [f64; 2] {
    model.friction_range.map(|b| nominal_friction + level * (b - nominal_friction))
}

/// A perturbed world as the robot drives it: it commands gripper poses in
/// its own (nominal) terms, the cable is held as the perturbation says.
pub struct PerturbedWorld {
    /// The simulated world: the perturbed scene, the perturbed cable model
    /// and its state (whose pose is the clamped section's, see `hold`).
    pub world: World<Scene>,
    /// What was perturbed.
    pub perturbation: Perturbation,
    /// The clamped section's orientation relative to the gripper frame.
    pub hold: UnitQuaternion<f64>,
}

impl PerturbedWorld {
    /// The nominal world of `world` (level 0): the robot's model is the world.
    pub fn nominal(world: World<Scene>) -> Self {
        let perturbation = Perturbation::nominal(world.model.dlo.friction, 0);
        PerturbedWorld { world, perturbation, hold: UnitQuaternion::identity() }
    }

    /// The gripper's pose (m, world frame).
    pub fn gripper_pose(&self) -> Isometry3<f64> {
        let p = &self.world.state.pose;
        Isometry3::from_parts(p.translation, p.rotation * self.hold.inverse())
    }

    /// A wrench of the simulated sensor (the clamped section's frame, as
    /// the simulator reports it) in the world frame, N and N m: what the
    /// robot reads from its force-torque sensor, whose pose it knows.
    pub fn world_wrench(&self, w: &Wrench) -> Wrench {
        let r = self.world.state.pose.rotation;
        Wrench { force: r * w.force, torque: r * w.torque }
    }

    /// Moves the gripper to `target` and brings the cable to equilibrium.
    pub fn move_gripper(&mut self, target: &Isometry3<f64>) -> Result<StepReport, SimError> {
        self.world.move_to(&(target * self.hold))
    }

    /// Brings the cable to equilibrium where the gripper is.
    pub fn settle(&mut self) -> Result<StepReport, SimError> {
        let here = self.gripper_pose();
        self.move_gripper(&here)
    }

    /// Runs a guarded move; an orientation in the primitive is the
    /// gripper's. The hold is a fixed rotation on the right, so the clamped
    /// section follows the gripper's interpolated orientation exactly.
    pub fn guarded_move(
        &mut self,
        primitive: &MotionPrimitive,
        settings: &GuardSettings,
    ) -> Result<MoveOutcome, SkillError> {
        let mut p = primitive.clone();
        p.orientation = p.orientation.map(|q| q * self.hold);
        guarded_move(&mut self.world, &p, settings)
    }

    /// The position and outward unit tangent of a cable end, m (world).
    pub fn end_point(&self, end: CableEnd) -> (Point3<f64>, Vector3<f64>) {
        self.world.state.end_point(&self.world.model, end)
    }

    /// Whether the goal of task `task` holds in this world (None: no such task).
    pub fn goal_holds(&self, task: &str) -> Option<bool> {
        let goal = &self.world.env.task(task)?.goal;
        let (tip, tangent) = self.end_point(goal.end());
        Some(goal.holds(&self.world.env, &tip, &tangent))
    }
}
