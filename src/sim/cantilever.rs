//! The cantilever test of a cable: static sag from straight, and the inverse
//! problem engineers solve to calibrate EI from a measured sag.

use std::time::Instant;

use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

use super::{step, FreeSpace, RodModel, RodState, SimError, StepOptions, StepStatus, Workspace};
use crate::dlo::{CableEnd, Dlo, Grip};

/// A horizontal cantilever: clamped at the origin pointing +x, gravity -z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CantileverSpec {
    /// Length, m.
    pub length: f64,
    /// Bending stiffness EI, N m^2.
    pub bending_stiffness: f64,
    /// Mass per length, kg/m.
    pub mass_per_length: f64,
    /// Segments n.
    pub segments: usize,
    /// Downward force at the free end, N.
    pub tip_load: f64,
}

/// The equilibrium of a [`CantileverSpec`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CantileverSolution {
    /// Free end position, m.
    pub tip: [f64; 3],
    /// Newton iterations.
    pub iterations: usize,
    /// Largest residual force on a free node, N.
    pub residual: f64,
    /// Wall time of the solve, s.
    pub seconds: f64,
    /// Solver outcome.
    pub status: StepStatus,
}

impl CantileverSpec {
    fn dlo(&self) -> Dlo {
        Dlo {
            length: self.length,
            // Contact plays no part; a radius valid for any length.
            radius: (self.length / 8.0).min(0.0025),
            bending_stiffness: self.bending_stiffness,
            mass_per_length: self.mass_per_length,
            friction: 0.0,
            segments: self.segments,
            rest_curvature: [0.0, 0.0],
        }
    }

    /// Static equilibrium from straight.
    pub fn solve(&self) -> Result<CantileverSolution, SimError> {
        if !self.tip_load.is_finite() {
            return Err(SimError::Input { field: "tip_load", expected: "a finite force (N)" });
        }
        let dlo = self.dlo();
        let mut model = RodModel::new(&dlo, Grip { end: CableEnd::End, distance: dlo.length })?;
        if self.tip_load != 0.0 {
            model = model.with_end_force(CableEnd::End, Vector3::new(0.0, 0.0, -self.tip_load))?;
        }
        let pose = Isometry3::identity();
        let mut state = RodState::new_straight(&model, &pose)?;
        let mut ws = Workspace::new();
        let opts = StepOptions { max_iterations: 500, ..StepOptions::default() };
        let t0 = Instant::now();
        let report = step(&FreeSpace, &model, &mut state, &mut ws, &pose, &opts)?;
        let seconds = t0.elapsed().as_secs_f64();
        let tip = state.nodes[model.segments()];
        Ok(CantileverSolution {
            tip: [tip.x, tip.y, tip.z],
            iterations: report.iterations,
            residual: report.residual,
            seconds,
            status: report.status,
        })
    }
}

/// The result of [`calibrate_bending_stiffness`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Calibration {
    /// The bending stiffness that reproduces the sag, N m^2.
    pub ei: f64,
    /// The sag the simulated cantilever has with that EI, m.
    pub sag: f64,
    /// Cantilever solves used.
    pub solves: usize,
    /// Wall time, s.
    pub seconds: f64,
}

/// Calibration failed to find an EI.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// Bad input (sag out of (0, length), bad cable parameters).
    #[error(transparent)]
    Input(#[from] SimError),
    /// A cantilever solve did not converge.
    #[error("the cantilever solve did not converge at EI = {ei} N m^2 ({status:?})")]
    Solver {
        /// The stiffness tried.
        ei: f64,
        /// The solver's status.
        status: StepStatus,
    },
}

/// The EI (N m^2) for which a horizontal cantilever of `length` (m) and
/// `mass_per_length` (kg/m) sags by `sag` (m, tip below the clamp), found by
/// bisection on log EI (the sag falls monotonically with EI), to a relative
/// 1e-9 in EI.
pub fn calibrate_bending_stiffness(
    length: f64,
    mass_per_length: f64,
    sag: f64,
    segments: usize,
) -> Result<Calibration, CalibrationError> {
    if !(sag.is_finite() && sag > 0.0 && sag < length) {
        return Err(SimError::Input { field: "sag", expected: "a tip sag in (0, length) m" }.into());
    }
    let t0 = Instant::now();
    let mut solves = 0;
    let mut sag_at = |ei: f64| -> Result<f64, CalibrationError> {
        let spec = CantileverSpec { length, bending_stiffness: ei, mass_per_length, segments, tip_load: 0.0 };
        let s = spec.solve()?;
        solves += 1;
        if s.status != StepStatus::Converged {
            return Err(CalibrationError::Solver { ei, status: s.status });
        }
        Ok(-s.tip[2])
    };
    // Linear beam theory over-predicts the sag: its EI is an upper bracket.
    let q = mass_per_length * crate::dlo::GRAVITY;
    let mut hi = 1.01 * q * length.powi(4) / (8.0 * sag);
    let mut lo = hi;
    let mut found = false;
    for _ in 0..80 {
        lo *= 0.5;
        if sag_at(lo)? > sag {
            found = true;
            break;
        }
        hi = lo;
    }
    if !found {
        return Err(
            SimError::Input { field: "sag", expected: "a sag a cable of positive EI can reach" }.into()
        );
    }
    while hi / lo - 1.0 > 1e-9 {
        let mid = (lo * hi).sqrt();
        if sag_at(mid)? > sag {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let ei = (lo * hi).sqrt();
    let sag = sag_at(ei)?;
    Ok(Calibration { ei, sag, solves, seconds: t0.elapsed().as_secs_f64() })
}
