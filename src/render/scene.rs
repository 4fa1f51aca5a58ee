//! The scene drawing: the scene from an oblique viewpoint (front-left,
//! above) and orthographically from above and from the front, so that the
//! feature names can be checked against the paper.
//!
//! Faces are filled in painter's order and shaded by their normal; visible
//! edges are solid lines, hidden ones dashed. Faces, edges and vertices are
//! labelled where they are visible and there is room; a name that no view
//! could label (hidden, edge-on, or crowded) goes into a legend below the
//! views, with its position.
//!
//! Visibility is decided by casting a ray from a point toward the viewer
//! against every face region (exact for the union's planar faces). The
//! painter's order comes from the same rays, sampled on each face: face A
//! is drawn before face B when some point of A is hidden behind B. Faces
//! whose projections overlap in no sample keep their mean-depth order, and
//! a cycle (impossible for a union of solids seen in parallel projection,
//! but cheap to guard) is broken by mean depth.

use std::fmt::Write;

use nalgebra::{Point3, Vector3};

use super::{esc, open_svg, overlaps, CHAR_W, LABEL_H};
use crate::scene::{FeatureRef, Scene};

/// Page width, px.
const PAGE_W: f64 = 1000.0;
/// Left and right page margin, px.
const MARGIN: f64 = 30.0;
/// Space kept around a view's drawing for labels, px.
const PAD: f64 = 34.0;
/// Largest drawing height of a view, px.
const MAX_VIEW_H: f64 = 560.0;
/// Height of a hole's detail view, px.
const DETAIL_H: f64 = 330.0;
/// Samples across a face's longer side, for painter's order and labels.
const FACE_SAMPLES: f64 = 40.0;

/// A parallel projection: screen axes and the unit direction to the viewer.
struct View {
    id: &'static str,
    title: &'static str,
    right: Vector3<f64>,
    up: Vector3<f64>,
    toward: Vector3<f64>,
}

impl View {
    /// Looking back along `toward` (from the viewer's side), `up_hint`
    /// pointing up on the screen as far as it can.
    fn new(id: &'static str, title: &'static str, toward: Vector3<f64>, up_hint: Vector3<f64>) -> View {
        let toward = toward.normalize();
        let right = up_hint.cross(&toward).normalize();
        let up = toward.cross(&right);
        View { id, title, right, up, toward }
    }

    fn uv(&self, p: &Point3<f64>) -> [f64; 2] {
        [p.coords.dot(&self.right), p.coords.dot(&self.up)]
    }

    fn faces_viewer(&self, n: &Vector3<f64>) -> bool {
        n.dot(&self.toward) > 1e-6
    }
}

/// Where and how large a view is drawn on the page.
struct Panel {
    id: String,
    title: String,
    /// The part of the view shown, in view coordinates (u, v), m:
    /// [lo_u, lo_v, hi_u, hi_v].
    window: [f64; 4],
    /// px per m.
    scale: f64,
    /// Screen rectangle of the window, px: [x0, y0, x1, y1].
    rect: [f64; 4],
    /// The rectangle labels must stay in, px.
    frame: [f64; 4],
    /// Whether the drawing is clipped to `rect` (a detail of a larger view).
    detail: bool,
}

impl Panel {
    /// Fits `window` into a `width` px wide area whose top is at `top`,
    /// at most `max_h` px tall, centred, with `pad` px around it for labels
    /// (a detail keeps its labels on the drawing instead).
    fn fit(id: String, title: String, window: [f64; 4], area: [f64; 3], max_h: f64, detail: bool) -> Panel {
        let [left, top, width] = area;
        let pad = if detail { 0.0 } else { PAD };
        let (ww, wh) = ((window[2] - window[0]).max(1e-9), (window[3] - window[1]).max(1e-9));
        let scale = ((width - 2.0 * pad) / ww).min((max_h - 2.0 * pad) / wh);
        let (w, h) = (ww * scale, wh * scale);
        let x0 = left + (width - w) / 2.0;
        let rect = [x0, top + pad, x0 + w, top + pad + h];
        let frame = if detail { rect } else { [MARGIN, top, PAGE_W - MARGIN, top + h + 2.0 * pad] };
        Panel { id, title, window, scale, rect, frame, detail }
    }

