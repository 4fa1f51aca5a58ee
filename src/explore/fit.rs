//! The least-squares fit of the environment's pose in the plane of a face
//! from probe points on its border edges (DESIGN §10.4).
//!
//! The environment is the nominal model moved rigidly, as
//! [`crate::exec::perturb`] moves it: rotated by `yaw` about the normal
//! through the scene file's origin, then translated by `(x, y)` in the
//! face's plane. Each probe is a point `p` (m, world frame, in the face's
//! plane coordinates) where the cable end was found on the border edge it
//! was sent to; that edge's nominal line is a point `a` on it and its
//! outward in-plane normal `n`. The residual of a probe is its signed
//! distance from the moved line, `n · (R(-yaw) (p - t) - a)` (m), and the
//! fit minimises the residuals' sum of squares by Gauss-Newton from the
//! nominal pose (the residual is linear in `t` and smooth in `yaw`; three
//! to five iterations converge to 1e-12 m on a well-posed set).
//!
//! A fit is only as good as its probes: it needs three, on at least two
//! non-parallel edges, and it must explain every probe: a probe whose
//! residual exceeds the tolerance is an outlier (the end caught on
//! something, or met another edge than the one it was sent to). The
//! worst such probe is dropped and the fit repeated while at least three
//! remain on two non-parallel edges; what is left unexplained is
//! [`FitStatus::Inconsistent`].

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::Serialize;

/// A probe: where the end was found on an edge, and that edge's nominal
/// line. Plane coordinates, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EdgeProbe {
    /// The measured point.
    pub point: [f64; 2],
    /// A point on the edge's nominal line.
    pub line_point: [f64; 2],
    /// The edge's outward unit normal in the plane (nominal).
    pub normal: [f64; 2],
}

/// A planar pose: the nominal model rotated by `yaw` about the origin,
/// then moved by `(x, y)`. m and rad.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PlanarPose {
    /// Translation along the plane's first axis, m.
    pub x: f64,
    /// Translation along the plane's second axis, m.
    pub y: f64,
    /// Rotation about the plane's normal, rad.
    pub yaw: f64,
}

impl PlanarPose {
    /// Where the nominal point `p` goes.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [c * p[0] - s * p[1] + self.x, s * p[0] + c * p[1] + self.y]
    }
}

/// How a fit came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    /// Every probe kept is explained within the tolerance.
    Explained,
    /// Fewer than three probes, or none on two non-parallel edges: the
    /// pose is not determined.
    Underdetermined,
    /// Some probe stays unexplained whatever is dropped.
    Inconsistent,
}

/// A fit of the pose to probes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseFit {
    /// The outcome.
    pub status: FitStatus,
    /// The fitted pose.
    pub pose: PlanarPose,
    /// Each probe's residual at the fitted pose (dropped ones included), m.
    pub residuals: Vec<f64>,
    /// Root mean square of the kept probes' residuals, m.
    pub rms: f64,
    /// The probes dropped as outliers, by index.
    pub rejected: Vec<usize>,
}

/// Two normals closer than this (sine of their angle) are parallel.
const PARALLEL_SIN: f64 = 0.2;

/// The signed distance of `p`'s point from its edge line moved by `pose`, m.
pub fn residual(p: &EdgeProbe, pose: &PlanarPose) -> f64 {
    let (s, c) = pose.yaw.sin_cos();
    let (dx, dy) = (p.point[0] - pose.x, p.point[1] - pose.y);
    // R(-yaw) (p - t)
    let q = [c * dx + s * dy, -s * dx + c * dy];
    p.normal[0] * (q[0] - p.line_point[0]) + p.normal[1] * (q[1] - p.line_point[1])
}

/// Whether `probes` (the kept ones) determine a planar pose: three or more
/// on at least two non-parallel edges.
pub fn determined(probes: &[&EdgeProbe]) -> bool {
    probes.len() >= 3
        && probes.iter().any(|a| {
            probes
                .iter()
                .any(|b| (a.normal[0] * b.normal[1] - a.normal[1] * b.normal[0]).abs() > PARALLEL_SIN)
        })
}

/// The least-squares pose of `probes` alone (no outlier test), from the
/// nominal pose; None when the normal equations are singular.
pub fn least_squares(probes: &[&EdgeProbe]) -> Option<PlanarPose> {
    least_squares_prior(probes, None)
}

