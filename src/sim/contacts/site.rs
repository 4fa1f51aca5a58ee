//! Friction sites: the lagged Coulomb spring at a node or a segment's point
//! on an edge.

use nalgebra::Vector3;

use super::pair::node_site;
use super::SiteKey;

/// One friction site during an increment; its lagged quantities are fixed
/// during a Newton solve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Site {
    pub key: SiteKey,
    /// Lagged contact parameter along the segment (node sites: the node's
    /// own end of its segment).
    pub t: f64,
    /// Lagged normal of the friction's plane.
    pub normal: Vector3<f64>,
    /// Lagged normal force, N.
    pub normal_force: f64,
    /// Stick stiffness, N/m.
    pub stiffness: f64,
    /// Where the material point would be with no tangential force, m.
    pub anchor: Vector3<f64>,
    /// Spring stretch inherited from the last equilibrium, m.
    pub spring0: Vector3<f64>,
    /// Whether the site was stuck at the last equilibrium (None: new).
    pub was_stick: Option<bool>,
    /// A site made during a snap has been anchored where it landed.
    pub landed: bool,
}

/// Huber friction about the anchor: (energy, force magnitude along the
/// slip direction, stuck) for slip `slip` (m), stiffness `k` (N/m) and
/// limit `mu_n` (N).
#[inline]
pub(crate) fn friction_potential(slip: f64, k: f64, mu_n: f64) -> (f64, f64, bool) {
    if k * slip <= mu_n {
        (0.5 * k * slip * slip, k * slip, true)
    } else {
        (mu_n * slip - mu_n * mu_n / (2.0 * k), mu_n, false)
    }
}

impl Site {
    pub(super) fn point(&self, x: &[Vector3<f64>]) -> (usize, f64) {
        match self.key {
            SiteKey::Node(node) => node_site(node, x.len() - 1),
            SiteKey::Edge { segment, .. } => (segment, self.t),
        }
    }

    /// Material point of the cable at the lagged site.
    pub fn material_point(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        let (j, t) = self.point(x);
        x[j] * (1.0 - t) + x[j + 1] * t
    }

    /// Tangential displacement from the anchor in the lagged plane, m.
    pub fn slip_vector(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        let d = self.material_point(x) - self.anchor;
        d - self.normal * self.normal.dot(&d)
    }

    /// The anchor for the lagged plane and material point: the material
    /// point at the increment's start less the inherited stretch.
    pub(super) fn anchor_from(&self, x_start: &[Vector3<f64>]) -> Vector3<f64> {
        self.material_point(x_start) - (self.spring0 - self.normal * self.normal.dot(&self.spring0))
    }

    /// The friction force on the cable at `x` (N), whether it sticks, and
    /// the spring's stretch.
    pub(super) fn force(&self, mu: f64, x: &[Vector3<f64>]) -> (Vector3<f64>, bool, Vector3<f64>) {
        let s = self.slip_vector(x);
        let slip = s.norm();
        let (_, fmag, stick) = friction_potential(slip, self.stiffness, mu * self.normal_force);
        let dir = if slip > 0.0 { s / slip } else { Vector3::zeros() };
        (-dir * fmag, stick, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_is_a_spring_then_coulomb() {
        let (e, f, stick) = friction_potential(1e-6, 1e4, 0.1);
        assert!(stick && (f - 1e-2).abs() < 1e-15 && (e - 0.5e-8).abs() < 1e-20);
        let (_, f, stick) = friction_potential(1e-3, 1e4, 0.1);
        assert!(!stick && f == 0.1);
    }
}
