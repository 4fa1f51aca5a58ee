//! The rod's potential energy, its gradient and its banded Hessian.
//!
//! Terms: discrete-elastic-rod bending (Bergou et al. 2008, isotropic and
//! twist-free) relative to a rest curvature, the gripper clamp as two
//! boundary half-cells, an axial penalty for inextensibility, gravity and an
//! optional end force. The contact and friction terms are in
//! [`super::contacts`].
//!
//! Bending at an interior node i with edges a = x_i - x_{i-1}, b = x_{i+1} - x_i:
//! the curvature binormal kb = 2 a x b / (|a||b| + a.b), |kb| = 2 tan(phi/2),
//! and E_i = EI / (2 lbar) |kb - kb_rest|^2 with lbar = (l_{i-1} + l_i) / 2.
//! For small angles |kb| ~ phi = kappa lbar, so E_i ~ EI/2 kappa^2 lbar: the
//! continuum energy of the node's Voronoi cell. The clamp imposes the tangent
//! t at the grip node g: the half-cell between the clamp and the first free
//! edge on each side is the same term with one edge replaced by t and
//! lbar = l/2 (the cell from the grip point to the middle of the edge).

use nalgebra::{Matrix3, Vector3};

use super::banded::BandedMatrix;
use super::model::RodModel;
use super::natural::RestFrame;
use crate::dlo::{CableEnd, GRAVITY};

/// Energy, gradient and Hessian of one bending term with respect to its two
/// edge vectors a and b.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BendTerm {
    pub energy: f64,
    pub ga: Vector3<f64>,
    pub gb: Vector3<f64>,
    pub haa: Matrix3<f64>,
    pub hab: Matrix3<f64>,
    pub hbb: Matrix3<f64>,
}

/// Bending term k |kb(a, b) - r|^2 with k = EI / (2 lbar). `None` when an
/// edge has zero length or the edges fold back onto each other.
pub(crate) fn bend_term(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    k: f64,
    r: &Vector3<f64>,
    hessian: bool,
) -> Option<BendTerm> {
    let la = a.norm();
    let lb = b.norm();
    if !(la > 0.0 && lb > 0.0) {
        return None;
    }
    let u = a / la;
    let v = b / lb;
    let c = u.dot(&v);
    let opc = 1.0 + c;
    if !(opc > 1e-10) {
        return None;
    }
    // |kb|^2 = 4 (1 - c) / (1 + c): a function of the cosine only.
    let mut energy = 4.0 * k * (1.0 - c) / opc;
    let fp = -8.0 * k / (opc * opc);
    let fpp = 16.0 * k / (opc * opc * opc);
    let wa = v - u * c;
    let wb = u - v * c;
    let ca = wa / la;
    let cb = wb / lb;
    let mut ga = ca * fp;
    let mut gb = cb * fp;
    let mut haa = Matrix3::zeros();
    let mut hab = Matrix3::zeros();
    let mut hbb = Matrix3::zeros();
    let id = Matrix3::identity();
    if hessian {
        let pu = id - u * u.transpose();
        let pv = id - v * v.transpose();
        let caa = -(u * wa.transpose() + wa * u.transpose() + pu * c) / (la * la);
        let cbb = -(v * wb.transpose() + wb * v.transpose() + pv * c) / (lb * lb);
        let cab = pu * pv / (la * lb);
        haa = caa * fp + ca * ca.transpose() * fpp;
        hbb = cbb * fp + cb * cb.transpose() * fpp;
        hab = cab * fp + ca * cb.transpose() * fpp;
    }
    let r2 = r.norm_squared();
    if r2 > 0.0 {
        // Cross term -2 k kb.r = -4 k m / D, m = (a x b).r, D = |a||b|(1 + c).
        let m = a.dot(&b.cross(r));
        let d = la * lb * opc;
        let ma = b.cross(r);
        let mb = r.cross(a);
        let da = u * lb + b;
        let db = v * la + a;
        let qa = ma / d - da * (m / (d * d));
        let qb = mb / d - db * (m / (d * d));
        energy += -4.0 * k * m / d + k * r2;
        ga -= qa * (4.0 * k);
        gb -= qb * (4.0 * k);
        if hessian {
            let d2 = d * d;
            let d3 = d2 * d;
            let pu = id - u * u.transpose();
            let pv = id - v * v.transpose();
            let daa = pu * (lb / la);
            let dbb = pv * (la / lb);
            let dab = u * v.transpose() + id;
            let mab = -r.cross_matrix();
            let qaa = -(ma * da.transpose() + da * ma.transpose()) / d2 - daa * (m / d2)
                + da * da.transpose() * (2.0 * m / d3);
            let qbb = -(mb * db.transpose() + db * mb.transpose()) / d2 - dbb * (m / d2)
                + db * db.transpose() * (2.0 * m / d3);
            let qab = mab / d - (ma * db.transpose() + da * mb.transpose()) / d2 - dab * (m / d2)
                + da * db.transpose() * (2.0 * m / d3);
            haa -= qaa * (4.0 * k);
            hbb -= qbb * (4.0 * k);
            hab -= qab * (4.0 * k);
        }
    }
    Some(BendTerm { energy, ga, gb, haa, hab, hbb })
}

