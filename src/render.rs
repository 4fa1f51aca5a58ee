//! SVG drawings for people: the scene from above and from the front
//! (orthographic), faces shaded by their normal, every face, edge and vertex
//! labelled so that the names can be checked against the paper.

use std::fmt::Write;

use nalgebra::{Point3, Vector3};

use crate::scene::Scene;

/// An orthographic view: screen x and y axes and the direction to the viewer.
struct View {
    title: &'static str,
    right: Vector3<f64>,
    up: Vector3<f64>,
    toward_viewer: Vector3<f64>,
}

const PANEL_W: f64 = 760.0;
const MARGIN: f64 = 40.0;

struct Panel<'a> {
    view: &'a View,
    scale: f64,
    x0: f64,
    y0: f64,
    min: [f64; 2],
    max_up: f64,
}

impl Panel<'_> {
    fn to_screen(&self, p: &Point3<f64>) -> [f64; 2] {
        let u = p.coords.dot(&self.view.right);
        let v = p.coords.dot(&self.view.up);
        [self.x0 + (u - self.min[0]) * self.scale, self.y0 + (self.max_up - v) * self.scale]
    }
}

fn shade(n: &Vector3<f64>) -> String {
    // Hue from the normal's direction, lightness from a fixed light.
    let light = Vector3::new(-0.3, -0.5, 0.8).normalize();
    let l = 0.55 + 0.35 * n.dot(&light).max(0.0);
    let c = |k: f64| ((0.55 + 0.25 * k) * l * 255.0).clamp(0.0, 255.0) as u8;
    format!("rgb({},{},{})", c(n.x), c(n.y), c(n.z))
}

/// Depth of face `f` toward the viewer at the screen point of `p`, or None
/// if `p`'s view ray does not hit the face region.
fn face_depth_at(scene: &Scene, f: usize, view: &View, p: &Point3<f64>) -> Option<f64> {
    let face = &scene.faces()[f];
    let nv = face.normal.dot(&view.toward_viewer);
    if nv <= 1e-9 {
        return None;
    }
    // Move p along the view direction onto the face's plane.
    let d = face.normal.dot(&face.outline[0][0].coords);
    let s = (d - face.normal.dot(&p.coords)) / nv;
    let q = p + view.toward_viewer * s;
    (scene.distance_to_feature(crate::scene::FeatureRef::Face(f), &q) <= 1e-9).then_some(s)
}

/// Whether `p` is visible in `view` (no facing face lies in front of it).
fn visible(scene: &Scene, view: &View, p: &Point3<f64>) -> bool {
    (0..scene.faces().len()).all(|f| face_depth_at(scene, f, view, p).is_none_or(|s| s <= 1e-6))
}

struct Labels {
    boxes: Vec<[f64; 4]>,
    out: String,
}

impl Labels {
    /// Places `text` near `anchor` where it overlaps no earlier label, with a
    /// leader line when moved away.
    fn place(&mut self, anchor: [f64; 2], text: &str, class: &str) {
        let w = 6.2 * text.len() as f64 + 4.0;
        let h = 12.0;
        let mut chosen = None;
        'search: for r in [0.0, 14.0, 26.0, 40.0, 56.0, 75.0] {
            let dirs: &[(f64, f64)] = if r == 0.0 {
                &[(0.0, 0.0)]
            } else {
                &[
                    (1.0, 0.0),
                    (0.0, -1.0),
                    (-1.0, 0.0),
                    (0.0, 1.0),
                    (0.7, -0.7),
                    (-0.7, -0.7),
                    (-0.7, 0.7),
                    (0.7, 0.7),
                ]
            };
            for &(dx, dy) in dirs {
                let c = [anchor[0] + dx * r, anchor[1] + dy * r];
                let b = [c[0] - w / 2.0, c[1] - h / 2.0, c[0] + w / 2.0, c[1] + h / 2.0];
                if !self.boxes.iter().any(|o| b[0] < o[2] && b[2] > o[0] && b[1] < o[3] && b[3] > o[1]) {
                    chosen = Some((c, b));
                    break 'search;
                }
            }
        }
        let (c, b) = chosen.unwrap_or((
            anchor,
            [anchor[0] - w / 2.0, anchor[1] - h / 2.0, anchor[0] + w / 2.0, anchor[1] + h / 2.0],
        ));
        if (c[0] - anchor[0]).abs() + (c[1] - anchor[1]).abs() > 1.0 {
            let _ = writeln!(
                self.out,
                r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" class="leader"/>"#,
                anchor[0], anchor[1], c[0], c[1]
            );
        }
        let _ = writeln!(
            self.out,
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" class="bg-{class}"/><text x="{:.1}" y="{:.1}" class="{class}">{text}</text>"#,
            b[0],
            b[1],
            w,
            h,
            c[0],
            c[1] + 4.0
        );
        self.boxes.push(b);
    }
}