    fn screen(&self, view: &View, p: &Point3<f64>) -> [f64; 2] {
        let [u, v] = view.uv(p);
        [self.rect[0] + (u - self.window[0]) * self.scale, self.rect[1] + (self.window[3] - v) * self.scale]
    }

    /// The drawn window's screen rectangle: a detail's a few px inside its
    /// clip (so that nothing is labelled at the cut), a whole view's a
    /// little outside (its outline lies on the rectangle).
    fn shown(&self) -> [f64; 4] {
        let m = if self.detail { -2.0 } else { 1.0 };
        [self.rect[0] - m, self.rect[1] - m, self.rect[2] + m, self.rect[3] + m]
    }

    /// Whether a screen point lies in the drawn window.
    fn shows(&self, s: [f64; 2]) -> bool {
        let r = self.shown();
        s[0] >= r[0] && s[0] <= r[2] && s[1] >= r[1] && s[1] <= r[3]
    }

    /// The parameter range of segment [a, b] (screen points) inside the
    /// drawn window, if any (Liang-Barsky clipping).
    fn clip(&self, a: [f64; 2], b: [f64; 2]) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let d = [b[0] - a[0], b[1] - a[1]];
        let r = self.shown();
        for k in 0..2 {
            let (lo, hi) = (r[k], r[k + 2]);
            if d[k].abs() < 1e-12 {
                if a[k] < lo || a[k] > hi {
                    return None;
                }
                continue;
            }
            let (mut ta, mut tb) = ((lo - a[k]) / d[k], (hi - a[k]) / d[k]);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
        }
        (t0 < t1).then_some((t0, t1))
    }
}

/// Sample points inside each face with their distance to the face's
/// boundary, m; computed once for all views.
struct FaceSamples {
    points: Vec<Vec<(Point3<f64>, f64)>>,
}

fn segments(loops: &[Vec<Point3<f64>>]) -> impl Iterator<Item = [Point3<f64>; 2]> + '_ {
    loops.iter().flat_map(|l| (0..l.len()).map(move |k| [l[k], l[(k + 1) % l.len()]]))
}

