//! A task program: the robot's steps in the form of the paper's Fig. 7
//! (robot command, motion parameters, target contact situation, transition).
//!
//! Programming by demonstration writes it, open-loop execution reads it. On
//! disk it is JSON (`steps[]` with `command`, `transition`, `situation`,
//! `direction`, `min_distance_m`, `max_distance_m`, `fixed_distance_m`, ...),
//! versioned by [`PROGRAM_FORMAT`].

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::contact::TransitionClass;
use crate::dlo::Grip;
use crate::sim::Wrench;
use crate::skills::{MotionPrimitive, Slope};

/// The version of the program file format this build reads and writes.
pub const PROGRAM_FORMAT: u32 = 1;

/// A robot command of the paper's Fig. 7.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Command {
    /// A guarded move toward the target situation (or a transfer).
    Move,
    /// No motion: the stable situation a transient or spontaneous transition
    /// ends in, kept as its own row for the 1:1 relation of commands and
    /// contact changes.
    Nop,
    /// Open the gripper: the sub-task is done.
    Open,
}

/// A gripper pose: position (m) and orientation as a unit quaternion
/// `[w, x, y, z]`; the gripper's +x axis is the cable tangent toward the
/// manipulated end.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    /// Grip point, m (world frame).
    pub position: [f64; 3],
    /// Orientation `[w, x, y, z]`, unit length.
    pub quaternion: [f64; 4],
}

impl PoseRecord {
    /// The record of a pose.
    pub fn from_isometry(p: &Isometry3<f64>) -> Self {
        let q = p.rotation.quaternion();
        PoseRecord { position: p.translation.vector.into(), quaternion: [q.w, q.i, q.j, q.k] }
    }

    /// The pose (the quaternion normalised).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let [w, x, y, z] = self.quaternion;
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.position)),
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        )
    }
}

/// One program step: a row of Fig. 7.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProgramStep {
    /// The robot command.
    pub command: Command,
    /// The class of the transition this step makes (null for `open` and for
    /// the first `nop`).
    pub transition: Option<TransitionClass>,
    /// The target contact situation: the part between the gripper and the
    /// manipulated end, in the paper's notation (empty for `open`).
    pub situation: String,
    /// Motion direction, a unit vector (world frame); zero for `nop` and `open`.
    pub direction: [f64; 3],
    /// The direction in words, as Fig. 7 writes it ("negative Z").
    pub direction_words: String,
    /// Tilt of the direction.
    pub slope: Slope,
    /// Gripper orientation to reach `[w, x, y, z]`; null keeps it.
    pub orientation: Option<[f64; 4]>,
    /// The orientation in words, relative to named faces where it is aligned
    /// ("45° to F1 and F4", "unchanged").
    pub orientation_words: String,
    /// The travel over which the orientation is reached, m (null: the
    /// fixed distance, or else the minimal distance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_distance_m: Option<f64>,
    /// No transition is expected before this travel, m.
    pub min_distance_m: f64,
    /// Beyond this travel the cable or the robot is at risk, m.
    pub max_distance_m: f64,
    /// A transfer's exact travel, m (null for a guarded move); for a
    /// press, the farthest it may go.
    pub fixed_distance_m: Option<f64>,
    /// A move that came from a net: the features it aims at (names joined
    /// by `/`). It runs as the net ran it (`exec::motion`): on past
    /// situations that do not touch them, until it reaches or passes them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aim: Option<String>,
    /// With `aim`: the press after the move once it reached its aim (a
    /// transfer on along its direction), run and judged with it as the net
    /// ran it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub press: Option<Box<ProgramStep>>,
    /// A press: a transfer ended by the force sensor once the environment
    /// pushes back this much, N (absent: a transfer of fixed distance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_target_n: Option<f64>,
    /// The transient or in-stable states the transition is expected to pass.
    pub passed: Vec<String>,
    /// The gripper wrench expected before the step (simulated, gripper frame).
    pub wrench_before: Option<Wrench>,
    /// The gripper wrench expected after the step.
    pub wrench_after: Option<Wrench>,
}

impl ProgramStep {
    /// A step without motion (`nop` or `open`) whose target is `situation`.
    pub fn still(command: Command, situation: String, transition: Option<TransitionClass>) -> Self {
        ProgramStep {
            command,
            transition,
            situation,
            direction: [0.0; 3],
            direction_words: "-".into(),
            slope: Slope::None,
            orientation: None,
            orientation_words: "-".into(),
            turn_distance_m: None,
            min_distance_m: 0.0,
            max_distance_m: 0.0,
            fixed_distance_m: None,
            aim: None,
            press: None,
            force_target_n: None,
            passed: Vec::new(),
            wrench_before: None,
            wrench_after: None,
        }
    }

    /// The motion primitive of a `move` (None for `nop` and `open`).
    pub fn primitive(&self) -> Option<MotionPrimitive> {
        if self.command != Command::Move {
            return None;
        }
        let orientation =
            self.orientation.map(|[w, x, y, z]| UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)));
        Some(MotionPrimitive {
            direction: Vector3::from(self.direction),
            slope: self.slope,
            orientation,
            turn_distance: self.turn_distance_m,
            min_distance: self.min_distance_m,
            max_distance: self.max_distance_m,
            fixed_distance: self.fixed_distance_m,
            force_target: self.force_target_n,
        })
    }
}