/// Everything the energy needs besides node positions, for one gripper pose.
#[derive(Clone, Copy)]
pub(crate) struct Context<'a> {
    pub model: &'a RodModel,
    /// Unit cable tangent at the grip, in the direction of increasing node index.
    pub tangent: Vector3<f64>,
    /// The natural curvature's binormals (lagged: see [`super::natural`]).
    pub rest: &'a RestFrame,
}

/// The parts of the energy, J.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energies {
    /// Bending (with the clamp half-cells), J.
    pub bending: f64,
    /// Axial penalty, J.
    pub stretching: f64,
    /// Gravity, J (zero at z = 0).
    pub gravity: f64,
    /// Potential of the end force, J.
    pub external: f64,
    /// Contact penalty, J.
    pub contact: f64,
    /// Friction potential, J.
    pub friction: f64,
}

impl Energies {
    /// Sum of all parts, J.
    pub fn total(&self) -> f64 {
        self.bending + self.stretching + self.gravity + self.external + self.contact + self.friction
    }
}

/// Where derivatives go. `grad` has one entry per node (the grip node's entry
/// is the force the clamp must apply), `clamp_tangent_grad` is dE/dt at the
/// clamp, `hessian` (if any) the banded Hessian in node-major order.
pub(crate) struct Derivatives<'a> {
    pub grad: &'a mut [Vector3<f64>],
    pub clamp_tangent_grad: Vector3<f64>,
    pub hessian: Option<&'a mut BandedMatrix>,
}