/// The same with a Gaussian prior on the nominal pose, which keeps one or
/// two probes' normal equations regular (each probe moves only what it
/// sees): `prior` holds its standard deviations of x, y (m) and yaw (rad)
/// each divided by a probe residual's standard deviation (m), the
/// probes' residuals being weighted 1.
pub fn least_squares_prior(probes: &[&EdgeProbe], prior: Option<[f64; 3]>) -> Option<PlanarPose> {
    let mut pose = PlanarPose::default();
    for _ in 0..20 {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for p in probes {
            let r = residual(p, &pose);
            let (s, c) = pose.yaw.sin_cos();
            let (dx, dy) = (p.point[0] - pose.x, p.point[1] - pose.y);
            let n = Vector2::new(p.normal[0], p.normal[1]);
            // d/dt of n · R(-yaw)(p - t) = -R(yaw) n; d/dyaw = n · d/dyaw R(-yaw) (p - t).
            let rn = Vector2::new(c * n.x - s * n.y, s * n.x + c * n.y);
            let dq = Vector2::new(-s * dx + c * dy, -c * dx - s * dy);
            let j = Vector3::new(-rn.x, -rn.y, n.dot(&dq));
            jtj += j * j.transpose();
            jtr += j * r;
        }
        if let Some(sd) = prior {
            let x = [pose.x, pose.y, pose.yaw];
            for i in 0..3 {
                jtj[(i, i)] += 1.0 / (sd[i] * sd[i]);
                jtr[i] += x[i] / (sd[i] * sd[i]);
            }
        }
        let step = jtj.try_inverse()? * jtr;
        pose.x -= step.x;
        pose.y -= step.y;
        pose.yaw -= step.z;
        if step.norm() < 1e-13 {
            break;
        }
    }
    Some(pose)
}

/// Fits the pose to `probes`, dropping outliers whose residual exceeds
/// `tolerance` (m): while the kept probes are not all explained, the one
/// whose removal leaves the best-explained rest (least root mean square
/// residual among the rests explained within the tolerance, else among
/// all) is dropped, as long as four remain on two non-parallel edges
/// (three probes fit any three lines exactly: dropping down to three
/// proves nothing).
pub fn fit_pose(probes: &[EdgeProbe], tolerance: f64) -> PoseFit {
    let solve = |kept: &[usize]| -> Option<(PlanarPose, Vec<f64>, f64)> {
        let set: Vec<&EdgeProbe> = kept.iter().map(|&i| &probes[i]).collect();
        if !determined(&set) {
            return None;
        }
        let pose = least_squares(&set)?;
        let residuals: Vec<f64> = probes.iter().map(|p| residual(p, &pose)).collect();
        let rms = (kept.iter().map(|&i| residuals[i].powi(2)).sum::<f64>() / kept.len() as f64).sqrt();
        Some((pose, residuals, rms))
    };
    let explained = |kept: &[usize], r: &[f64]| kept.iter().all(|&i| r[i].abs() <= tolerance);
    let mut kept: Vec<usize> = (0..probes.len()).collect();
    let mut rejected = Vec::new();
    let Some(mut best) = solve(&kept) else {
        return PoseFit {
            status: FitStatus::Underdetermined,
            pose: PlanarPose::default(),
            residuals: probes.iter().map(|p| residual(p, &PlanarPose::default())).collect(),
            rms: f64::NAN,
            rejected,
        };
    };
    loop {
        let (pose, residuals, rms) = best.clone();
        if explained(&kept, &residuals) {
            return PoseFit { status: FitStatus::Explained, pose, residuals, rms, rejected };
        }
        let drop = (kept.len() > 4)
            .then(|| {
                kept.iter()
                    .filter_map(|&d| {
                        let rest: Vec<usize> = kept.iter().copied().filter(|&i| i != d).collect();
                        let s = solve(&rest)?;
                        let ok = explained(&rest, &s.1);
                        Some((d, rest, s, ok))
                    })
                    .min_by(|a, b| b.3.cmp(&a.3).then(a.2 .2.total_cmp(&b.2 .2)))
            })
            .flatten();
        let Some((d, rest, s, _)) = drop else {
            return PoseFit { status: FitStatus::Inconsistent, pose, residuals, rms, rejected };
        };
        rejected.push(d);
        kept = rest;
        best = s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apply_rotates_then_translates() {
        let p = PlanarPose { x: 1.0, y: 2.0, yaw: std::f64::consts::FRAC_PI_2 };
        let q = p.apply([1.0, 0.0]);
        assert!((q[0] - 1.0).abs() < 1e-12 && (q[1] - 3.0).abs() < 1e-12, "{q:?}");
    }
}
