//! Sensor selection (the paper's §6, DESIGN §9): which signal tells a
//! link's intended outcome from its other outcomes, and by what margin
//! against the sensors' noise.
//!
//! For the intended outcome `a` and another outcome `b` of the same link,
//! a channel `c` (a force or torque component in the gripper frame, or
//! the distance the move travelled) separates them by
//! `|mean_a - mean_b| / sqrt(var_a + var_b + 2 noise_c^2)`: standard
//! deviations of the difference of one reading from each. The force
//! sensor's noise is DESIGN §10's 0.05 N and 0.002 N m; the distance is
//! known to the guarded move's 1 mm increment (a uniform rounding error,
//! sd 1 mm / sqrt 12). The link's margin is that of its worst-separated
//! other outcome, on the best channel for it.

use serde::{Deserialize, Serialize};

use super::Outcome;

/// The force sensor's noise, N and N m (DESIGN §10).
pub const WRENCH_NOISE: [f64; 6] = [0.05, 0.05, 0.05, 0.002, 0.002, 0.002];

/// The uncertainty of a guarded move's stop distance, m: its 1 mm
/// increment, uniformly rounded.
pub const DISTANCE_NOISE: f64 = 1e-3 / 3.464_101_615_137_754_6;

/// Below this margin (standard deviations) the wrench and the distance do
/// not tell the outcomes apart reliably (about 2.3 % confusion for one
/// reading at 2 sd): the situation observer must.
pub const RELIABLE_MARGIN: f64 = 2.0;

/// The signals a link's outcomes are told apart by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Signal {
    /// Force along the gripper's x, y or z axis.
    ForceX,
    /// See [`Signal::ForceX`].
    ForceY,
    /// See [`Signal::ForceX`].
    ForceZ,
    /// Torque about the gripper's x, y or z axis.
    TorqueX,
    /// See [`Signal::TorqueX`].
    TorqueY,
    /// See [`Signal::TorqueX`].
    TorqueZ,
    /// The distance the move travelled before it stopped.
    Distance,
    /// Neither: the situation observer (cameras) must tell.
    Observer,
}

/// How a link's intended outcome is recognised.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recognition {
    /// The signal that separates the worst-separated other outcome best
    /// ([`Signal::Observer`] when its margin is below [`RELIABLE_MARGIN`]).
    pub signal: Signal,
    /// That separation, standard deviations.
    pub margin_sd: f64,
}

const CHANNELS: [Signal; 7] = [
    Signal::ForceX,
    Signal::ForceY,
    Signal::ForceZ,
    Signal::TorqueX,
    Signal::TorqueY,
    Signal::TorqueZ,
    Signal::Distance,
];

/// The mean, variance and noise of outcome `o` on channel `c` (index into
/// [`CHANNELS`]).
fn channel(o: &Outcome, c: usize) -> (f64, f64, f64) {
    if c < 6 {
        (o.wrench_mean[c], o.wrench_covariance[7 * c].max(0.0), WRENCH_NOISE[c])
    } else {
        (o.distance_mean, o.distance_sd.powi(2), DISTANCE_NOISE)
    }
}

/// The separation of outcomes `a` and `b` on channel `c`, sd.
pub fn separation(a: &Outcome, b: &Outcome, c: usize) -> f64 {
    let (ma, va, n) = channel(a, c);
    let (mb, vb, _) = channel(b, c);
    (ma - mb).abs() / (va + vb + 2.0 * n * n).sqrt()
}

/// How outcome `intended` of `outcomes` is recognised (None: the link has
/// no other outcome to tell it from, or no such outcome).
pub fn recognition(outcomes: &[Outcome], intended: usize) -> Option<Recognition> {
    let a = outcomes.iter().find(|o| o.target == intended)?;
    let worst = outcomes
        .iter()
        .filter(|b| b.target != intended)
        .map(|b| {
            (0..CHANNELS.len())
                .map(|c| (separation(a, b, c), CHANNELS[c]))
                .max_by(|x, y| x.0.total_cmp(&y.0))
                .expect("channels")
        })
        .min_by(|x, y| x.0.total_cmp(&y.0))?;
    let (margin_sd, signal) = worst;
    let signal = if margin_sd < RELIABLE_MARGIN { Signal::Observer } else { signal };
    Some(Recognition { signal, margin_sd })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(target: usize, fz: f64, var_fz: f64, distance: f64) -> Outcome {
        let mut cov = vec![0.0; 36];
        cov[14] = var_fz;
        let mut w = [0.0; 6];
        w[2] = fz;
        Outcome {
            target,
            count: 1,
            wrench_mean: w,
            wrench_covariance: cov,
            distance_mean: distance,
            distance_sd: 0.0,
            gripper: None,
        }
    }

    #[test]
    fn the_margin_is_the_worst_outcome_on_its_best_channel() {
        // Intended: fz 1.0 N (var 0.01 N^2); b: fz 0.0 (var 0.01), same
        // distance; c: same force, distance 20 mm farther.
        let a = outcome(1, 1.0, 0.01, 0.010);
        let b = outcome(2, 0.0, 0.01, 0.010);
        let c = outcome(3, 1.0, 0.01, 0.030);
        // Hand: b on fz: 1 / sqrt(0.01 + 0.01 + 2 * 0.0025) = 1 / sqrt(0.025) = 6.325.
        // c on distance: 0.02 / sqrt(2 * (1e-3)^2 / 12) = 0.02 / 4.082e-4 = 48.99.
        let r = recognition(&[a.clone(), b.clone(), c.clone()], 1).unwrap();
        assert_eq!(r.signal, Signal::ForceZ);
        assert!((r.margin_sd - 1.0 / 0.025f64.sqrt()).abs() < 1e-9, "{}", r.margin_sd);
        let r = recognition(&[a.clone(), c], 1).unwrap();
        assert_eq!(r.signal, Signal::Distance);
        assert!((r.margin_sd - 0.02 / (2.0 * 1e-6 / 12.0f64).sqrt()).abs() < 1e-6);
        // Close outcomes need the observer.
        let near = outcome(4, 1.05, 0.01, 0.010);
        assert_eq!(recognition(&[a.clone(), near], 1).unwrap().signal, Signal::Observer);
        // Alone, nothing to tell apart.
        assert_eq!(recognition(&[a], 1), None);
    }
}
