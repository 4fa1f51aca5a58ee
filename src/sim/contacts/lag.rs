//! Lagging and output: the sites' lagged normal forces, planes and anchors
//! updated from a solution, and the contacts reported at equilibrium.

use nalgebra::{Point3, Vector3};

use crate::sim::env::Environment;
use crate::sim::model::RodModel;
use crate::sim::state::{Contact, FrictionState};

use super::{ContactMemory, PairKey, PairMemory, Pairs, SiteMemory, LAG_AGREEMENT, LAG_FLOOR};

/// A site's normal force, plane normal and contact parameter measured from
/// its pairs' geometry.
struct Measured {
    normal_force: f64,
    normal: Vector3<f64>,
    t: f64,
    /// How many of the site's pairs touch.
    touching: usize,
}

impl Pairs {
    /// Each site's normal force, plane normal and contact parameter at `x`,
    /// from its pairs: the sum of their normal forces, the direction of
    /// their resultant.
    fn measure<E: Environment + ?Sized>(
        &self,
        env: &E,
        model: &RodModel,
        x: &[Vector3<f64>],
    ) -> Vec<Measured> {
        let r = model.dlo.radius;
        let mut out: Vec<Measured> = self
            .sites
            .iter()
            .map(|s| Measured { normal_force: 0.0, normal: Vector3::zeros(), t: s.t, touching: 0 })
            .collect();
        for p in &self.list {
            let g = p.geometry(env, x);
            let pen = r - g.distance;
            if !(pen > 0.0 && g.weight > 0.0) {
                continue;
            }
            let Some(k) = self.sites.iter().position(|s| s.key == p.key.site()) else { continue };
            let f = g.weight * p.stiffness * pen;
            out[k].normal_force += f;
            out[k].normal += g.normal * f;
            out[k].touching += 1;
            if matches!(p.key, PairKey::Edge { .. }) {
                out[k].t = g.t;
            }
        }
        for (m, s) in out.iter_mut().zip(&self.sites) {
            let l = m.normal.norm();
            m.normal = if l > 0.0 { m.normal / l } else { s.normal };
        }
        out
    }

    /// Updates every site's lagged normal force, plane normal and contact
    /// point from the solution `x`, the anchors from `x_start`, and
    /// stiffens pairs that penetrate more than 1 % of the radius. Returns
    /// whether the solution disagrees with the lagged potential it solved:
    /// some site's friction force, recomputed with the solution's own
    /// normal force, plane and contact point, differs by more than
    /// [`LAG_AGREEMENT`] of its Coulomb limit while all sites' together
    /// change by more than [`LAG_FLOOR`] of the cable's load scale, or a
    /// stiffness changed. With `land`, a site made during this increment is
    /// anchored where the solution first has it touch (see
    /// `increment::Attempt::Snap`).
    ///
    /// The normal forces are updated by a secant step over the last two
    /// rounds rather than taken as they come: a pushed end's normal force
    /// depends on its own friction (through the cable's bending; an end
    /// wedged in a corner, strongly), and plain substitution can converge by
    /// as little as a few per cent per round, or swing. `accelerate` is
    /// false for the first update of an increment, whose solve started from
    /// the predictor.
    #[allow(clippy::too_many_arguments)]
    pub fn update_lag<E: Environment + ?Sized>(
        &mut self,
        env: &E,
        model: &RodModel,
        x: &[Vector3<f64>],
        x_start: &[Vector3<f64>],
        accelerate: bool,
        land: bool,
    ) -> bool {
        let r = model.dlo.radius;
        let mu = model.dlo.friction;
        let floor = LAG_FLOOR * model.force_scale;
        let mut changed = false;
        let (mut total_change, mut off_limit) = (0.0, false);
        for p in self.list.iter_mut() {
            let pen = r - p.geometry(env, x).distance;
            if pen > 0.01 * r {
                p.stiffness *= (pen / (0.004 * r)).clamp(2.0, 100.0);
                changed = true;
            }
        }
        let measured = self.measure(env, model, x);
        if !accelerate {
            self.lam_prev.clear();
        }
        self.lam_out.clear();
        for (s, m) in self.sites.iter_mut().zip(&measured) {
            let (before, _, _) = s.force(mu, x);
            let had = s.normal_force > 0.0;
            s.normal_force = m.normal_force;
            // A site touching several pieces (a corner) keeps its plane for
            // the increment: the resultant's direction follows the split of
            // the normal force between the faces, which a round's solution
            // may move far, while the friction it gives does not.
            if m.touching == 1 || !had {
                s.normal = m.normal;
            }
            s.t = m.t;
            if land && s.was_stick.is_none() && !s.landed && m.normal_force > 0.0 {
                // A contact made during a snap: anchored where it landed.
                s.landed = true;
                s.anchor = s.material_point(x);
            } else if !s.landed {
                s.anchor = s.anchor_from(x_start);
            }
            let (after, _, _) = s.force(mu, x);
            let change = (after - before).norm();
            total_change += change;
            off_limit |= change > LAG_AGREEMENT * mu * m.normal_force;
            self.lam_out.push(m.normal_force);
        }
        // A secant step on each site's normal force: the slope rho of the
        // map from the lagged normal force to the solution's, over the last
        // two rounds, and the fixed point of that linear map,
        // lambda_in + (lambda_out - lambda_in) / (1 - rho).
        if self.lam_prev.len() == self.sites.len() {
            for (k, s) in self.sites.iter_mut().enumerate() {
                let (in_prev, out_prev) = self.lam_prev[k];
                let d_in = self.lam_in[k] - in_prev;
                if self.lam_out[k] > 0.0 && d_in.abs() > 0.0 {
                    // rho < 0 (the force swings) damps; 0 < rho < 1
                    // extrapolates (at most tenfold); rho > 1 (substitution
                    // runs away: friction lowering the normal force that
                    // bounds it) steps back toward the fixed point.
                    let rho = match (self.lam_out[k] - out_prev) / d_in {
                        r if r.is_nan() => 0.0,
                        r if r > 0.9 && r <= 1.0 => 0.9,
                        r if r > 1.0 && r < 1.1 => 1.1,
                        r => r.clamp(-100.0, 10.0),
                    };
                    let step = self.lam_out[k] - self.lam_in[k];
                    let secant = self.lam_in[k] + step / (1.0 - rho);
                    // A secant through zero would switch the friction off:
                    // plain substitution instead.
                    s.normal_force = if secant > 0.0 { secant } else { self.lam_out[k] };
                }
            }
        }
        self.lam_prev.clear();
        self.lam_prev.extend(self.lam_in.iter().zip(&self.lam_out).map(|(a, b)| (*a, *b)));
        self.lam_in.clear();
        self.lam_in.extend(self.sites.iter().map(|s| s.normal_force));
        changed || (off_limit && total_change > floor)
    }

