//! Features of the boundary of a union of solids: faces, edges, vertices.
//!
//! The route: every planar polygon of every solid is grouped by oriented
//! plane (normal and offset within tolerance). In each plane the face
//! region is the union of the polygons on it minus the cross-sections of the
//! solids occupying the space just outside the plane (points p with
//! p + eps n inside the solid), computed as 2-D polygon booleans (i_overlay)
//! in the plane's frame. Faces are the connected components of that region
//! (polygons with holes). So seams between touching solids (opposite faces
//! cancel each other, flush coplanar faces merge) and covered faces vanish.
//!
//! Edges are the face boundary segments matched to the other face along the
//! same 3-D line, split where the partner changes. Around an edge line the
//! faces meeting there are ordered by angle; each face is paired with the
//! next face reached by turning from it through free space (the side its
//! normal points to), and the angle turned is the free-space angle: 90
//! degrees in a floor-wall corner, 270 on a box's top edge. Convex iff the
//! free-space angle exceeds 180 degrees. Vertices are edge endpoints where
//! three or more faces meet.

use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::single::SingleFloatOverlay;
use nalgebra::{Point3, Vector3};

use super::solid::{plane_basis, Solid, SolidShape};

/// A 2-D contour in a plane's frame.
pub(crate) type Contour = Vec<[f64; 2]>;

/// A face of the union before naming.
#[derive(Clone, Debug)]
pub(crate) struct RawFace {
    pub normal: Vector3<f64>,
    pub offset: f64,
    pub origin: Point3<f64>,
    pub e1: Vector3<f64>,
    pub e2: Vector3<f64>,
    /// Outer contour (counter-clockwise about the normal) then holes (clockwise).
    pub contours: Vec<Contour>,
    pub area: f64,
    /// Smallest (solid index, local polygon index) contributing to the face.
    pub key: (usize, usize),
}

impl RawFace {
    pub fn lift(&self, q: &[f64; 2]) -> Point3<f64> {
        self.origin + self.e1 * q[0] + self.e2 * q[1]
    }
    pub fn project(&self, p: &Point3<f64>) -> [f64; 2] {
        let w = p - self.origin;
        [w.dot(&self.e1), w.dot(&self.e2)]
    }
}

/// An edge of the union before naming.
#[derive(Clone, Debug)]
pub(crate) struct RawEdge {
    /// The two faces (indices into the face list), smaller first.
    pub faces: [usize; 2],
    pub a: Point3<f64>,
    pub b: Point3<f64>,
    pub free_angle_deg: f64,
}

/// A vertex of the union before naming.
#[derive(Clone, Debug)]
pub(crate) struct RawVertex {
    pub position: Point3<f64>,
    pub faces: Vec<usize>,
    pub edges: Vec<usize>,
}

/// The boundary features of a union of solids.
pub(crate) struct RawFeatures {
    pub faces: Vec<RawFace>,
    pub edges: Vec<RawEdge>,
    pub vertices: Vec<RawVertex>,
    /// For each edge, the vertex at `a` and at `b`.
    pub edge_vertices: Vec<[Option<usize>; 2]>,
}

struct PlaneGroup {
    n: Vector3<f64>,
    d: f64,
    members: Vec<(usize, usize)>,
}