fn segment_distance(s: &[Point3<f64>; 2], p: &Point3<f64>) -> f64 {
    let d = s[1] - s[0];
    let l2 = d.norm_squared();
    let t = if l2 > 0.0 { ((p - s[0]).dot(&d) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (p - (s[0] + d * t)).norm()
}

impl FaceSamples {
    fn new(scene: &Scene) -> FaceSamples {
        let tol = scene.tolerance();
        let points = (0..scene.faces().len())
            .map(|f| {
                let face = &scene.faces()[f];
                let o = &face.outline[0];
                let e1 = (o[1] - o[0]).normalize();
                let e2 = face.normal.cross(&e1);
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for p in o {
                    let q = [(p - o[0]).dot(&e1), (p - o[0]).dot(&e2)];
                    for k in 0..2 {
                        lo[k] = lo[k].min(q[k]);
                        hi[k] = hi[k].max(q[k]);
                    }
                }
                let h = (hi[0] - lo[0]).max(hi[1] - lo[1]) / FACE_SAMPLES;
                let (ni, nj) = (((hi[0] - lo[0]) / h).ceil() as usize, ((hi[1] - lo[1]) / h).ceil() as usize);
                let mut out = Vec::new();
                for i in 0..ni.max(1) {
                    for j in 0..nj.max(1) {
                        let u = (lo[0] + (i as f64 + 0.5) * h).min(hi[0]);
                        let v = (lo[1] + (j as f64 + 0.5) * h).min(hi[1]);
                        let p = o[0] + e1 * u + e2 * v;
                        if scene.distance_to_feature(FeatureRef::Face(f), &p) <= tol {
                            let c = segments(&face.outline)
                                .map(|s| segment_distance(&s, &p))
                                .fold(f64::INFINITY, f64::min);
                            out.push((p, c));
                        }
                    }
                }
                out
            })
            .collect();
        FaceSamples { points }
    }
}

/// Geometry queries of one view.
struct Sight<'a> {
    scene: &'a Scene,
    view: &'a View,
    /// How far in front of a point a face must be to hide it, m.
    eps: f64,
}

impl Sight<'_> {
    /// How far toward the viewer from `p` the view ray meets face `f`, m,
    /// if it meets the face region at all.
    fn depth_to(&self, f: usize, p: &Point3<f64>) -> Option<f64> {
        let face = &self.scene.faces()[f];
        let nv = face.normal.dot(&self.view.toward);
        if nv <= 1e-9 {
            return None;
        }
        let d = face.normal.dot(&face.outline[0][0].coords);
        let s = (d - face.normal.dot(&p.coords)) / nv;
        let q = p + self.view.toward * s;
        (self.scene.distance_to_feature(FeatureRef::Face(f), &q) <= self.scene.tolerance()).then_some(s)
    }

    /// The faces that hide `p`.
    fn hiders<'b>(&'b self, p: &'b Point3<f64>) -> impl Iterator<Item = usize> + 'b {
        (0..self.scene.faces().len()).filter(move |&f| self.depth_to(f, p).is_some_and(|s| s > self.eps))
    }

    fn visible(&self, p: &Point3<f64>) -> bool {
        self.hiders(p).next().is_none()
    }

    /// Faces turned toward the viewer, in painter's order (farthest first).
    fn painter_order(&self, samples: &FaceSamples) -> Vec<usize> {
        let faces = self.scene.faces();
        let front: Vec<usize> =
            (0..faces.len()).filter(|&f| self.view.faces_viewer(&faces[f].normal)).collect();
        let depth: Vec<f64> = faces
            .iter()
            .map(|f| {
                let o = &f.outline[0];
                o.iter().map(|p| p.coords.dot(&self.view.toward)).sum::<f64>() / o.len() as f64
            })
            .collect();
        // before[b] lists the faces that must be drawn before b.
        let mut before: Vec<Vec<usize>> = vec![Vec::new(); faces.len()];
        for &a in &front {
            for (p, _) in &samples.points[a] {
                for b in self.hiders(p) {
                    if b != a && !before[b].contains(&a) {
                        before[b].push(a);
                    }
                }
            }
        }
        let mut done = vec![false; faces.len()];
        let mut order = Vec::with_capacity(front.len());
        while order.len() < front.len() {
            let remaining = front.iter().copied().filter(|&f| !done[f]);
            let ready: Vec<usize> =
                remaining.clone().filter(|&f| before[f].iter().all(|&a| done[a])).collect();
            let pool: Vec<usize> = if ready.is_empty() { remaining.collect() } else { ready };
            let next = pool.into_iter().min_by(|&a, &b| depth[a].total_cmp(&depth[b]));
            let Some(f) = next else { break };
            done[f] = true;
            order.push(f);
        }
        order
    }
}

/// Fill colour of a face with unit normal `n`: hue from the normal's
/// direction, lightness from a light above the front-left.
fn shade(n: &Vector3<f64>) -> String {
    let light = Vector3::new(-0.4, -0.6, 0.7).normalize();
    let l = 0.5 + 0.45 * n.dot(&light).max(0.0);
    let c = |k: f64| ((0.55 + 0.3 * k) * l * 255.0).clamp(0.0, 255.0) as u8;
    format!("rgb({},{},{})", c(n.x), c(n.y), c(n.z))
}

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Face,
    Edge,
    Vertex,
}

impl Kind {
    fn class(self) -> &'static str {
        match self {
            Kind::Face => "flabel",
            Kind::Edge => "elabel",
            Kind::Vertex => "vlabel",
        }
    }
}

/// A label to place: the feature, its name, the screen point it names.
struct Request {
    kind: Kind,
    index: usize,
    text: String,
    anchor: [f64; 2],
}