fn draw_panel(
    scene: &Scene,
    panel: &Panel,
    out: &mut String,
    labels: &mut Labels,
    hidden: &mut [bool; 3],
    seen: &mut [Vec<bool>; 3],
) {
    let view = panel.view;
    let mut order: Vec<usize> = (0..scene.faces().len())
        .filter(|&f| scene.faces()[f].normal.dot(&view.toward_viewer) > 1e-6)
        .collect();
    let depth = |f: usize| {
        let o = &scene.faces()[f].outline[0];
        o.iter().map(|p| p.coords.dot(&view.toward_viewer)).sum::<f64>() / o.len() as f64
    };
    order.sort_by(|&a, &b| depth(a).total_cmp(&depth(b)));
    for &f in &order {
        let face = &scene.faces()[f];
        let mut d = String::new();
        for l in &face.outline {
            for (k, p) in l.iter().enumerate() {
                let s = panel.to_screen(p);
                let _ = write!(d, "{}{:.2},{:.2} ", if k == 0 { "M" } else { "L" }, s[0], s[1]);
            }
            d.push_str("Z ");
        }
        let _ = writeln!(out, r#"<path d="{d}" fill="{}" class="face"/>"#, shade(&face.normal));
    }
    let _ = hidden;
    // Labels: faces at an interior point, edges at midpoints, vertices.
    for &f in &order {
        if let Some(p) = interior_point(scene, f) {
            if visible(scene, view, &p) {
                labels.place(panel.to_screen(&p), &scene.faces()[f].name, "flabel");
                seen[0][f] = true;
            }
        }
    }
    for (i, e) in scene.edges().iter().enumerate() {
        let m = nalgebra::center(&e.ends[0], &e.ends[1]);
        let facing = e.faces.iter().any(|&f| scene.faces()[f].normal.dot(&view.toward_viewer) > 1e-6);
        if facing && visible(scene, view, &m) {
            let s = panel.to_screen(&m);
            let _ = writeln!(out, r#"<circle cx="{:.1}" cy="{:.1}" r="1.5" class="edot"/>"#, s[0], s[1]);
            labels.place(s, &e.name, "elabel");
            seen[1][i] = true;
        }
    }
    for (i, v) in scene.vertices().iter().enumerate() {
        if visible(scene, view, &v.position) {
            let s = panel.to_screen(&v.position);
            let _ = writeln!(out, r#"<circle cx="{:.1}" cy="{:.1}" r="2.5" class="vdot"/>"#, s[0], s[1]);
            labels.place(s, &v.name, "vlabel");
            seen[2][i] = true;
        }
    }
}

/// A point well inside face `f` (the sample farthest from its boundary).
fn interior_point(scene: &Scene, f: usize) -> Option<Point3<f64>> {
    let face = &scene.faces()[f];
    let o = &face.outline[0];
    let mut best: Option<(f64, Point3<f64>)> = None;
    let (a, b) = (o[0], o[1]);
    let e1 = (b - a).normalize();
    let e2 = face.normal.cross(&e1);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in o {
        let w = p - a;
        let q = [w.dot(&e1), w.dot(&e2)];
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    let n = 24;
    for i in 0..=n {
        for j in 0..=n {
            let u = lo[0] + (hi[0] - lo[0]) * i as f64 / n as f64;
            let v = lo[1] + (hi[1] - lo[1]) * j as f64 / n as f64;
            let p = a + e1 * u + e2 * v;
            if scene.distance_to_feature(crate::scene::FeatureRef::Face(f), &p) > 1e-9 {
                continue;
            }
            let clearance = face
                .outline
                .iter()
                .flat_map(|l| (0..l.len()).map(move |k| (l[k], l[(k + 1) % l.len()])))
                .map(|(s0, s1)| {
                    let d = s1 - s0;
                    let t = ((p - s0).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
                    (p - (s0 + d * t)).norm()
                })
                .fold(f64::INFINITY, f64::min);
            if best.is_none_or(|b| clearance > b.0) {
                best = Some((clearance, p));
            }
        }
    }
    best.map(|b| b.1)
}

/// The scene drawn from above and from the front, as an SVG document.
pub fn scene_svg(scene: &Scene) -> String {
    let views = [
        View {
            title: "top view (looking down -z; x right, y up)",
            right: Vector3::x(),
            up: Vector3::y(),
            toward_viewer: Vector3::z(),
        },
        View {
            title: "front view (looking along +y; x right, z up)",
            right: Vector3::x(),
            up: Vector3::z(),
            toward_viewer: -Vector3::y(),
        },
    ];
    let pts: Vec<Point3<f64>> =
        scene.faces().iter().flat_map(|f| f.outline.iter().flatten().cloned()).collect();
    let mut body = String::new();
    let mut labels = Labels { boxes: Vec::new(), out: String::new() };
    let mut seen = [
        vec![false; scene.faces().len()],
        vec![false; scene.edges().len()],
        vec![false; scene.vertices().len()],
    ];
    let mut y = 50.0;
    let mut panels_ext = Vec::new();
    for view in &views {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &pts {
            let q = [p.coords.dot(&view.right), p.coords.dot(&view.up)];
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let scale = (PANEL_W - 2.0 * MARGIN) / (hi[0] - lo[0]).max(1e-6);
        let h = (hi[1] - lo[1]) * scale;
        let panel = Panel { view, scale, x0: MARGIN, y0: y + 20.0, min: lo, max_up: hi[1] };
        let _ =
            writeln!(body, r#"<text x="{MARGIN}" y="{:.1}" class="title">{}</text>"#, y + 8.0, view.title);
        let mut hidden = [false; 3];
        draw_panel(scene, &panel, &mut body, &mut labels, &mut hidden, &mut seen);
        panels_ext.push((panel.y0, h));
        y += h + 90.0;
    }
    // Features visible in neither view: listed with where they are.
    let mut notes = Vec::new();
    for (k, kind) in ["face", "edge", "vertex"].iter().enumerate() {
        for (i, s) in seen[k].iter().enumerate() {
            if !s {
                let (name, p) = match k {
                    0 => (
                        scene.faces()[i].name.clone(),
                        interior_point(scene, i).unwrap_or(scene.faces()[i].outline[0][0]),
                    ),
                    1 => {
                        let e = &scene.edges()[i];
                        (e.name.clone(), nalgebra::center(&e.ends[0], &e.ends[1]))
                    }
                    _ => (scene.vertices()[i].name.clone(), scene.vertices()[i].position),
                };
                notes.push(format!("{kind} {name} at ({:.3}, {:.3}, {:.3})", p.x, p.y, p.z));
            }
        }
    }
    let _ = writeln!(body, r#"<text x="{MARGIN}" y="{:.1}" class="title">hidden in both views:</text>"#, y);
    for (k, chunk) in notes.chunks(4).enumerate() {
        let _ = writeln!(
            body,
            r#"<text x="{MARGIN}" y="{:.1}" class="note">{}</text>"#,
            y + 16.0 * (k + 1) as f64,
            chunk.join(";  ")
        );
    }
    let height = y + 16.0 * (notes.len().div_ceil(4) + 2) as f64;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{PANEL_W}" height="{height:.0}" viewBox="0 0 {PANEL_W} {height:.0}">"#
    );
    let _ = writeln!(
        svg,
        "<style>\
.face{{stroke:#333;stroke-width:0.8;fill-rule:evenodd}}\
.title{{font:bold 14px sans-serif;fill:#111}}\
.note{{font:11px sans-serif;fill:#444}}\
.flabel{{font:bold 12px sans-serif;fill:#000;text-anchor:middle}}\
.elabel{{font:11px sans-serif;fill:#8b0000;text-anchor:middle}}\
.vlabel{{font:11px sans-serif;fill:#00308f;text-anchor:middle}}\
.bg-flabel,.bg-elabel,.bg-vlabel{{fill:#fff;fill-opacity:0.75}}\
.leader{{stroke:#777;stroke-width:0.6}}\
.edot{{fill:#8b0000}}.vdot{{fill:#00308f}}\
</style>"
    );
    let _ = writeln!(svg, r##"<rect width="100%" height="100%" fill="#fafafa"/>"##);
    let _ = writeln!(
        svg,
        r#"<text x="{MARGIN}" y="24" class="title">{}: faces (bold), edges (red), vertices (blue)</text>"#,
        scene.name()
    );
    svg.push_str(&body);
    svg.push_str(&labels.out);
    svg.push_str("</svg>\n");
    svg
}