/// Elastic, gravitational and external energy of `x` and, when `der` is
/// given, its gradient and Hessian (contact and friction are zero here).
/// The Hessian is exact and may be indefinite far from equilibrium.
/// Returns `None` for a degenerate configuration (a zero-length or folded
/// edge).
pub(crate) fn evaluate(
    ctx: &Context,
    x: &[Vector3<f64>],
    mut der: Option<&mut Derivatives>,
) -> Option<Energies> {
    let model = ctx.model;
    let dlo = &model.dlo;
    let n = model.segments();
    let g = model.grip_node;
    let ei = dlo.bending_stiffness;
    let mut en = Energies::default();
    let want_h = der.as_ref().is_some_and(|d| d.hessian.is_some());
    if let Some(d) = der.as_deref_mut() {
        for v in d.grad.iter_mut() {
            *v = Vector3::zeros();
        }
        d.clamp_tangent_grad = Vector3::zeros();
        if let Some(h) = d.hessian.as_deref_mut() {
            h.reset(3 * (n + 1), 8);
        }
    }

    let rest = ctx.rest;
    let zero = Vector3::zeros();
    let rest_at = |i: usize| rest.node.get(i).copied().unwrap_or(zero);
    let clamp_rest = rest.clamp;

    // Interior bending terms.
    for i in 1..n {
        if i == g {
            continue;
        }
        let a = x[i] - x[i - 1];
        let b = x[i + 1] - x[i];
        let lbar = 0.5 * (model.rest_lengths[i - 1] + model.rest_lengths[i]);
        let t = bend_term(&a, &b, ei / (2.0 * lbar), &rest_at(i), want_h)?;
        en.bending += t.energy;
        if let Some(d) = der.as_deref_mut() {
            d.grad[i - 1] -= t.ga;
            d.grad[i] += t.ga - t.gb;
            d.grad[i + 1] += t.gb;
            if let Some(h) = d.hessian.as_deref_mut() {
                h.add_edge_pair(i, &t.haa, &t.hab, &t.hbb);
            }
        }
    }
    // Clamp half-cells: the clamp tangent is a fixed edge direction.
    if g < n {
        let b = x[g + 1] - x[g];
        let lbar = 0.5 * model.rest_lengths[g];
        let t = bend_term(&ctx.tangent, &b, ei / (2.0 * lbar), &clamp_rest[1], want_h)?;
        en.bending += t.energy;
        if let Some(d) = der.as_deref_mut() {
            d.grad[g] -= t.gb;
            d.grad[g + 1] += t.gb;
            d.clamp_tangent_grad += t.ga;
            if let Some(h) = d.hessian.as_deref_mut() {
                // The grip node's blocks are pinned by the solver; kept so the
                // Hessian is the true one.
                h.add_edge(g, &t.hbb);
            }
        }
    }
    if g > 0 {
        let a = x[g] - x[g - 1];
        let lbar = 0.5 * model.rest_lengths[g - 1];
        let t = bend_term(&a, &ctx.tangent, ei / (2.0 * lbar), &clamp_rest[0], want_h)?;
        en.bending += t.energy;
        if let Some(d) = der.as_deref_mut() {
            d.grad[g - 1] -= t.ga;
            d.grad[g] += t.ga;
            d.clamp_tangent_grad += t.gb;
            if let Some(h) = d.hessian.as_deref_mut() {
                h.add_edge(g - 1, &t.haa);
            }
        }
    }

    // Axial penalty EA/(2 l) (|e| - l)^2.
    let ks = model.axial_stiffness;
    for (j, &l) in model.rest_lengths.iter().enumerate() {
        let e = x[j + 1] - x[j];
        let len = e.norm();
        if !(len > 0.0) {
            return None;
        }
        let strain = (len - l) / l;
        en.stretching += 0.5 * ks * l * strain * strain;
        if let Some(d) = der.as_deref_mut() {
            let u = e / len;
            let f = u * (ks * strain);
            d.grad[j] -= f;
            d.grad[j + 1] += f;
            if let Some(h) = d.hessian.as_deref_mut() {
                let uu = u * u.transpose();
                // Exact, compression included: a pushed cable's softest mode
                // is its buckling mode, which the compression term softens
                // (without it Newton converges only linearly there).
                let hee = uu * (ks / l) + (Matrix3::identity() - uu) * (ks * strain / len);
                h.add_edge(j, &hee);
            }
        }
    }

    // Gravity and the end force: linear.
    for (i, m) in model.node_masses.iter().enumerate() {
        en.gravity += m * GRAVITY * x[i].z;
        if let Some(d) = der.as_deref_mut() {
            d.grad[i].z += m * GRAVITY;
        }
    }
    if let Some((end, f)) = model.end_force {
        let k = match end {
            CableEnd::Start => 0,
            CableEnd::End => n,
        };
        en.external -= f.dot(&x[k]);
        if let Some(d) = der {
            d.grad[k] -= f;
        }
    }

    let total = en.total();
    if total.is_finite() {
        Some(en)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd_check(a: Vector3<f64>, b: Vector3<f64>, r: Vector3<f64>) {
        let k = 0.37;
        let t = bend_term(&a, &b, k, &r, true).expect("regular");
        let h = 1e-6;
        let y = [a, b];
        for blk in 0..2 {
            for comp in 0..3 {
                let mut yp = y;
                let mut ym = y;
                yp[blk][comp] += h;
                ym[blk][comp] -= h;
                let tp = bend_term(&yp[0], &yp[1], k, &r, true).expect("regular");
                let tm = bend_term(&ym[0], &ym[1], k, &r, true).expect("regular");
                let fd = (tp.energy - tm.energy) / (2.0 * h);
                let an = if blk == 0 { t.ga[comp] } else { t.gb[comp] };
                assert!((fd - an).abs() < 1e-6 * (1.0 + an.abs()), "grad {blk}/{comp}: {fd} vs {an}");
                // Hessian columns from gradient differences.
                let dga = (tp.ga - tm.ga) / (2.0 * h);
                let dgb = (tp.gb - tm.gb) / (2.0 * h);
                for row in 0..3 {
                    let (an_a, an_b) = if blk == 0 {
                        (t.haa[(row, comp)], t.hab.transpose()[(row, comp)])
                    } else {
                        (t.hab[(row, comp)], t.hbb[(row, comp)])
                    };
                    assert!((dga[row] - an_a).abs() < 1e-5 * (1.0 + an_a.abs()), "H a{row} {blk}{comp}");
                    assert!((dgb[row] - an_b).abs() < 1e-5 * (1.0 + an_b.abs()), "H b{row} {blk}{comp}");
                }
            }
        }
    }

    #[test]
    fn bending_derivatives_match_finite_differences() {
        let a = Vector3::new(1.0, 0.2, -0.1);
        let b = Vector3::new(0.8, 0.5, 0.3);
        fd_check(a, b, Vector3::zeros());
        fd_check(a, b, Vector3::new(0.1, -0.3, 0.2));
        fd_check(Vector3::new(0.01, 0.0, 0.0), Vector3::new(0.005, 0.0, -0.008), Vector3::new(0.0, 0.4, 0.0));
    }

    #[test]
    fn bending_energy_is_curvature_binormal_squared() {
        // Independent of the cosine form: 2 a x b / (|a||b| + a.b) directly.
        let a = Vector3::new(0.3, -0.1, 0.2);
        let b = Vector3::new(0.1, 0.4, 0.25);
        let r = Vector3::new(0.2, 0.1, -0.3);
        let kb = a.cross(&b) * 2.0 / (a.norm() * b.norm() + a.dot(&b));
        let t = bend_term(&a, &b, 1.7, &r, false).expect("regular");
        assert!((t.energy - 1.7 * (kb - r).norm_squared()).abs() < 1e-12);
        // |kb| = 2 tan(phi / 2).
        let phi = (a.dot(&b) / (a.norm() * b.norm())).acos();
        assert!((kb.norm() - 2.0 * (phi / 2.0).tan()).abs() < 1e-12);
    }

    use crate::sim::natural::transport;

    #[test]
    fn transport_is_a_rotation_onto_the_new_tangent() {
        let from = Vector3::new(1.0, 0.0, 0.0);
        let to = Vector3::new(0.6, 0.8, 0.0);
        let d = Vector3::new(0.0, 0.0, 1.0);
        let e = Vector3::new(0.0, 1.0, 0.0);
        assert!((transport(&from, &from, &to) - to).norm() < 1e-14);
        assert!((transport(&d, &from, &to) - d).norm() < 1e-14);
        let te = transport(&e, &from, &to);
        assert!(te.dot(&to).abs() < 1e-14 && (te.norm() - 1.0).abs() < 1e-14);
    }

    fn test_model(grip_distance: f64) -> RodModel {
        let dlo = crate::dlo::Dlo {
            length: 0.1,
            radius: 0.002,
            bending_stiffness: 0.003,
            mass_per_length: 0.05,
            friction: 0.4,
            segments: 6,
            rest_curvature: [3.0, -2.0],
        };
        let grip = crate::dlo::Grip { end: CableEnd::Start, distance: grip_distance };
        RodModel::new(&dlo, grip)
            .expect("valid")
            .with_end_force(CableEnd::End, Vector3::new(0.01, -0.02, 0.03))
            .expect("finite")
    }

    /// A bent, slightly stretched configuration (so that every edge has its
    /// exact Hessian).
    fn test_config(model: &RodModel) -> Vec<Vector3<f64>> {
        let mut x = vec![Vector3::zeros()];
        for (j, l) in model.rest_lengths.iter().enumerate() {
            let a = 0.3 * j as f64;
            let dir = Vector3::new(a.cos(), 0.2 * a.sin(), a.sin() * 0.5).normalize();
            let p = x[j] + dir * (l * 1.0003);
            x.push(p);
        }
        x
    }

    #[test]
    fn full_energy_derivatives_match_finite_differences() {
        for grip_distance in [0.05, 0.0, 0.1] {
            let model = test_model(grip_distance);
            let n1 = model.nodes();
            let x = test_config(&model);
            let tangent = Vector3::new(1.0, 0.1, -0.2).normalize();
            let d1 = Vector3::new(0.3, 1.0, 2.0).cross(&tangent).normalize();
            let d2 = tangent.cross(&d1);
            // The natural curvature's frame of another configuration (lagged,
            // as the solver has it): fixed for these derivatives.
            let bent: Vec<Vector3<f64>> =
                x.iter().map(|p| p + Vector3::new(0.0, 0.3 * p.x * p.x, 0.0)).collect();
            let rest = RestFrame::new(&model, &bent, &tangent, &d1, &d2).expect("regular");
            assert!(rest.node.iter().chain(&rest.clamp).any(|r| r.norm() > 0.0));
            let ctx = Context { model: &model, tangent, rest: &rest };
            let ctx_h = ctx;
            let mut grad = vec![Vector3::zeros(); n1];
            let mut h = BandedMatrix::default();
            let mut der =
                Derivatives { grad: &mut grad, clamp_tangent_grad: Vector3::zeros(), hessian: None };
            evaluate(&ctx, &x, Some(&mut der)).expect("regular");
            let tgrad = der.clamp_tangent_grad;
            let mut grad_h = vec![Vector3::zeros(); n1];
            let mut der_h = Derivatives {
                grad: &mut grad_h,
                clamp_tangent_grad: Vector3::zeros(),
                hessian: Some(&mut h),
            };
            evaluate(&ctx_h, &x, Some(&mut der_h)).expect("regular");
            let eps = 1e-7;
            let mut gp = vec![Vector3::zeros(); n1];
            let mut gm = vec![Vector3::zeros(); n1];
            for i in 0..n1 {
                for k in 0..3 {
                    let mut xp = x.clone();
                    let mut xm = x.clone();
                    xp[i][k] += eps;
                    xm[i][k] -= eps;
                    let ep = evaluate(&ctx, &xp, None).expect("regular").total();
                    let em = evaluate(&ctx, &xm, None).expect("regular").total();
                    let fd = (ep - em) / (2.0 * eps);
                    assert!(
                        (fd - grad[i][k]).abs() < 1e-6 * (1.0 + grad[i][k].abs()),
                        "grad {i}.{k}: {fd} vs {}",
                        grad[i][k]
                    );
                    let mut dp =
                        Derivatives { grad: &mut gp, clamp_tangent_grad: Vector3::zeros(), hessian: None };
                    evaluate(&ctx_h, &xp, Some(&mut dp)).expect("regular");
                    let mut dm =
                        Derivatives { grad: &mut gm, clamp_tangent_grad: Vector3::zeros(), hessian: None };
                    evaluate(&ctx_h, &xm, Some(&mut dm)).expect("regular");
                    for r in 0..n1 {
                        for kk in 0..3 {
                            let fd = (gp[r][kk] - gm[r][kk]) / (2.0 * eps);
                            let an = h.get(3 * r + kk, 3 * i + k);
                            let scale = 1.0 + an.abs() + fd.abs();
                            assert!((fd - an).abs() < 2e-5 * scale, "H ({r}.{kk}, {i}.{k}): {fd} vs {an}");
                        }
                    }
                }
            }
            // dE/dt at the clamp (the energy depends on t's direction only).
            for k in 0..3 {
                let mut tp = tangent;
                let mut tm = tangent;
                tp[k] += eps;
                tm[k] -= eps;
                let e = |t: Vector3<f64>| {
                    evaluate(&Context { tangent: t, ..ctx }, &x, None).expect("regular").total()
                };
                let fd = (e(tp) - e(tm)) / (2.0 * eps);
                assert!(
                    (fd - tgrad[k]).abs() < 1e-6 * (1.0 + tgrad[k].abs()),
                    "dE/dt {k}: {fd} vs {}",
                    tgrad[k]
                );
            }
        }
    }
}
