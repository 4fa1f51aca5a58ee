//! The net drawing: a built [`Net`] as an SVG document, laid out in layers
//! from the start (left) toward the goal (right) by [`super::layered`],
//! without graphviz.
//!
//! Layers: a node's column is the shortest number of links from the start,
//! over every outcome that some particle reached (as the net was built),
//! except that the most reliable path reads left to right: its nodes sit in
//! columns 0, 1, 2, ... and the other nodes count from there (one column
//! right of the leftmost node with an outcome into them). Nodes the start
//! does not reach (none in a built net) get a column of their own at the
//! right, with a dashed outline.
//!
//! Nodes: a box per node with its situation (the manipulated part, Fig. 7's
//! notation, broken before a `∧` when long) and a line with its index and
//! region; filled by region. The start has square corners and a thick
//! outline, a goal node a double outline (as the DOT output boxes the start
//! and doubles the goals).
//!
//! Arrows, one per pair of nodes (a net has hundreds of links, most of
//! which never reach what they aim at; drawing every outcome would be
//! illegible):
//! - *best*: each link of the most reliable path ([`best_path`]) to the
//!   outcome the path takes; thick and red.
//! - *intended*: each link that reached its intended target at least once
//!   (successes > 0), to that target; its width grows with
//!   successes / trials.
//! - *explore*: for a node that no arrow above enters from a column left
//!   of it, the outcome into it from the nearest such column (there is one
//!   in the column just before, by the layering) that the most particles
//!   reached (ties: the lower link index); thin and dashed. So a chain of
//!   arrows leads from the start to every node it reaches.
//!
//! Links of the same kinds between the same two nodes share one arrow: the
//! path's link if it is one of them, else the one whose outcome there is
//! most probable (ties: lower index); its label counts the others (`+k`).
//! An arrow's label is the link's transition class (its program step's,
//! as `net show` prints it) and the particles that reached the arrow's end
//! out of those tried. Arrows to a column to the right leave a node's right
//! side, arrows to the left its left side; arrows that skip columns pass
//! between the nodes of the columns they cross; arrows within a column bow
//! out to its right, and self loops sit on a node's top.
//!
//! Machine-readable marks, for tests and tools: `<g class="node"
//! data-node="i" data-layer="l">` (class also `start`, `goal`,
//! `unreachable`), `<g class="link best|intended|explore" data-link="i"
//! data-source="s" data-target="t" data-merged="k">`.
//!
//! [`best_path`]: crate::net::path::best_path

use std::collections::BTreeMap;
use std::fmt::Write;

use super::layered::{self, Item};
use super::{esc, open_svg, overlaps, CHAR_W};
use crate::net::path::BestPath;
use crate::net::{Link, Net, Region};

/// Why a net cannot be drawn: indices that point nowhere (a net read with
/// [`crate::net::load`] is checked already).
#[derive(Debug, thiserror::Error)]
pub enum NetSvgError {
    /// An index out of range.
    #[error("{field}: index {index} out of range (there are {len})")]
    Index {
        /// The field, as a path (`links[3].outcomes[0].target`).
        field: String,
        /// The index found.
        index: usize,
        /// How many there are.
        len: usize,
    },
    /// A best path that is not a path of the net.
    #[error("best path: {0}")]
    Path(String),
}

/// Page margin, px.
const MARGIN: f64 = 24.0;
/// Horizontal space between columns, for arrows and their labels, px.
const COL_GAP: f64 = 190.0;
/// Vertical space between the items of a column, px.
const ROW_GAP: f64 = 12.0;
/// Height of a text line in a node, px.
const LINE_H: f64 = 13.0;
/// Height an arrow takes where it passes a column, px.
const PASS_H: f64 = 5.0;
/// Width of a character of the 10 px arrow label font, px.
const SMALL_W: f64 = 6.0;
/// Arrow label box height, px.
const SMALL_H: f64 = 12.0;
/// Longest line of a node's situation, characters.
const WRAP: usize = 38;
/// Fills of regions: open space, then holes by name.
const FILLS: [&str; 6] = ["#ffffff", "#dbeafe", "#dcfce7", "#fef3c7", "#fce7f3", "#ede9fe"];

/// Kinds of arrows, weakest first (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Explore,
    Intended,
    Best,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Explore => "explore",
            Kind::Intended => "intended",
            Kind::Best => "best",
        }
    }
}