/// A task program for one scene and task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Program {
    /// File format version ([`PROGRAM_FORMAT`]).
    pub format: u32,
    /// The scene's name.
    pub scene: String,
    /// The task's name.
    pub task: String,
    /// Where the gripper starts (the demonstration's first pose).
    pub start: PoseRecord,
    /// How the gripper holds the cable.
    pub grip: Grip,
    /// The steps, in order.
    pub steps: Vec<ProgramStep>,
}

/// A program file that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum ProgramError {
    /// The file cannot be read.
    #[error("cannot read program {file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The JSON does not parse as a program.
    #[error("{file}:{line}:{column}: not a dlonet program: {message}")]
    Parse {
        /// The file.
        file: String,
        /// Line of the problem (1-based).
        line: usize,
        /// Column of the problem (1-based).
        column: usize,
        /// What serde says.
        message: String,
    },
    /// A field has an invalid value.
    #[error("{file}: {field}: expected {expected}")]
    Invalid {
        /// The file.
        file: String,
        /// The field, e.g. `steps[3].direction`.
        field: String,
        /// What was expected.
        expected: String,
    },
}

impl Program {
    /// Reads and checks a program file.
    pub fn load(path: &Path) -> Result<Program, ProgramError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|source| ProgramError::Io { file: file.clone(), source })?;
        let program: Program = serde_json::from_str(&text).map_err(|e| ProgramError::Parse {
            file: file.clone(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        program.validate(&file)?;
        Ok(program)
    }

    /// Checks the values: the format version, unit quaternions, finite unit
    /// directions for moves, distances ordered, situations that parse.
    pub fn validate(&self, file: &str) -> Result<(), ProgramError> {
        let bad = |field: String, expected: &str| ProgramError::Invalid {
            file: file.to_string(),
            field,
            expected: expected.to_string(),
        };
        if self.format != PROGRAM_FORMAT {
            return Err(bad("format".into(), &format!("{PROGRAM_FORMAT} (this build's program format)")));
        }
        let unit_quaternion = |q: &[f64; 4]| {
            q.iter().all(|v| v.is_finite())
                && (q.iter().map(|v| v * v).sum::<f64>().sqrt() - 1.0).abs() <= 1e-3
        };
        if !self.start.position.iter().all(|v| v.is_finite()) {
            return Err(bad("start.position".into(), "three finite numbers (m)"));
        }
        if !unit_quaternion(&self.start.quaternion) {
            return Err(bad("start.quaternion".into(), "a unit quaternion [w, x, y, z]"));
        }
        if !(self.grip.distance.is_finite() && self.grip.distance >= 0.0) {
            return Err(bad("grip.distance".into(), "a finite distance >= 0 (m)"));
        }
        for (i, s) in self.steps.iter().enumerate() {
            let f = |name: &str| format!("steps[{i}].{name}");
            if s.command != Command::Open {
                s.situation.parse::<crate::contact::ContactSituation>().map_err(|e| {
                    bad(f("situation"), &format!("a contact situation in the paper's notation ({e})"))
                })?;
            }
            for p in &s.passed {
                p.parse::<crate::contact::ContactState>().map_err(|e| {
                    bad(f("passed"), &format!("contact states in the paper's notation ({e})"))
                })?;
            }
            if let Some(q) = &s.orientation {
                if !unit_quaternion(q) {
                    return Err(bad(f("orientation"), "a unit quaternion [w, x, y, z] or null"));
                }
            }
            if s.command == Command::Move {
                let d = Vector3::from(s.direction);
                if !(d.iter().all(|v| v.is_finite()) && (d.norm() - 1.0).abs() <= 1e-3) {
                    return Err(bad(f("direction"), "a unit vector for a move"));
                }
                if !(s.min_distance_m.is_finite() && s.min_distance_m >= 0.0) {
                    return Err(bad(f("min_distance_m"), "a finite distance >= 0 (m)"));
                }
                if s.turn_distance_m.is_some_and(|t| !(t.is_finite() && t >= 0.0)) {
                    return Err(bad(f("turn_distance_m"), "a finite distance >= 0 (m) or null"));
                }
                if !(s.max_distance_m.is_finite() && s.max_distance_m >= s.min_distance_m) {
                    return Err(bad(f("max_distance_m"), "a finite distance >= min_distance_m (m)"));
                }
                if let Some(d) = s.fixed_distance_m {
                    if !(d.is_finite() && d >= 0.0) {
                        return Err(bad(f("fixed_distance_m"), "a finite distance >= 0 (m) or null"));
                    }
                }
                if let Some(t) = s.force_target_n {
                    if !(t.is_finite() && t > 0.0 && s.fixed_distance_m.is_some()) {
                        return Err(bad(
                            f("force_target_n"),
                            "a finite positive force (N), on a step with fixed_distance_m",
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Writes the program as pretty JSON, atomically.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        crate::io::write_atomic(path, format!("{text}\n").as_bytes())
    }
}
