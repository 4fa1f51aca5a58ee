//! The Archimedean spiral of blind hole search (DESIGN §10.5): the path a
//! robot integrator runs today when a hole's position is uncertain, the
//! end pressed on the face, until it drops in.
//!
//! The spiral `r = pitch * theta / (2 pi)` has its arms `pitch` apart, so
//! every point of the disc it covers is within `pitch / 2` of the path.
//! The end drops into a hole once its centre is over the hole's opening
//! shrunk by the end's radius: a rectangle whose smaller side is the
//! clearance `c = min(size) - 2 radius`, which holds a disc of radius
//! `c / 2`. A pitch at most `c` therefore passes over the capture region
//! wherever it is in the disc; [`pitch_for`] takes `c / 2`, half of that,
//! as margin for the pressed end dragging behind the gripper on a
//! smaller, smoothed path. Path length to radius `R`: about
//! `pi R^2 / pitch` (NAVIGATION-NOTES).

use std::f64::consts::TAU;

/// The spiral's pitch for a rectangular hole of `size` (m) and a cable of
/// `radius` (m): half the clearance (see the module docs); None when the
/// cable does not fit.
pub fn pitch_for(size: [f64; 2], radius: f64) -> Option<f64> {
    let clearance = size[0].min(size[1]) - 2.0 * radius;
    (clearance > 0.0).then_some(clearance / 2.0)
}

/// Way points of the Archimedean spiral of `pitch` (m) about the origin,
/// out to radius `max_radius` (m), about `step` (m) of arc apart, starting
/// at the centre: plane coordinates.
pub fn spiral_points(pitch: f64, max_radius: f64, step: f64) -> Vec<[f64; 2]> {
    let mut out = vec![[0.0, 0.0]];
    if !(pitch > 0.0 && max_radius > 0.0 && step > 0.0) {
        return out;
    }
    let b = pitch / TAU;
    let mut theta: f64 = 0.0;
    loop {
        // ds = sqrt(r^2 + b^2) dtheta
        let r = b * theta;
        theta += step / (r * r + b * b).sqrt();
        let r = b * theta;
        if r > max_radius {
            break;
        }
        out.push([r * theta.cos(), r * theta.sin()]);
    }
    out
}

/// The spiral's path length to radius `r` (m) at `pitch` (m), exact:
/// `b/2 (theta sqrt(1 + theta^2) + asinh theta)` with `b = pitch / 2 pi`.
pub fn spiral_length(pitch: f64, r: f64) -> f64 {
    let b = pitch / TAU;
    let t = r / b;
    b / 2.0 * (t * (1.0 + t * t).sqrt() + t.asinh())
}

/// The distance from `p` to the polyline `path` (m).
pub fn distance_to_path(path: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let seg = |a: [f64; 2], b: [f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
        ((a[0] + t * dx - p[0]).powi(2) + (a[1] + t * dy - p[1]).powi(2)).sqrt()
    };
    path.windows(2).map(|w| seg(w[0], w[1])).fold(f64::INFINITY, f64::min)
}