/// One drawn arrow.
struct Arrow {
    source: usize,
    target: usize,
    /// The link it shows.
    link: usize,
    kind: Kind,
    /// Other links it stands for.
    merged: usize,
}

/// Particles of `l` that reached `t`.
fn reached(l: &Link, t: usize) -> usize {
    l.outcomes.iter().filter(|o| o.target == t).map(|o| o.count).sum()
}

fn rate(l: &Link, t: usize) -> f64 {
    reached(l, t) as f64 / l.trials.max(1) as f64
}

fn class_word(l: &Link) -> String {
    l.step.transition.map_or("-".to_string(), |c| format!("{c:?}").to_lowercase())
}

fn check(net: &Net, best: Option<&BestPath>) -> Result<(), NetSvgError> {
    let n = net.nodes.len();
    let index = |field: String, index: usize, len: usize| {
        if index < len {
            Ok(())
        } else {
            Err(NetSvgError::Index { field, index, len })
        }
    };
    index("start".into(), net.start, n)?;
    for (i, l) in net.links.iter().enumerate() {
        index(format!("links[{i}].source"), l.source, n)?;
        if let Some(t) = l.intended {
            index(format!("links[{i}].intended"), t, n)?;
        }
        for (k, o) in l.outcomes.iter().enumerate() {
            index(format!("links[{i}].outcomes[{k}].target"), o.target, n)?;
        }
    }
    let Some(b) = best else { return Ok(()) };
    if b.nodes.len() != b.links.len() + 1 || b.nodes.first() != Some(&net.start) {
        return Err(NetSvgError::Path(format!(
            "{} links and {} nodes from node {:?}, not from the start {}",
            b.links.len(),
            b.nodes.len(),
            b.nodes.first(),
            net.start
        )));
    }
    for (k, &i) in b.links.iter().enumerate() {
        index(format!("best path links[{k}]"), i, net.links.len())?;
        index(format!("best path nodes[{}]", k + 1), b.nodes[k + 1], n)?;
        let l = &net.links[i];
        if l.source != b.nodes[k] || reached(l, b.nodes[k + 1]) == 0 {
            return Err(NetSvgError::Path(format!(
                "link {i} does not lead from node {} to node {}",
                b.nodes[k],
                b.nodes[k + 1]
            )));
        }
    }
    Ok(())
}

/// The arrows to draw (see the module docs), given the nodes' layers.
fn arrows(net: &Net, best: Option<&BestPath>, layers: &layered::Layers) -> Vec<Arrow> {
    let mut groups: BTreeMap<(usize, usize), Vec<(Kind, usize)>> = BTreeMap::new();
    if let Some(b) = best {
        for (&i, &t) in b.links.iter().zip(&b.nodes[1..]) {
            groups.entry((net.links[i].source, t)).or_default().push((Kind::Best, i));
        }
    }
    for (i, l) in net.links.iter().enumerate() {
        if let (Some(t), true) = (l.intended, l.successes > 0) {
            let g = groups.entry((l.source, t)).or_default();
            if !g.iter().any(|&(_, j)| j == i) {
                g.push((Kind::Intended, i));
            }
        }
    }
    let layer = &layers.layer;
    for v in 0..net.nodes.len() {
        if v == net.start || !layers.reachable[v] {
            continue;
        }
        let entered = groups.keys().any(|&(s, t)| t == v && s != v && layer[s] < layer[v]);
        if entered {
            continue;
        }
        let from_left = net.links.iter().enumerate().filter(|(_, l)| {
            l.source != v && layers.reachable[l.source] && layer[l.source] < layer[v] && reached(l, v) > 0
        });
        let pick = from_left.max_by(|(i, a), (j, b)| {
            (layer[a.source].cmp(&layer[b.source])).then(rate(a, v).total_cmp(&rate(b, v))).then(j.cmp(i))
        });
        if let Some((i, l)) = pick {
            groups.entry((l.source, v)).or_default().push((Kind::Explore, i));
        }
    }
    groups
        .into_iter()
        .map(|((source, target), g)| {
            let key = |&(k, i): &(Kind, usize)| (k, rate(&net.links[i], target), std::cmp::Reverse(i));
            let &(kind, link) = g
                .iter()
                .max_by(|a, b| {
                    let (ka, kb) = (key(a), key(b));
                    ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1)).then(ka.2.cmp(&kb.2))
                })
                .unwrap_or(&g[0]);
            Arrow { source, target, link, kind, merged: g.len() - 1 }
        })
        .collect()
}