    /// The contacts at `x` (those that touch), and the memory to keep.
    /// Also returns whether a contact was made, lost or started to slip,
    /// and the deepest penetration (m).
    pub fn contacts<E: Environment + ?Sized>(
        &self,
        env: &E,
        model: &RodModel,
        x: &[Vector3<f64>],
        previous: &ContactMemory,
        contacts: &mut Vec<Contact>,
        memory: &mut ContactMemory,
    ) -> (bool, f64) {
        let r = model.dlo.radius;
        let mu = model.dlo.friction;
        contacts.clear();
        memory.clear();
        let measured = self.measure(env, model, x);
        let mut event = false;
        let mut deepest: f64 = 0.0;
        // The sites first: their friction, return-mapped.
        let mut state: Vec<(Vector3<f64>, FrictionState, Vector3<f64>)> =
            Vec::with_capacity(self.sites.len());
        for (s, m) in self.sites.iter().zip(&measured) {
            let (force, stick, u) = s.force(mu, x);
            let friction = if stick && mu > 0.0 { FrictionState::Stick } else { FrictionState::Slip };
            // A sliding contact's spring stays at the limit.
            let limit = mu * m.normal_force / s.stiffness;
            let spring = if u.norm() > limit && u.norm() > 0.0 { u * (limit / u.norm()) } else { u };
            state.push((force, friction, spring));
            if m.normal_force > 0.0 {
                event |= s.was_stick == Some(true) && friction == FrictionState::Slip;
                memory.sites.push(SiteMemory {
                    key: s.key,
                    normal_force: m.normal_force,
                    normal: m.normal,
                    t: m.t,
                    spring,
                    stick: friction == FrictionState::Stick,
                });
            }
        }
        for p in &self.list {
            let g = p.geometry(env, x);
            let pen = r - g.distance;
            if !(pen > 0.0 && g.weight > 0.0) {
                continue;
            }
            let normal_force = g.weight * p.stiffness * pen;
            let Some(k) = self.sites.iter().position(|s| s.key == p.key.site()) else { continue };
            let (force, friction, spring) = state[k];
            // The site's friction shared by its pairs' normal forces.
            let share =
                if measured[k].normal_force > 0.0 { normal_force / measured[k].normal_force } else { 0.0 };
            event |= !p.remembered;
            deepest = deepest.max(pen);
            contacts.push(Contact {
                segment: g.segment,
                t: g.t,
                piece: p.key.piece(),
                surface_point: Point3::from(g.surface),
                normal: g.normal,
                rounded: g.rounded,
                normal_force,
                friction_force: force * share,
                friction,
                penetration: pen,
                spring,
                stiffness: p.stiffness,
            });
            memory.pairs.push(PairMemory {
                key: p.key,
                ends: p.ends,
                stiffness: p.stiffness,
                normal: g.normal,
            });
        }
        // A contact of the last equilibrium with no successor: lost.
        event |= previous.pairs.iter().any(|m| !memory.pairs.iter().any(|k| k.key == m.key));
        (event, deepest)
    }
}
