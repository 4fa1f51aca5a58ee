//! Where the gripper stood: the robot's own pose as a check on the belief
//! (DESIGN §10.1 lists the gripper pose among the sensors).
//!
//! Each outcome of a link records where its particles had the gripper at
//! the stop (`net::Stand`). They spread by what their worlds were
//! perturbed by: the environment's pose, the cable's curvature and grip.
//! The robot knows where its gripper is. An outcome whose particles stood
//! far from there is not what happened: on paper_block A at level 2 the
//! belief put the end in the bore while the cable had gone round the end
//! of the wall or off the floor, where an end touching nothing reads the
//! same wrench and a guarded move the same distance as in the bore, with
//! the gripper 4-10 cm from where the goal's particles stood.
//!
//! The gripper's position is no new observation at each step: it follows
//! from the commands and the distances the belief has already weighed. So
//! it is not multiplied in as a likelihood (that would count the same
//! evidence again at every step) but used as a **gate**: a hypothesis
//! whose outcome's particles put the gripper beyond the chi-square 0.999
//! quantile (3 degrees of freedom; 16.55 by Wilson-Hilferty, the exact
//! 16.27) from the robot's joins "outside the
//! net", the hypothesis that the world is in a state the net never
//! simulated.
//!
//! An outcome's covariance is its particles' shrunk toward the spread
//! pooled over the link's outcomes (the net's, with too few), with
//! [`STANCE_PRIOR_DOF`] particles' worth of weight (the scaled-inverse-
//! Wishart posterior predictive, as the wrench's in [`super::belief`]),
//! scaled by the square of the trial's level over the build's
//! ([`super::SensorModel::spread_scale`]), with [`STANCE_FLOOR`] added on
//! each axis.

use nalgebra::{Matrix3, Vector3};

use super::hand::chi2_999;
use super::SensorModel;
use crate::net::Outcome;

/// The pooled covariance's weight against an outcome's own particles, in
/// particles: d + 1 = 4 for the d = 3 components of a position.
pub const STANCE_PRIOR_DOF: f64 = 4.0;

/// The standard deviation added on each axis, m. A guarded move stops
/// within its increment (1 mm) of where the particle's did, and the robot
/// maps its pose into the model's frame through the in-hand calibration's
/// correction, whose error is a few millimetres (1.5-4.5 mm median at
/// level 1, `navigate::hand`).
pub const STANCE_FLOOR: f64 = 3e-3;

/// The pooled within-outcome covariance of the gripper's position over
/// `outcomes`, m² (zero without outcomes of two particles or more).
pub fn pooled<'a>(outcomes: impl Iterator<Item = &'a Outcome>) -> Matrix3<f64> {
    let (mut cov, mut dof) = (Matrix3::zeros(), 0.0);
    for o in outcomes.filter(|o| o.count >= 2) {
        let Some(g) = &o.gripper else { continue };
        if g.covariance.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let k = (o.count - 1) as f64;
        cov += Matrix3::from_row_slice(&g.covariance) * k;
        dof += k;
    }
    if dof > 0.0 {
        cov /= dof;
    }
    cov
}

/// The squared Mahalanobis distance of the gripper at `at` (model frame,
/// m) from `o`'s particles, their covariance shrunk toward `prior` (see
/// the module docs); None where the outcome recorded no stand.
pub fn distance2(o: &Outcome, prior: &Matrix3<f64>, at: &[f64; 3], sensors: &SensorModel) -> Option<f64> {
    let g = o.gripper.as_ref()?;
    let k = o.count.saturating_sub(1) as f64;
    let n = o.count.max(1) as f64;
    let own = Matrix3::from_row_slice(&g.covariance);
    let shrunk = (own * k + prior * STANCE_PRIOR_DOF) * ((1.0 + 1.0 / n) / (k + STANCE_PRIOR_DOF));
    let cov = shrunk * sensors.spread_scale.powi(2) + Matrix3::identity() * STANCE_FLOOR.powi(2);
    let r = Vector3::from(*at) - Vector3::from(g.mean);
    let ch = cov.cholesky()?;
    Some(ch.l().solve_lower_triangular(&r).map_or(f64::INFINITY, |z| z.norm_squared()))
}

/// Whether the gripper at `at` is beyond the gate of `o` (see the module
/// docs): false where the outcome recorded no stand.
pub fn beyond(o: &Outcome, prior: &Matrix3<f64>, at: &[f64; 3], sensors: &SensorModel) -> bool {
    distance2(o, prior, at, sensors).is_some_and(|q| !(q <= chi2_999(3)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::net::Stand;

    fn outcome(count: usize, sd: f64) -> Outcome {
        let v = sd * sd;
        Outcome {
            target: 0,
            count,
            wrench_mean: [0.0; 6],
            wrench_covariance: vec![0.0; 36],
            distance_mean: 0.0,
            distance_sd: 0.0,
            gripper: Some(Stand {
                mean: [0.1, 0.2, 0.3],
                covariance: [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v],
            }),
        }
    }

    #[test]
    fn the_gate_is_the_chi_square_quantile_of_three_dof() {
        // The exact quantile is 16.266; Wilson-Hilferty's is 1.7 % wider.
        let q = chi2_999(3);
        assert!(q > 16.266 && (q - 16.266) / 16.266 < 0.02, "{q}");
    }

    #[test]
    fn a_well_sampled_outcome_gates_at_four_of_its_sds() {
        // Many particles: the shrinkage is negligible, and with the floor
        // the variance per axis is sd² + floor²; along one axis the gate
        // is sqrt(16.55) = 4.07 of that.
        let sd: f64 = 0.005;
        let o = outcome(100_000, sd);
        let s = SensorModel::default();
        let per_axis = (sd * sd + STANCE_FLOOR * STANCE_FLOOR).sqrt();
        let inside = [0.1 + 4.0 * per_axis, 0.2, 0.3];
        let outside = [0.1, 0.2 - 4.15 * per_axis, 0.3];
        assert!(!beyond(&o, &Matrix3::zeros(), &inside, &s));
        assert!(beyond(&o, &Matrix3::zeros(), &outside, &s));
        // At level 2 over a level-1 build, the particles' spread doubles.
        let wide = SensorModel { spread_scale: 2.0, ..s };
        assert!(!beyond(&o, &Matrix3::zeros(), &outside, &wide));
    }

    #[test]
    fn an_outcome_without_a_stand_never_gates() {
        let o = Outcome { gripper: None, ..outcome(3, 0.001) };
        assert!(!beyond(&o, &Matrix3::zeros(), &[9.0, 9.0, 9.0], &SensorModel::default()));
    }

    #[test]
    fn one_particle_borrows_the_pooled_spread() {
        // (0 + 4 P)(1 + 1)/4 = 2 P: one particle under a pooled sd of 5 mm
        // gates at 4.07 sqrt(2 (5 mm)² + (3 mm)²) = 31.2 mm.
        let o = outcome(1, 0.0);
        let p = Matrix3::identity() * 0.005f64.powi(2);
        let s = SensorModel::default();
        assert!(!beyond(&o, &p, &[0.1, 0.2, 0.3 + 0.0308], &s));
        assert!(beyond(&o, &p, &[0.1, 0.2, 0.3 + 0.0316], &s));
    }
}
