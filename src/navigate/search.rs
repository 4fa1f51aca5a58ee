//! Touch-down search (issue 13): an approach from a free node that met
//! nothing where its face should be is tried again from beside the node's
//! pose, once on either side.
//!
//! A free cable is guided by nothing, so where its end comes down depends
//! on where it hangs from the gripper and where the environment is. Both
//! are uncertain. An approach that ran its whole reach (`max_distance`),
//! or whose gripper met the environment first (`gripper_collision`),
//! passed beside the face it aimed at. In a fixed world it would do the
//! same again from the same pose. A robot integrator's answer is a search:
//! come down again a little to one side, then to the other.
//!
//! The shifts are across the approach, along the axis on which the end's
//! place relative to the environment spreads most. That spread is the
//! node's particles' hang from the gripper plus the environment's pose
//! noise at the trial's level. A retry goes [`SHIFT_SD`] standard
//! deviations to each side, in that order.

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Translation3, Vector3};

use super::belief::DISTANCE_RESOLUTION;
use super::run::{words, Drive, Seen, Trial};
use super::NavigateError;
use crate::dlo::CableEnd;
use crate::exec::motion::Risk;
use crate::scene::PoseNoise;

/// How far a retry shifts the approach, in standard deviations of the
/// end's place across it. A world that missed has its end beyond the
/// approach's tolerance, about one to two sd to one side (the shipped
/// approaches land in 70-100 % of their build worlds). Two sd brings such
/// an end back near the middle, and one that missed by up to 3 sd still
/// lands within 1 sd of it.
pub const SHIFT_SD: f64 = 2.0;

impl Trial<'_, '_> {
    /// The retries' shifts across `d` (a unit direction) for an approach
    /// from free node `node` at this trial's level ([`shifts_across`]).
    pub(super) fn search_shifts(&self, node: usize, d: &Vector3<f64>) -> Vec<Vector3<f64>> {
        let end_of = |p: &crate::net::Particle| match self.task.grip.end {
            CableEnd::Start => p.nodes.first().copied(),
            CableEnd::End => p.nodes.last().copied(),
        };
        let hangs: Vec<(Vector3<f64>, Vector3<f64>)> = self.nav.net.nodes[node]
            .particles
            .iter()
            .filter_map(|p| end_of(p).map(|e| (Vector3::from(e), Vector3::from(p.gripper.position))))
            .collect();
        let noise = &self.source.nominal().uncertainty().environment;
        shifts_across(&hangs, noise, self.level, d)
    }

    /// Runs the search after approach link `l` from free node `source`
    /// (whose links start from `home`), begun at gripper pose `started`,
    /// saw `first`: while the last attempt missed, back to `started`
    /// (unguarded, the way it came), to `home` shifted by the next of
    /// [`Trial::search_shifts`] (guarded, as every return), and the
    /// approach again. Each missed attempt is a `link` step of the trace,
    /// each way back and shifted return a `return` step. Ok(Ok(seen)): what the last attempt saw;
    /// Ok(Err(cause)) when a shifted return stopped (`return_blocked`,
    /// `simulation_failed`).
    pub(super) fn touch_down_search(
        &mut self,
        s: &mut Drive,
        l: usize,
        score: f64,
        home: &Isometry3<f64>,
        started: &Isometry3<f64>,
        first: Seen,
    ) -> Result<Result<Seen, &'static str>, NavigateError> {
        let net = self.nav.net;
        let link = &net.links[l];
        let mut seen = first;
        let shifts = self.search_shifts(link.source, &Vector3::from(link.step.direction));
        for (k, shift) in shifts.iter().enumerate() {
            let missed = seen.missed && seen.lost != Some(Risk::SimulationFailed);
            if !missed || s.links_run >= self.opts.max_steps {
                break;
            }
            let step = self.step_record("link", Some(l), words(net, l), score, &seen, &s.belief);
            self.record(step, &s.belief, &seen.true_wrench);
            // Back the way the approach came (whatever the end touches
            // now, it came there along this line), then across.
            let before = self.motion;
            let back = self.go_via(&[*started]);
            let status = back.err().unwrap_or("returned").to_string();
            let motion = "back along the approach to where it began".to_string();
            self.record_at_rest("return", motion, status, self.motion - before, &s.belief);
            if let Err(cause) = back {
                return Ok(Err(cause));
            }
            let to =
                Isometry3::from_parts(Translation3::from(home.translation.vector + shift), home.rotation);
            let note = format!(
                ", shifted {:.0} mm across: touch-down search {} of {}",
                shift.norm() * 1e3,
                k + 1,
                shifts.len()
            );
            if let Err(cause) = self.go_home(s, link.source, &to, &note)? {
                return Ok(Err(cause));
            }
            s.links_run += 1;
            seen = self.motion_of(&link.step, link.press.as_ref(), link.aim.as_deref())?;
        }
        Ok(Ok(seen))
    }
}