/// A node's box: its text lines (situation lines, then the info line) and size.
struct NodeBox {
    lines: Vec<String>,
    w: f64,
    h: f64,
}

/// Breaks a situation before its `∧`s into lines of at most [`WRAP`]
/// characters where it can.
fn wrap_situation(s: &str) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for (k, term) in s.split(" ∧ ").enumerate() {
        match lines.last_mut() {
            Some(last) if last.chars().count() + 3 + term.chars().count() <= WRAP => {
                last.push_str(" ∧ ");
                last.push_str(term);
            }
            _ if k > 0 => lines.push(format!("∧ {term}")),
            _ => lines.push(term.to_string()),
        }
    }
    lines
}

fn region_text(r: &Region) -> String {
    match r {
        Region::Open => "open".into(),
        Region::InHole(h) => format!("in hole {h}"),
    }
}

/// A cubic Bézier's point at `t`.
fn bezier(p: [[f64; 2]; 4], t: f64) -> [f64; 2] {
    let s = 1.0 - t;
    let w = [s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t];
    [0, 1].map(|k| w.iter().zip(&p).map(|(w, q)| w * q[k]).sum())
}

/// The Bézier pieces of a route through `pts`: horizontal tangents at
/// every point (a straight run where two points share a height).
fn pieces(pts: &[[f64; 2]]) -> Vec<[[f64; 2]; 4]> {
    pts.windows(2)
        .map(|w| {
            let (p, q) = (w[0], w[1]);
            let dx = (q[0] - p[0]) / 2.0;
            [p, [p[0] + dx, p[1]], [q[0] - dx, q[1]], q]
        })
        .collect()
}

fn path_d(pieces: &[[[f64; 2]; 4]]) -> String {
    let mut d = String::new();
    if let Some(first) = pieces.first() {
        let _ = write!(d, "M{:.1},{:.1}", first[0][0], first[0][1]);
    }
    for [_, a, b, q] in pieces {
        let _ = write!(d, " C{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}", a[0], a[1], b[0], b[1], q[0], q[1]);
    }
    d
}