/// Greedy label placement in one view: each label goes at the first spot,
/// on rings of growing radius around its anchor, that stays in the view's
/// frame and covers no earlier label and no vertex dot; a label moved off
/// its anchor gets a leader line. A label with no such spot is left out.
struct Labeller {
    frame: [f64; 4],
    taken: Vec<[f64; 4]>,
    dots: Vec<[f64; 4]>,
    out: String,
}

impl Labeller {
    fn place(&mut self, r: &Request) -> bool {
        let w = CHAR_W * r.text.chars().count() as f64 + 4.0;
        let h = LABEL_H;
        // Faces and edges may sit on their anchor; a vertex label starts
        // beside its dot.
        let rings: &[f64] = match r.kind {
            Kind::Vertex => &[3.0, 12.0, 22.0, 34.0, 48.0, 64.0, 84.0],
            _ => &[0.0, 8.0, 16.0, 26.0, 38.0, 52.0, 68.0, 88.0],
        };
        let own_dot = [r.anchor[0] - 3.0, r.anchor[1] - 3.0, r.anchor[0] + 3.0, r.anchor[1] + 3.0];
        for &ring in rings {
            let n_dirs = if ring == 0.0 { 1 } else { 16 };
            for k in 0..n_dirs {
                let a = std::f64::consts::TAU * k as f64 / 16.0;
                let (dx, dy) = if ring == 0.0 { (0.0, 0.0) } else { (a.cos(), -a.sin()) };
                // Push the box centre out so that its near side is `ring` away.
                let reach = ring + dx.abs() * w / 2.0 + dy.abs() * h / 2.0;
                let c =
                    if ring == 0.0 { r.anchor } else { [r.anchor[0] + dx * reach, r.anchor[1] + dy * reach] };
                let b = [c[0] - w / 2.0, c[1] - h / 2.0, c[0] + w / 2.0, c[1] + h / 2.0];
                let inside = b[0] >= self.frame[0]
                    && b[1] >= self.frame[1]
                    && b[2] <= self.frame[2]
                    && b[3] <= self.frame[3];
                if !inside
                    || self.taken.iter().any(|o| overlaps(&b, o))
                    || self.dots.iter().any(|o| *o != own_dot && overlaps(&b, o))
                {
                    continue;
                }
                if ring >= 10.0 {
                    // Leader to the nearest point of the box.
                    let e = [r.anchor[0].clamp(b[0], b[2]), r.anchor[1].clamp(b[1], b[3])];
                    let _ = writeln!(
                        self.out,
                        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" class="leader"/>"#,
                        r.anchor[0], r.anchor[1], e[0], e[1]
                    );
                }
                let _ = writeln!(
                    self.out,
                    r#"<rect x="{:.1}" y="{:.1}" width="{w:.1}" height="{h:.1}" class="lbg"/><text x="{:.1}" y="{:.1}" class="{}">{}</text>"#,
                    b[0],
                    b[1],
                    c[0],
                    c[1] + 4.0,
                    r.kind.class(),
                    esc(&r.text)
                );
                self.taken.push(b);
                return true;
            }
        }
        false
    }
}