pub(crate) fn signed_area(c: &[[f64; 2]]) -> f64 {
    let n = c.len();
    (0..n)
        .map(|i| {
            let (p, q) = (c[i], c[(i + 1) % n]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<f64>()
        / 2.0
}

fn perimeter(c: &[[f64; 2]]) -> f64 {
    let n = c.len();
    (0..n).map(|i| dist2(c[i], c[(i + 1) % n])).sum()
}

fn dist2(p: [f64; 2], q: [f64; 2]) -> f64 {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
}

/// Removes repeated and collinear points (within `tol`, m) of a closed contour.
fn simplify(c: &[[f64; 2]], tol: f64) -> Contour {
    let mut pts: Contour = c.to_vec();
    loop {
        let n = pts.len();
        if n < 3 {
            return pts;
        }
        let mut removed = false;
        for i in 0..n {
            let prev = pts[(i + n - 1) % n];
            let cur = pts[i];
            let next = pts[(i + 1) % n];
            let chord = dist2(prev, next);
            let off = if chord <= tol {
                dist2(prev, cur)
            } else {
                ((next[0] - prev[0]) * (cur[1] - prev[1]) - (next[1] - prev[1]) * (cur[0] - prev[0])).abs()
                    / chord
            };
            if dist2(prev, cur) <= tol || off <= tol {
                pts.remove(i);
                removed = true;
                break;
            }
        }
        if !removed {
            return pts;
        }
    }
}

/// Makes nearly coincident input of a 2-D boolean exactly coincident: points
/// within `tol` (m) of each other become one point (the first seen), and a
/// point within `tol` of another contour's edge splits that edge there. In
/// a rotated frame the shared sides of touching solids agree only to
/// rounding, and a T-junction (a corner on the middle of a neighbour's
/// side) is off the side by as much; the boolean, which works on a fine
/// integer grid, would then leave a sliver between the two and keep them
/// apart instead of merging them.
fn conform(contours: &mut [Contour], tol: f64) {
    let mut reps: Vec<[f64; 2]> = Vec::new();
    for c in contours.iter_mut() {
        for p in c.iter_mut() {
            match reps.iter().find(|r| dist2(**r, *p) <= tol) {
                Some(r) => *p = *r,
                None => reps.push(*p),
            }
        }
    }
    for c in contours.iter_mut() {
        let n = c.len();
        let mut out: Contour = Vec::with_capacity(n);
        for k in 0..n {
            let (a, b) = (c[k], c[(k + 1) % n]);
            out.push(a);
            let d = [b[0] - a[0], b[1] - a[1]];
            let l2 = d[0] * d[0] + d[1] * d[1];
            if l2 <= tol * tol {
                continue;
            }
            let mut on: Vec<(f64, [f64; 2])> = reps
                .iter()
                .filter(|r| **r != a && **r != b)
                .filter_map(|r| {
                    let t = ((r[0] - a[0]) * d[0] + (r[1] - a[1]) * d[1]) / l2;
                    let off = (d[0] * (r[1] - a[1]) - d[1] * (r[0] - a[0])).abs() / l2.sqrt();
                    (t > 0.0 && t < 1.0 && off <= tol).then_some((t, *r))
                })
                .collect();
            on.sort_by(|x, y| x.0.total_cmp(&y.0));
            out.extend(on.into_iter().map(|x| x.1));
        }
        out.dedup();
        while out.len() > 1 && out.first() == out.last() {
            out.pop();
        }
        *c = out;
    }
}

/// Convex hull of 2-D points, counter-clockwise (monotone chain).
fn hull2(mut p: Vec<[f64; 2]>) -> Contour {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross =
        |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut h: Contour = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

struct Frame {
    o: Point3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
}

impl Frame {
    fn project(&self, p: &Point3<f64>) -> [f64; 2] {
        let w = p - self.o;
        [w.dot(&self.e1), w.dot(&self.e2)]
    }
}

/// The cross-section, seen from just outside the plane (n, d), of one
/// solid: contours in the plane's frame (outer counter-clockwise).
fn section(solid: &Solid, n: &Vector3<f64>, d: f64, frame: &Frame, tol: f64) -> Vec<Contour> {
    let dist: Vec<f64> = solid.vertices.iter().map(|p| n.dot(&p.coords) - d).collect();
    let max = dist.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let min = dist.iter().cloned().fold(f64::INFINITY, f64::min);
    if max <= tol || min > tol {
        return Vec::new();
    }
    match solid.shape {
        SolidShape::Box { .. } | SolidShape::Convex => {
            // Exact section at the plane: the solid reaches outside, so its
            // limit section from that side is its intersection with the plane.
            let mut pts = Vec::new();
            for (i, p) in solid.vertices.iter().enumerate() {
                if dist[i].abs() <= tol {
                    pts.push(frame.project(p));
                }
            }
            for poly in &solid.polygons {
                let m = poly.vertices.len();
                for k in 0..m {
                    let (i, j) = (poly.vertices[k], poly.vertices[(k + 1) % m]);
                    if (dist[i] < -tol && dist[j] > tol) || (dist[i] > tol && dist[j] < -tol) {
                        let s = dist[i] / (dist[i] - dist[j]);
                        let p = solid.vertices[i] + (solid.vertices[j] - solid.vertices[i]) * s;
                        pts.push(frame.project(&p));
                    }
                }
            }
            let h = hull2(pts);
            if h.len() >= 3 && signed_area(&h) > tol * perimeter(&h) {
                vec![h]
            } else {
                Vec::new()
            }
        }
        SolidShape::Mesh => mesh_section(solid, &dist, frame, tol),
    }
}

/// Slices a closed mesh a little outside the plane (offset `100 tol`): the
/// slice of a triangle's crossing edges, chained into closed loops. The
/// offset stands in for the one-sided limit; a mesh face meeting the plane
/// at a shallow angle a shifts the section by at most 100 tol / tan(a).
fn mesh_section(solid: &Solid, dist: &[f64], frame: &Frame, tol: f64) -> Vec<Contour> {
    use std::collections::HashMap;
    let eps = 100.0 * tol;
    let above = |i: usize| dist[i] - eps >= 0.0;
    let cut = |i: usize, j: usize| -> [f64; 2] {
        let (a, b) = if i < j { (i, j) } else { (j, i) };
        let (da, db) = (dist[a] - eps, dist[b] - eps);
        let s = da / (da - db);
        frame.project(&(solid.vertices[a] + (solid.vertices[b] - solid.vertices[a]) * s))
    };
    // Each crossing triangle gives a directed segment from one cut edge to
    // another, interior on its left: following the outgoing edge keys
    // chains them into loops.
    let mut next: HashMap<(usize, usize), (usize, usize)> = HashMap::new();
    for poly in &solid.polygons {
        let t = &poly.vertices;
        let mut entry = None;
        let mut exit = None;
        for k in 0..3 {
            let (i, j) = (t[k], t[(k + 1) % 3]);
            let key = (i.min(j), i.max(j));
            if above(i) && !above(j) {
                exit = Some(key);
            } else if !above(i) && above(j) {
                entry = Some(key);
            }
        }
        if let (Some(a), Some(b)) = (entry, exit) {
            // Walking the triangle counter-clockwise from outside, the edge
            // going up is the entry; the section runs from the exit to the
            // entry with the solid on its left seen from +n.
            next.insert(b, a);
        }
    }
    let mut loops = Vec::new();
    let mut used: std::collections::HashSet<(usize, usize)> = std::collections::HashSet::new();
    let mut keys: Vec<(usize, usize)> = next.keys().cloned().collect();
    keys.sort();
    for start in keys {
        if used.contains(&start) {
            continue;
        }
        let mut c = Vec::new();
        let mut k = start;
        loop {
            if !used.insert(k) {
                break;
            }
            c.push(cut(k.0, k.1));
            match next.get(&k) {
                Some(&nk) => k = nk,
                None => break,
            }
        }
        if c.len() >= 3 {
            loops.push(c);
        }
    }
    loops
}

/// Extracts faces, edges and vertices of the union of `solids`; `tol` is
/// the length tolerance, m.
pub(crate) fn extract(solids: &[Solid], tol: f64) -> Result<RawFeatures, String> {
    // Group polygons by oriented plane.
    let mut groups: Vec<PlaneGroup> = Vec::new();
    for (si, s) in solids.iter().enumerate() {
        for (pi, poly) in s.polygons.iter().enumerate() {
            let n = poly.normal;
            let d = poly.vertices.iter().map(|&v| n.dot(&s.vertices[v].coords)).sum::<f64>()
                / poly.vertices.len() as f64;
            match groups.iter_mut().find(|g| g.n.dot(&n) > 1.0 - 1e-9 && (g.d - d).abs() <= tol) {
                Some(g) => g.members.push((si, pi)),
                None => groups.push(PlaneGroup { n, d, members: vec![(si, pi)] }),
            }
        }
    }
    let mut faces = Vec::new();
    for g in &groups {
        faces.extend(plane_faces(solids, g, tol));
    }
    let (edges, edge_vertices, vertices) = edges_and_vertices(&faces, tol)?;
    Ok(RawFeatures { faces, edges, vertices, edge_vertices })
}

fn plane_faces(solids: &[Solid], g: &PlaneGroup, tol: f64) -> Vec<RawFace> {
    let (e1, e2) = plane_basis(&g.n);
    let frame = Frame { o: Point3::from(g.n * g.d), e1, e2 };
    let mut members: Vec<((usize, usize), Contour)> = g
        .members
        .iter()
        .map(|&(si, pi)| {
            let s = &solids[si];
            let mut c: Contour =
                s.polygons[pi].vertices.iter().map(|&v| frame.project(&s.vertices[v])).collect();
            if signed_area(&c) < 0.0 {
                c.reverse();
            }
            ((si, pi), c)
        })
        .collect();
    members.sort_by_key(|m| m.0);
    let mut all: Vec<Contour> = members.iter().map(|m| m.1.clone()).collect();
    let n_subject = all.len();
    for s in solids {
        all.extend(section(s, &g.n, g.d, &frame, tol));
    }
    conform(&mut all, tol);
    let clip = all.split_off(n_subject);
    let subject = all;
    let shapes = subject.overlay(&clip, OverlayRule::Difference, FillRule::NonZero);
    let mut out = Vec::new();
    for shape in shapes {
        let mut contours: Vec<Contour> = Vec::new();
        for (k, c) in shape.iter().enumerate() {
            let mut c = simplify(c, tol);
            if c.len() < 3 || signed_area(&c).abs() <= 4.0 * tol * perimeter(&c) {
                if k == 0 {
                    break;
                }
                continue;
            }
            let want_ccw = k == 0;
            if (signed_area(&c) > 0.0) != want_ccw {
                c.reverse();
            }
            contours.push(c);
        }
        if contours.is_empty() {
            continue;
        }
        let area: f64 = contours.iter().map(|c| signed_area(c)).sum();
        if area <= 0.0 {
            continue;
        }
        // The smallest contributing source polygon names the face's order.
        let key = members
            .iter()
            .find(|(_, c)| {
                let inter = c.overlay(&contours, OverlayRule::Intersect, FillRule::NonZero);
                inter.iter().flatten().map(|c| signed_area(c)).sum::<f64>() > tol * perimeter(c)
            })
            .map(|m| m.0)
            .unwrap_or(members[0].0);
        out.push(RawFace { normal: g.n, offset: g.d, origin: frame.o, e1, e2, contours, area, key });
    }
    out
}

struct Seg {
    face: usize,
    t0: f64,
    t1: f64,
    /// Direction in the face, perpendicular to the line, pointing into the face.
    inward: Vector3<f64>,
}

struct Line {
    o: Point3<f64>,
    u: Vector3<f64>,
    segs: Vec<Seg>,
}

#[allow(clippy::type_complexity)]
fn edges_and_vertices(
    faces: &[RawFace],
    tol: f64,
) -> Result<(Vec<RawEdge>, Vec<[Option<usize>; 2]>, Vec<RawVertex>), String> {
    let ltol = 10.0 * tol;
    let mut lines: Vec<Line> = Vec::new();
    for (fi, f) in faces.iter().enumerate() {
        for c in &f.contours {
            let m = c.len();
            for k in 0..m {
                let (a, b) = (f.lift(&c[k]), f.lift(&c[(k + 1) % m]));
                let len = (b - a).norm();
                let dir = (b - a) / len;
                // Contours run with the face on their left seen from +n.
                let inward = f.normal.cross(&dir);
                let on = |l: &Line, p: &Point3<f64>| {
                    let w = p - l.o;
                    (w - l.u * w.dot(&l.u)).norm() <= ltol
                };
                let li = match lines
                    .iter()
                    .position(|l| l.u.dot(&dir).abs() > 1.0 - 1e-9 && on(l, &a) && on(l, &b))
                {
                    Some(i) => i,
                    None => {
                        lines.push(Line { o: a, u: dir, segs: Vec::new() });
                        lines.len() - 1
                    }
                };
                let l = &mut lines[li];
                let (ta, tb) = ((a - l.o).dot(&l.u), (b - l.o).dot(&l.u));
                l.segs.push(Seg { face: fi, t0: ta.min(tb), t1: ta.max(tb), inward });
            }
        }
    }
    let mut edges: Vec<RawEdge> = Vec::new();
    for l in &lines {
        let mut ts: Vec<f64> = l.segs.iter().flat_map(|s| [s.t0, s.t1]).collect();
        ts.sort_by(f64::total_cmp);
        let mut breaks: Vec<f64> = Vec::new();
        for t in ts {
            if breaks.last().is_none_or(|&b| t - b > ltol) {
                breaks.push(t);
            }
        }
        // (faces, free angle, t0, t1) pieces, merged when contiguous.
        let mut pieces: Vec<([usize; 2], f64, f64, f64)> = Vec::new();
        for w in breaks.windows(2) {
            let (ta, tb) = (w[0], w[1]);
            let cover: Vec<&Seg> = l.segs.iter().filter(|s| s.t0 <= ta + ltol && s.t1 >= tb - ltol).collect();
            if cover.is_empty() {
                continue;
            }
            let mid = l.o + l.u * ((ta + tb) / 2.0);
            if cover.len() == 1 {
                return Err(format!(
                    "face boundary near ({:.6}, {:.6}, {:.6}) has no partner face (solids not closed?)",
                    mid.x, mid.y, mid.z
                ));
            }
            for (a, b, angle) in pair_around(&l.u, faces, &cover) {
                let pair = if a < b { [a, b] } else { [b, a] };
                match pieces.last_mut() {
                    Some(p) if p.0 == pair && (p.3 - ta).abs() <= ltol => p.3 = tb,
                    _ => {
                        if let Some(p) =
                            pieces.iter_mut().rev().find(|p| p.0 == pair && (p.3 - ta).abs() <= ltol)
                        {
                            p.3 = tb;
                        } else {
                            pieces.push((pair, angle, ta, tb));
                        }
                    }
                }
            }
        }
        for (faces, angle, t0, t1) in pieces {
            edges.push(RawEdge { faces, a: l.o + l.u * t0, b: l.o + l.u * t1, free_angle_deg: angle });
        }
    }
    // Vertices: edge endpoints where three or more faces meet.
    let mut clusters: Vec<(Point3<f64>, Vec<(usize, usize)>)> = Vec::new();
    for (ei, e) in edges.iter().enumerate() {
        for (end, p) in [e.a, e.b].into_iter().enumerate() {
            match clusters.iter_mut().find(|c| (c.0 - p).norm() <= ltol) {
                Some(c) => c.1.push((ei, end)),
                None => clusters.push((p, vec![(ei, end)])),
            }
        }
    }
    let mut vertices = Vec::new();
    let mut edge_vertices = vec![[None, None]; edges.len()];
    for (p, ends) in clusters {
        let mut fs: Vec<usize> = ends.iter().flat_map(|&(e, _)| edges[e].faces).collect();
        fs.sort();
        fs.dedup();
        if fs.len() < 3 {
            continue;
        }
        let vi = vertices.len();
        let mut es: Vec<usize> = ends.iter().map(|&(e, _)| e).collect();
        es.sort();
        es.dedup();
        for &(e, end) in &ends {
            edge_vertices[e][end] = Some(vi);
        }
        vertices.push(RawVertex { position: p, faces: fs, edges: es });
    }
    Ok((edges, edge_vertices, vertices))
}

/// Pairs the faces meeting along a line (direction `u`): each face with the
/// next one reached turning through free space; returns (face, partner,
/// free-space angle in degrees) once per pair.
fn pair_around(u: &Vector3<f64>, faces: &[RawFace], cover: &[&Seg]) -> Vec<(usize, usize, f64)> {
    let e1 = cover[0].inward;
    let e2 = u.cross(&e1);
    let phi = |s: &Seg| s.inward.dot(&e2).atan2(s.inward.dot(&e1));
    let tau = std::f64::consts::TAU;
    let mut out = Vec::new();
    let mut done = vec![false; cover.len()];
    for (i, a) in cover.iter().enumerate() {
        if done[i] {
            continue;
        }
        let sense = faces[a.face].normal.dot(&u.cross(&a.inward)).signum();
        let best = cover
            .iter()
            .enumerate()
            .filter(|(j, b)| *j != i && b.face != a.face)
            .map(|(j, b)| (j, (sense * (phi(b) - phi(a))).rem_euclid(tau)))
            .filter(|(_, d)| *d > 1e-9)
            .min_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((j, delta)) = best {
            if !done[j] {
                done[i] = true;
                done[j] = true;
                out.push((a.face, cover[j].face, delta.to_degrees()));
            }
        }
    }
    out
}