/// The net as an SVG document (see the module docs for the layout and
/// what is drawn); `best` is the path to highlight, normally
/// [`best_path`](crate::net::path::best_path)'s.
pub fn net_svg(net: &Net, best: Option<&BestPath>) -> Result<String, NetSvgError> {
    check(net, best)?;
    let n = net.nodes.len();
    let mut reach: Vec<(usize, usize)> = net
        .links
        .iter()
        .flat_map(|l| l.outcomes.iter().filter(|o| o.count > 0).map(|o| (l.source, o.target)))
        .filter(|(s, t)| s != t)
        .collect();
    reach.sort_unstable();
    reach.dedup();
    let chain: &[usize] = best.map_or(&[], |b| &b.nodes);
    let layers = layered::layers(n, net.start, &reach, chain);
    let arrows = arrows(net, best, &layers);
    let edges: Vec<(usize, usize)> = arrows.iter().map(|a| (a.source, a.target)).collect();
    let order = layered::order(&layers, &edges);

    // Node boxes.
    let mut holes: Vec<&str> = net
        .nodes
        .iter()
        .filter_map(|n| match &n.region {
            Region::InHole(h) => Some(h.as_str()),
            Region::Open => None,
        })
        .collect();
    holes.sort_unstable();
    holes.dedup();
    let fill = |r: &Region| match r {
        Region::Open => FILLS[0],
        Region::InHole(h) => FILLS[1 + holes.iter().position(|x| x == h).unwrap_or(0) % (FILLS.len() - 1)],
    };
    let boxes: Vec<NodeBox> = net
        .nodes
        .iter()
        .enumerate()
        .map(|(i, node)| {
            let mut lines = wrap_situation(&node.situation);
            let mut info = format!("#{i} · {}", region_text(&node.region));
            for (mark, on) in [
                (" · start", i == net.start),
                (" · goal", node.goal),
                (" · not reached", !layers.reachable[i]),
            ] {
                if on {
                    info.push_str(mark);
                }
            }
            lines.push(info);
            let chars = lines.iter().map(|l| l.chars().count()).max().unwrap_or(1);
            NodeBox { w: chars as f64 * CHAR_W + 14.0, h: lines.len() as f64 * LINE_H + 8.0, lines }
        })
        .collect();

    // Columns and heights.
    let mut col_w = vec![60.0f64; layers.count];
    for (i, b) in boxes.iter().enumerate() {
        col_w[layers.layer[i]] = col_w[layers.layer[i]].max(b.w);
    }
    let mut col_x = Vec::with_capacity(layers.count);
    let mut x = MARGIN;
    for w in &col_w {
        col_x.push(x);
        x += w + COL_GAP;
    }
    let drawing_w = x - COL_GAP + MARGIN;
    let height = |it: Item| match it {
        Item::Node(i) => boxes[i].h,
        Item::Dummy(_) => PASS_H,
    };
    let ys = layered::place(&order, &height, ROW_GAP);

    // Legend lines (drawn above the net).
    let goals = net.nodes.iter().filter(|n| n.goal).count();
    let mut title = format!(
        "net of {} task {}: {} nodes ({goals} at the goal), {} links; K = {}, level {}, seed {}",
        net.header.scene,
        net.header.task,
        n,
        net.links.len(),
        net.header.build.samples,
        net.header.build.level,
        net.header.build.seed
    );
    match best {
        Some(b) => {
            let _ = write!(title, "; most reliable path: success {:.2}, {} links", b.success, b.links.len());
        }
        None => title.push_str("; no path of the net reaches the goal"),
    }
    let shown: usize = arrows.iter().map(|a| a.merged + 1).sum();
    let legend_top = MARGIN + 22.0;
    let rows_h = 7.0 * 17.0;
    let top = legend_top + rows_h + 16.0;

    // Node positions: [x0, y0, x1, y1].
    let mut rect = vec![[0.0; 4]; n];
    let mut pass_y = vec![Vec::new(); edges.len()];
    for (l, row) in order.rows.iter().enumerate() {
        for (k, &it) in row.iter().enumerate() {
            let y = top + ys[l][k];
            match it {
                Item::Node(i) => {
                    let b = &boxes[i];
                    let x0 = col_x[l] + (col_w[l] - b.w) / 2.0;
                    rect[i] = [x0, y - b.h / 2.0, x0 + b.w, y + b.h / 2.0];
                }
                Item::Dummy(e) => pass_y[e].push((l, y)),
            }
        }
    }
    let layer = &layers.layer;
    // Where each arrow passes columns, from its source to its target.
    for (e, a) in arrows.iter().enumerate() {
        if layer[a.source] > layer[a.target] {
            pass_y[e].reverse();
        }
    }
    let mid = |i: usize| (rect[i][1] + rect[i][3]) / 2.0;

    // Ports: arrows at each node's side (0 left, 1 right) spread over its
    // height in the order of the heights they come from or go to.
    let mut ports: Vec<[Vec<(f64, usize, usize)>; 2]> = vec![[Vec::new(), Vec::new()]; n];
    for (e, a) in arrows.iter().enumerate() {
        let (s, t) = (a.source, a.target);
        if s == t {
            continue;
        }
        let (ls, lt) = (layer[s], layer[t]);
        // The height of the first point after an end toward the other.
        let next = |to: usize, first: bool| {
            let p = if first { pass_y[e].first() } else { pass_y[e].last() };
            p.map_or(mid(to), |&(_, y)| y)
        };
        let (side_s, side_t) = match ls.cmp(&lt) {
            std::cmp::Ordering::Less => (1, 0),
            std::cmp::Ordering::Greater => (0, 1),
            std::cmp::Ordering::Equal => (1, 1),
        };
        ports[s][side_s].push((next(t, true), e, 0));
        ports[t][side_t].push((next(s, false), e, 1));
    }
    let mut end_y = vec![[0.0f64; 2]; edges.len()];
    for (i, sides) in ports.iter_mut().enumerate() {
        for side in sides.iter_mut() {
            side.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let m = side.len();
            let h = (rect[i][3] - rect[i][1]) * 0.6;
            for (k, &(_, e, end)) in side.iter().enumerate() {
                end_y[e][end] = mid(i) - h / 2.0 + h * (k as f64 + 0.5) / m as f64;
            }
        }
    }

    // Arrow geometry.
    let geometry: Vec<Vec<[[f64; 2]; 4]>> = arrows
        .iter()
        .enumerate()
        .map(|(e, a)| {
            let (s, t) = (a.source, a.target);
            let (rs, rt) = (rect[s], rect[t]);
            if s == t {
                let (x, y) = (rs[2] - 30.0, rs[1]);
                return vec![[[x, y], [x, y - 12.0], [x + 16.0, y - 12.0], [x + 16.0, y]]];
            }
            let (ls, lt) = (layer[s], layer[t]);
            if ls == lt {
                let (ys, yt) = (end_y[e][0], end_y[e][1]);
                let x = rs[2].max(rt[2]) + (20.0 + 0.15 * (ys - yt).abs()).min(70.0);
                return vec![[[rs[2], ys], [x, ys], [x, yt], [rt[2], yt]]];
            }
            let forward = ls < lt;
            let mut pts = vec![[if forward { rs[2] } else { rs[0] }, end_y[e][0]]];
            for &(l, y) in &pass_y[e] {
                let (x0, x1) = (col_x[l], col_x[l] + col_w[l]);
                let (a, b) = if forward { (x0, x1) } else { (x1, x0) };
                pts.push([a, y]);
                pts.push([b, y]);
            }
            pts.push([if forward { rt[0] } else { rt[2] }, end_y[e][1]]);
            pieces(&pts)
        })
        .collect();

    // Labels: the path's first, then by kind and success.
    let mut by_priority: Vec<usize> = (0..arrows.len()).collect();
    by_priority.sort_by(|&a, &b| {
        let (x, y) = (&arrows[a], &arrows[b]);
        y.kind
            .cmp(&x.kind)
            .then(rate(&net.links[y.link], y.target).total_cmp(&rate(&net.links[x.link], x.target)))
            .then(a.cmp(&b))
    });
    let mut taken: Vec<[f64; 4]> = rect.clone();
    let mut labels = vec![String::new(); arrows.len()];
    for &e in &by_priority {
        let a = &arrows[e];
        let l = &net.links[a.link];
        let more = if a.merged > 0 { format!(" +{}", a.merged) } else { String::new() };
        let text = format!("{} {}/{}{more}", class_word(l), reached(l, a.target), l.trials);
        let (w, h) = (text.chars().count() as f64 * SMALL_W + 4.0, SMALL_H);
        let first = geometry[e][0];
        let anchors: Vec<[f64; 2]> = if a.source == a.target {
            let p = first[3];
            vec![[p[0] + 6.0 + w / 2.0, p[1] - 8.0], [p[0] - 24.0 - w / 2.0, p[1] - 8.0]]
        } else {
            [0.5, 0.35, 0.65, 0.2, 0.8, 0.1, 0.9].iter().map(|&t| bezier(first, t)).collect()
        };
        let boxes: Vec<[f64; 4]> = anchors
            .iter()
            .map(|c| [c[0] - w / 2.0, c[1] - h / 2.0, c[0] + w / 2.0, c[1] + h / 2.0])
            .collect();
        let hits = |b: &[f64; 4]| taken.iter().filter(|o| overlaps(b, o)).count();
        let b = boxes.iter().min_by_key(|b| hits(b)).copied().unwrap_or([0.0; 4]);
        taken.push(b);
        let best_class = if a.kind == Kind::Best { " best" } else { "" };
        labels[e] = format!(
            r#"<g class="label{best_class}" data-link="{}"><rect x="{:.1}" y="{:.1}" width="{w:.1}" height="{h:.1}"/><text x="{:.1}" y="{:.1}">{}</text></g>"#,
            a.link,
            b[0],
            b[1],
            (b[0] + b[2]) / 2.0,
            b[3] - 3.0,
            esc(&text)
        );
    }

    let drawing_h = rect.iter().map(|r| r[3]).fold(top, f64::max) + MARGIN;
    let page_w = drawing_w.max(1000.0).ceil();
    let page_h = drawing_h.ceil();
    let mut svg = String::new();
    open_svg(&mut svg, page_w, page_h);
    svg.push_str(
        "<style>\
text{font:11px sans-serif;fill:#111}.title{font:bold 14px sans-serif}\
.node rect{stroke:#333;stroke-width:1}.node.start rect.frame{stroke-width:3}\
.node.unreachable rect{stroke-dasharray:4 3}.node .info{fill:#555;font-size:10px}\
.link path{fill:none}.link.intended path{stroke:#4a5568}\
.link.explore path{stroke:#9aa5b1;stroke-width:0.9;stroke-dasharray:4 3}\
.link.best path{stroke:#d62728;stroke-width:3.2}\
.label rect{fill:#fff;fill-opacity:0.85}.label text{font-size:10px;text-anchor:middle;fill:#333}\
.label.best text{fill:#b31b1b;font-weight:bold}\
</style>\n",
    );
    svg.push_str("<defs>");
    for (id, colour, size) in [
        ("arrow-intended", "#4a5568", 7.0),
        ("arrow-explore", "#9aa5b1", 7.0),
        ("arrow-best", "#d62728", 10.0),
    ] {
        let _ = write!(
            svg,
            r#"<marker id="{id}" viewBox="0 0 10 10" refX="10" refY="5" markerUnits="userSpaceOnUse" markerWidth="{size}" markerHeight="{size}" orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="{colour}"/></marker>"#
        );
    }
    svg.push_str("</defs>\n");
    let _ = writeln!(svg, r##"<rect width="100%" height="100%" fill="#fafafa"/>"##);
    let _ = writeln!(svg, r#"<text x="{MARGIN}" y="{}" class="title">{}</text>"#, MARGIN + 6.0, esc(&title));

    // Legend.
    let _ = writeln!(svg, r#"<g id="legend">"#);
    let row_y = |k: usize| legend_top + 17.0 * k as f64;
    let glyph_x = MARGIN;
    let text_x = MARGIN + 60.0;
    let note = |svg: &mut String, k: usize, text: &str| {
        let _ = writeln!(svg, r#"<text x="{text_x}" y="{:.1}">{}</text>"#, row_y(k) + 4.0, esc(text));
    };
    let _ = writeln!(
        svg,
        r##"<rect x="{glyph_x}" y="{:.1}" width="40" height="12" fill="#fff" stroke="#333" stroke-width="3"/>"##,
        row_y(0) - 6.0
    );
    note(&mut svg, 0, "the start (square corners, thick outline); columns: the fewest links from the start over every outcome reached, with the most reliable path's nodes in columns 0, 1, 2, ...");
    let _ = writeln!(
        svg,
        r##"<rect x="{:.1}" y="{:.1}" width="46" height="16" rx="6" fill="none" stroke="#333"/><rect x="{glyph_x}" y="{:.1}" width="40" height="10" rx="4" fill="#fff" stroke="#333"/>"##,
        glyph_x - 3.0,
        row_y(1) - 8.0,
        row_y(1) - 5.0
    );
    note(
        &mut svg,
        1,
        "a goal node (double outline); a dashed outline: not reached from the start (a column of its own)",
    );
    let mut x = glyph_x;
    let mut regions = vec![("open".to_string(), FILLS[0])];
    regions.extend(holes.iter().map(|h| (format!("in hole {h}"), fill(&Region::InHole(h.to_string())))));
    for (name, f) in &regions {
        let _ = writeln!(
            svg,
            r##"<rect x="{x:.1}" y="{:.1}" width="24" height="12" rx="4" fill="{f}" stroke="#333"/><text x="{:.1}" y="{:.1}">{}</text>"##,
            row_y(2) - 6.0,
            x + 30.0,
            row_y(2) + 4.0,
            esc(name)
        );
        x += 40.0 + name.chars().count() as f64 * CHAR_W;
    }
    let _ = writeln!(
        svg,
        r#"<text x="{x:.1}" y="{:.1}">(node fill: the region; a node's second line: its index and region)</text>"#,
        row_y(2) + 4.0
    );
    for (k, kind, text) in [
        (3, Kind::Best, "the most reliable path: each link to the outcome the path takes".to_string()),
        (4, Kind::Intended, "a link to its intended target, drawn when it reached it at least once; width: successes / trials".to_string()),
        (5, Kind::Explore, "where no arrow enters a node from a column to its left: the most frequent outcome into it from the nearest such column".to_string()),
    ] {
        let y = row_y(k);
        let width = match kind {
            Kind::Intended => 2.0,
            _ => 3.2,
        };
        let _ = writeln!(
            svg,
            r#"<g class="link {}"><path d="M{glyph_x},{y:.1} L{:.1},{y:.1}" style="stroke-width:{width}" marker-end="url(#arrow-{})"/></g>"#,
            kind.name(),
            glyph_x + 44.0,
            kind.name()
        );
        note(&mut svg, k, &text);
    }
    note(
        &mut svg,
        6,
        &format!(
            "labels: the transition class, particles that reached the arrow's end / particles tried, +k: k more links between the same nodes; {} arrows stand for {shown} of the {} links (the others never reached their intended target and are not needed to reach a node)",
            arrows.len(),
            net.links.len()
        ),
    );
    let _ = writeln!(svg, "</g>");

    // Arrows, the path's last (on top).
    let _ = writeln!(svg, r#"<g class="links">"#);
    let mut drawing: Vec<usize> = (0..arrows.len()).collect();
    drawing.sort_by_key(|&e| (arrows[e].kind == Kind::Best, e));
    for e in drawing {
        let a = &arrows[e];
        let l = &net.links[a.link];
        let width = match a.kind {
            Kind::Intended => format!(r#" style="stroke-width:{:.2}""#, 0.7 + 2.3 * rate(l, a.target)),
            _ => String::new(),
        };
        let motion = match l.step.fixed_distance_m {
            Some(d) => format!("{}, fixed {:.0} mm", l.step.direction_words, d * 1e3),
            None => format!("{}, up to {:.0} mm", l.step.direction_words, l.step.max_distance_m * 1e3),
        };
        let _ = writeln!(
            svg,
            r#"<g class="link {}" data-link="{}" data-source="{}" data-target="{}" data-merged="{}"><title>link {}: {:?} {}; {} {}/{} to #{}</title><path d="{}"{width} marker-end="url(#arrow-{})"/></g>"#,
            a.kind.name(),
            a.link,
            a.source,
            a.target,
            a.merged,
            a.link,
            l.step.command,
            esc(&motion),
            class_word(l),
            reached(l, a.target),
            l.trials,
            a.target,
            path_d(&geometry[e]),
            a.kind.name()
        );
    }
    let _ = writeln!(svg, "</g>");

    // Nodes.
    let _ = writeln!(svg, r#"<g class="nodes">"#);
    for (i, node) in net.nodes.iter().enumerate() {
        let [x0, y0, x1, y1] = rect[i];
        let mut class = String::from("node");
        for (c, on) in
            [(" start", i == net.start), (" goal", node.goal), (" unreachable", !layers.reachable[i])]
        {
            if on {
                class.push_str(c);
            }
        }
        let _ = write!(
            svg,
            r#"<g class="{class}" data-node="{i}" data-layer="{}"><title>#{i}: {} ({}; {} particles; found at depth {})</title>"#,
            layer[i],
            esc(&node.situation),
            esc(&region_text(&node.region)),
            node.particles.len(),
            node.depth
        );
        if node.goal {
            let _ = write!(
                svg,
                r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" rx="9" fill="none"/>"#,
                x0 - 3.5,
                y0 - 3.5,
                x1 - x0 + 7.0,
                y1 - y0 + 7.0
            );
        }
        let rx = if i == net.start { 0.0 } else { 6.0 };
        let _ = write!(
            svg,
            r#"<rect class="frame" x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}" rx="{rx}" fill="{}"/>"#,
            x1 - x0,
            y1 - y0,
            fill(&node.region)
        );
        let last = boxes[i].lines.len() - 1;
        for (k, line) in boxes[i].lines.iter().enumerate() {
            let info = if k == last { r#" class="info""# } else { "" };
            let _ = write!(
                svg,
                r#"<text x="{:.1}" y="{:.1}"{info}>{}</text>"#,
                x0 + 7.0,
                y0 + 4.0 + LINE_H * (k as f64 + 1.0) - 3.0,
                esc(line)
            );
        }
        let _ = writeln!(svg, "</g>");
    }
    let _ = writeln!(svg, "</g>");

    let _ = writeln!(svg, r#"<g class="labels">"#);
    for l in &labels {
        let _ = writeln!(svg, "{l}");
    }
    let _ = writeln!(svg, "</g>");
    let _ = writeln!(
        svg,
        "<!-- layout: {} columns, crossings between adjacent columns {} (first order {}) -->",
        layers.count, order.crossings, order.initial_crossings
    );
    svg.push_str("</svg>\n");
    Ok(svg)
}