/// Draws one view into `out`; marks in `labelled` the features it labels.
fn draw_view(
    scene: &Scene,
    samples: &FaceSamples,
    view: &View,
    panel: &Panel,
    out: &mut String,
    labelled: &mut [Vec<bool>; 3],
) {
    let sight = Sight { scene, view, eps: 1e3 * scene.tolerance() };
    let faces = scene.faces();
    let order = sight.painter_order(samples);
    let id = &panel.id;
    let _ = writeln!(out, r#"<g id="view-{id}" class="view">"#);
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}" class="{}">{}</text>"#,
        if panel.detail { panel.rect[0] } else { MARGIN },
        panel.frame[1] - 6.0,
        if panel.detail { "subtitle" } else { "title" },
        esc(&panel.title)
    );
    let [x0, y0, x1, y1] = panel.rect;
    if panel.detail {
        let _ = writeln!(
            out,
            r#"<clipPath id="clip-{id}"><rect x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}"/></clipPath><g clip-path="url(#clip-{id})">"#,
            x1 - x0,
            y1 - y0
        );
    } else {
        let _ = writeln!(out, "<g>");
    }
    for &f in &order {
        let mut d = String::new();
        for l in &faces[f].outline {
            for (k, p) in l.iter().enumerate() {
                let s = panel.screen(view, p);
                let _ = write!(d, "{}{:.2},{:.2} ", if k == 0 { "M" } else { "L" }, s[0], s[1]);
            }
            d.push_str("Z ");
        }
        let c = shade(&faces[f].normal);
        // A stroke of the fill colour closes anti-aliasing seams between faces.
        let _ = writeln!(out, r#"<path d="{}" fill="{c}" stroke="{c}" class="face"/>"#, d.trim_end());
    }

    let mut requests = Vec::new();
    // Edges, clipped to the window: visible runs solid, hidden runs dashed.
    let (mut solid, mut dashed) = (String::new(), String::new());
    for (i, e) in scene.edges().iter().enumerate() {
        let (a, b) = (panel.screen(view, &e.ends[0]), panel.screen(view, &e.ends[1]));
        let Some((t0, t1)) = panel.clip(a, b) else { continue };
        let px = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() * (t1 - t0);
        let n = ((px / 2.0).ceil() as usize).clamp(4, 400);
        let at = |k: f64| e.ends[0] + (e.ends[1] - e.ends[0]) * (t0 + (t1 - t0) * k / n as f64);
        let seen: Vec<bool> = (0..n).map(|k| sight.visible(&at(k as f64 + 0.5))).collect();
        let mut best_run: Option<(usize, usize)> = None;
        let mut k = 0;
        while k < n {
            let mut j = k;
            while j + 1 < n && seen[j + 1] == seen[k] {
                j += 1;
            }
            let (s0, s1) = (panel.screen(view, &at(k as f64)), panel.screen(view, &at((j + 1) as f64)));
            let path = if seen[k] { &mut solid } else { &mut dashed };
            let _ = write!(path, "M{:.2},{:.2} L{:.2},{:.2} ", s0[0], s0[1], s1[0], s1[1]);
            if seen[k] && best_run.is_none_or(|(a, b)| j - k > b - a) {
                best_run = Some((k, j));
            }
            k = j + 1;
        }
        // An edge seen end-on (a few pixels long) is not labelled here.
        if let (Some((k, j)), true) = (best_run, px >= 6.0) {
            let s = panel.screen(view, &at((k + j + 1) as f64 / 2.0));
            if panel.shows(s) {
                requests.push(Request { kind: Kind::Edge, index: i, text: e.name.clone(), anchor: s });
            }
        }
    }
    let _ = writeln!(out, r#"<path d="{}" class="hidden-edge"/>"#, dashed.trim_end());
    let _ = writeln!(out, r#"<path d="{}" class="edge"/>"#, solid.trim_end());

    // Faces: the visible sample in the window farthest from the face's
    // boundary and from the face's hidden samples.
    for &f in &order {
        let pts = &samples.points[f];
        let vis: Vec<bool> = pts.iter().map(|(p, _)| sight.visible(p)).collect();
        let best = pts
            .iter()
            .zip(&vis)
            .filter(|((p, _), v)| **v && panel.shows(panel.screen(view, p)))
            .map(|((p, c), _)| {
                let to_hidden = pts
                    .iter()
                    .zip(&vis)
                    .filter(|(_, v)| !**v)
                    .map(|((q, _), _)| (p - q).norm())
                    .fold(f64::INFINITY, f64::min);
                (c.min(to_hidden), p)
            })
            .max_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((_, p)) = best {
            requests.push(Request {
                kind: Kind::Face,
                index: f,
                text: faces[f].name.clone(),
                anchor: panel.screen(view, p),
            });
        }
    }
    let mut dots = Vec::new();
    for (i, v) in scene.vertices().iter().enumerate() {
        let s = panel.screen(view, &v.position);
        if panel.shows(s) && sight.visible(&v.position) {
            let _ = writeln!(out, r#"<circle cx="{:.1}" cy="{:.1}" r="2.5" class="vdot"/>"#, s[0], s[1]);
            dots.push([s[0] - 3.0, s[1] - 3.0, s[0] + 3.0, s[1] + 3.0]);
            requests.push(Request { kind: Kind::Vertex, index: i, text: v.name.clone(), anchor: s });
        }
    }
    let _ = writeln!(out, "</g>");
    if panel.detail {
        let _ = writeln!(
            out,
            r#"<rect x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}" class="detail-frame"/>"#,
            x1 - x0,
            y1 - y0
        );
    }

    // Short names (the paper's, with one-digit face numbers) get the best
    // spots; then faces before edges before vertices.
    requests.sort_by(|a, b| (a.text.len(), a.kind, &a.text).cmp(&(b.text.len(), b.kind, &b.text)));
    let mut lab = Labeller { frame: panel.frame, taken: Vec::new(), dots, out: String::new() };
    for r in &requests {
        if lab.place(r) {
            labelled[r.kind as usize][r.index] = true;
        }
    }
    let _ = writeln!(out, r#"<g class="labels">"#);
    out.push_str(&lab.out);
    let _ = writeln!(out, "</g>\n</g>");
}

/// Splits `items` into lines at most `width` px wide, joined by `sep`.
fn wrap(items: &[String], sep: &str, width: f64) -> Vec<String> {
    let max_chars = (width / CHAR_W).floor() as usize;
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for it in items {
        let extra =
            if cur.is_empty() { it.chars().count() } else { sep.chars().count() + it.chars().count() };
        if !cur.is_empty() && cur.chars().count() + extra > max_chars {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push_str(sep);
        }
        cur.push_str(it);
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// A view looking into a hole: along the bore axis, tilted by about 35
/// degrees so that its floor or walls show. Of eight tilt directions (the
/// first ones from above and from the oblique view's side) the one that
/// sees most of the opening and of the bore's walls and end is taken.
fn hole_view(scene: &Scene, hole: &crate::scene::Hole) -> View {
    let a = hole.axis.into_inner();
    let wd = hole.width_direction.into_inner();
    let v = a.cross(&wd);
    // Tilt toward "up": z where the bore is not vertical, else the front (-y).
    let up = if a.z.abs() < 0.9 { Vector3::z() } else { -Vector3::y() };
    let u1 = (up - a * up.dot(&a)).normalize();
    // Lean sideways first toward the oblique view's side.
    let u2 = a.cross(&u1);
    let u2 = if u2.dot(&Vector3::new(-1.0, -1.5, 1.0)) < 0.0 { -u2 } else { u2 };
    let at = |s: f64, t: f64, k: f64| {
        hole.center + wd * (s * hole.size[0] / 2.0) + v * (t * hole.size[1] / 2.0) + a * (k * hole.depth)
    };
    // Probes with the normal of what they lie on (None: the open plane).
    let mut probes: Vec<(Point3<f64>, Option<Vector3<f64>>)> = Vec::new();
    for i in 0..5 {
        for j in 0..5 {
            probes.push((at(i as f64 / 2.0 - 1.0, j as f64 / 2.0 - 1.0, 0.0), None));
        }
    }
    for (s, t, n) in [(1.0, 0.0, -wd), (-1.0, 0.0, wd), (0.0, 1.0, -v), (0.0, -1.0, v)] {
        for k in [0.15, 0.4] {
            probes.push((at(s, t, k), Some(n)));
        }
    }
    probes.push((at(0.0, 0.0, 1.0), Some(-a)));
    let mut best: Option<(usize, View)> = None;
    for th in [45.0f64, -45.0, 0.0, 90.0, -90.0, 135.0, -135.0, 180.0] {
        let (c, s) = (th.to_radians().cos(), th.to_radians().sin());
        let toward = -a + (u1 * c + u2 * s) * 0.7;
        let hint = if toward.normalize().z.abs() < 0.99 { Vector3::z() } else { Vector3::y() };
        let view = View::new("detail", "", toward, hint);
        let sight = Sight { scene, view: &view, eps: 1e3 * scene.tolerance() };
        let score = probes
            .iter()
            .map(|(p, n)| match n {
                None => usize::from(sight.visible(p)),
                Some(n) => 3 * usize::from(n.dot(&view.toward) > 0.2 && sight.visible(p)),
            })
            .sum::<usize>();
        if best.as_ref().is_none_or(|b| score > b.0) {
            best = Some((score, view));
        }
    }
    best.map(|b| b.1).unwrap_or_else(|| View::new("detail", "", -a, Vector3::z()))
}

/// The view window, in `view`'s (u, v) coordinates, of a detail around a
/// hole's opening, of aspect `aspect` (width / height).
fn hole_window(view: &View, hole: &crate::scene::Hole, aspect: f64) -> [f64; 4] {
    let v = hole.axis.cross(&hole.width_direction);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (a, b) in [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
        let p = hole.center + hole.width_direction.into_inner() * (a * hole.size[0]) + v * (b * hole.size[1]);
        let q = view.uv(&p);
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    // Room around the opening for its neighbourhood and the labels.
    let m = 2.0 * hole.size[0].max(hole.size[1]);
    let w = (hi[0] - lo[0] + m).max((hi[1] - lo[1] + m) * aspect);
    let (cu, cv) = ((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0);
    [cu - w / 2.0, cv - w / aspect / 2.0, cu + w / 2.0, cv + w / aspect / 2.0]
}

/// The scene drawn from the front-left above (with a detail around each
/// declared hole) and, orthographically, from above and from the front, as
/// an SVG document.
pub fn scene_svg(scene: &Scene) -> String {
    let oblique = View::new(
        "oblique",
        "oblique view (parallel projection, looking from the front-left above along (1, 1.5, -1))",
        Vector3::new(-1.0, -1.5, 1.0),
        Vector3::z(),
    );
    let top = View::new("top", "top view (looking down -z; x right, y up)", Vector3::z(), Vector3::y());
    let front =
        View::new("front", "front view (looking along +y; x right, z up)", -Vector3::y(), Vector3::z());
    let samples = FaceSamples::new(scene);
    let pts: Vec<Point3<f64>> =
        scene.faces().iter().flat_map(|f| f.outline.iter().flatten().cloned()).collect();
    let whole = |view: &View| {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &pts {
            let q = view.uv(p);
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        [lo[0], lo[1], hi[0], hi[1]]
    };
    let mut labelled = [
        vec![false; scene.faces().len()],
        vec![false; scene.edges().len()],
        vec![false; scene.vertices().len()],
    ];
    let mut body = String::new();
    let mut y = 44.0;
    let full_w = PAGE_W - 2.0 * MARGIN;
    let panel = Panel::fit(
        "oblique".into(),
        oblique.title.into(),
        whole(&oblique),
        [MARGIN, y + 22.0, full_w],
        MAX_VIEW_H,
        false,
    );
    draw_view(scene, &samples, &oblique, &panel, &mut body, &mut labelled);
    y = panel.frame[3] + 12.0;
    // Details of the holes, two to a row.
    let gap = 20.0;
    let (dw, dh) = ((full_w - gap) / 2.0, DETAIL_H);
    for (k, hole) in scene.holes().iter().enumerate() {
        let left = MARGIN + (k % 2) as f64 * (dw + gap);
        let top = y + 22.0 + (k / 2) as f64 * (dh + 30.0);
        let view = hole_view(scene, hole);
        let d = -view.toward;
        let title = format!(
            "detail: hole {} in {}, looking along ({:.2}, {:.2}, {:.2})",
            hole.name,
            scene.faces()[hole.face].name,
            d.x + 0.0,
            d.y + 0.0,
            d.z + 0.0
        );
        let window = hole_window(&view, hole, dw / dh);
        let panel = Panel::fit(format!("hole-{k}"), title, window, [left, top, dw], dh, true);
        draw_view(scene, &samples, &view, &panel, &mut body, &mut labelled);
    }
    if !scene.holes().is_empty() {
        y += scene.holes().len().div_ceil(2) as f64 * (dh + 30.0) + 4.0;
    }
    for view in [&top, &front] {
        let panel = Panel::fit(
            view.id.into(),
            view.title.into(),
            whole(view),
            [MARGIN, y + 22.0, full_w],
            MAX_VIEW_H,
            false,
        );
        draw_view(scene, &samples, view, &panel, &mut body, &mut labelled);
        y = panel.frame[3] + 12.0;
    }

    // Names no view could label, with where they are.
    let mut notes = Vec::new();
    let at = |p: &Point3<f64>| format!("({:.3}, {:.3}, {:.3})", p.x + 0.0, p.y + 0.0, p.z + 0.0);
    for (f, face) in scene.faces().iter().enumerate() {
        if !labelled[0][f] {
            let p = samples.points[f]
                .iter()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|x| x.0)
                .unwrap_or(face.outline[0][0]);
            notes.push(format!("{} {}", face.name, at(&p)));
        }
    }
    for (i, e) in scene.edges().iter().enumerate() {
        if !labelled[1][i] {
            notes.push(format!("{} {}-{}", e.name, at(&e.ends[0]), at(&e.ends[1])));
        }
    }
    for (i, v) in scene.vertices().iter().enumerate() {
        if !labelled[2][i] {
            notes.push(format!("{} {}", v.name, at(&v.position)));
        }
    }
    let mut legend = vec![
        "Faces are shaded by their outward normal; solid lines are visible edges, dashed lines hidden ones."
            .to_string(),
        "Labels: faces bold, edges red, vertices blue; coordinates in metres.".to_string(),
    ];
    if notes.is_empty() {
        legend.push("Every face, edge and vertex is labelled in a view.".to_string());
    } else {
        legend.push(format!("Not labelled in any view (hidden, edge-on or crowded), {}:", notes.len()));
        legend.extend(wrap(&notes, ";  ", PAGE_W - 2.0 * MARGIN));
    }
    let _ = writeln!(body, r#"<g id="legend">"#);
    for (k, line) in legend.iter().enumerate() {
        let class = if k == 2 { "note head" } else { "note" };
        let _ = writeln!(
            body,
            r#"<text x="{MARGIN}" y="{:.1}" class="{class}">{}</text>"#,
            y + 14.0 + 15.0 * k as f64,
            esc(line)
        );
    }
    let _ = writeln!(body, "</g>");
    let height = (y + 15.0 * (legend.len() + 1) as f64 + 10.0).ceil();

    let mut svg = String::new();
    open_svg(&mut svg, PAGE_W, height);
    let _ = writeln!(
        svg,
        "<style>\
.face{{stroke-width:0.6;stroke-linejoin:round;fill-rule:evenodd}}\
.edge{{fill:none;stroke:#222;stroke-width:1;stroke-linecap:round}}\
.hidden-edge{{fill:none;stroke:#555;stroke-width:0.6;stroke-dasharray:3 2.5;opacity:0.55}}\
.title{{font:bold 14px sans-serif;fill:#111}}.subtitle{{font:bold 12px sans-serif;fill:#111}}\
.detail-frame{{fill:none;stroke:#444;stroke-width:1}}\
.note{{font:11px sans-serif;fill:#333}}.head{{font-weight:bold}}\
.flabel{{font:bold 11px sans-serif;fill:#000;text-anchor:middle}}\
.elabel{{font:11px sans-serif;fill:#8b0000;text-anchor:middle}}\
.vlabel{{font:11px sans-serif;fill:#00308f;text-anchor:middle}}\
.lbg{{fill:#fff;fill-opacity:0.8}}\
.leader{{stroke:#666;stroke-width:0.6}}\
.vdot{{fill:#00308f;stroke:#fff;stroke-width:0.6}}\
</style>"
    );
    let _ = writeln!(svg, r##"<rect width="100%" height="100%" fill="#fafafa"/>"##);
    let _ = writeln!(
        svg,
        r#"<text x="{MARGIN}" y="24" class="title">{}: faces, edges and vertices as named by dlonet</text>"#,
        esc(scene.name())
    );
    svg.push_str(&body);
    svg.push_str("</svg>\n");
    svg
}