/// The shifts of a touch-down search across unit direction `d`, m: plus
/// and minus [`SHIFT_SD`] sd along the axis of the largest spread of the
/// end's place relative to the environment (its sign fixed so that its
/// largest component is positive), or none when that spread is below a
/// guarded move's resolution. `hangs` are the particles' (end, gripper)
/// positions (world, m); their spread is the cable's. The environment's
/// rigid motion at level `x` adds its translation, and its rotation
/// (about the scene's origin) times the end's mean lever arm.
pub fn shifts_across(
    hangs: &[(Vector3<f64>, Vector3<f64>)],
    noise: &PoseNoise,
    x: f64,
    d: &Vector3<f64>,
) -> Vec<Vector3<f64>> {
    if hangs.is_empty() {
        return Vec::new();
    }
    let n = hangs.len() as f64;
    let mean_end = hangs.iter().map(|(e, _)| e).sum::<Vector3<f64>>() / n;
    let mean_hang = hangs.iter().map(|(e, g)| e - g).sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    for (e, g) in hangs {
        let v = (e - g) - mean_hang;
        cov += v * v.transpose() / (n - 1.0).max(1.0);
    }
    let translation = Vector3::from(noise.translation_sd) * x;
    let rotation = Vector3::from(noise.rotation_sd_deg).map(f64::to_radians) * x;
    cov += Matrix3::from_diagonal(&translation.component_mul(&translation));
    let arm = mean_end.cross_matrix();
    cov += arm * Matrix3::from_diagonal(&rotation.component_mul(&rotation)) * arm.transpose();
    let across = Matrix3::identity() - d * d.transpose();
    let eigen = SymmetricEigen::new(across * cov * across);
    let k = eigen.eigenvalues.imax();
    let sd = eigen.eigenvalues[k].max(0.0).sqrt();
    if sd * SHIFT_SD < DISTANCE_RESOLUTION {
        return Vec::new();
    }
    let mut axis: Vector3<f64> = eigen.eigenvectors.column(k).into();
    if axis[axis.iamax()] < 0.0 {
        axis = -axis;
    }
    vec![axis * (SHIFT_SD * sd), -axis * (SHIFT_SD * sd)]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> PoseNoise {
        PoseNoise { translation_sd: [0.0; 3], rotation_sd_deg: [0.0; 3] }
    }

    fn close(a: &Vector3<f64>, b: &Vector3<f64>) {
        assert!((a - b).norm() < 1e-9, "{a} against {b}");
    }

    #[test]
    fn the_cable_spread_sets_the_axis_and_the_length() {
        // Ends 4 mm either side of the mean in y (and 1 mm in z, along the
        // approach): sample sd 4 sqrt(2) mm over two particles across -z.
        let g = Vector3::new(0.0, 0.0, 0.1);
        let hangs = [(Vector3::new(0.05, 0.004, 0.051), g), (Vector3::new(0.05, -0.004, 0.049), g)];
        let s = shifts_across(&hangs, &quiet(), 1.0, &-Vector3::z());
        let sd = 0.004 * 2f64.sqrt();
        assert_eq!(s.len(), 2);
        close(&s[0], &Vector3::new(0.0, SHIFT_SD * sd, 0.0));
        close(&s[1], &-s[0]);
    }

    #[test]
    fn the_environment_adds_its_translation_and_its_rotation() {
        let g = Vector3::new(0.0, 0.0, 0.1);
        let hangs = [(Vector3::new(0.1, 0.0, 0.05), g)];
        // Translation sd 3 mm in x, 2 in y, at level 2: x wins, 12 mm.
        let noise = PoseNoise { translation_sd: [0.003, 0.002, 0.001], rotation_sd_deg: [0.0; 3] };
        close(&shifts_across(&hangs, &noise, 2.0, &-Vector3::z())[0], &Vector3::new(0.012, 0.0, 0.0));
        // A 2 degree sd about z moves an end 0.1 m out in x by 0.1 x 2 deg
        // in y; across -z that is the only spread.
        let noise = PoseNoise { translation_sd: [0.0; 3], rotation_sd_deg: [0.0, 0.0, 2.0] };
        let sd = 0.1 * 2f64.to_radians();
        close(&shifts_across(&hangs, &noise, 1.0, &-Vector3::z())[0], &Vector3::new(0.0, SHIFT_SD * sd, 0.0));
        // Along the approach the spread does not count.
        let noise = PoseNoise { translation_sd: [0.0, 0.0, 0.003], rotation_sd_deg: [0.0; 3] };
        assert!(shifts_across(&hangs, &noise, 1.0, &-Vector3::z()).is_empty());
    }
}
