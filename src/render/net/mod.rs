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
//! The links chosen between the same two nodes share one arrow, of the
//! strongest kind among them (best, intended, explore): the path's link if
//! it is one of them, else the one whose outcome there is most probable
//! (ties: lower index); its label counts the others (`+k`).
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

mod draw;

use super::layered::{self, Item};
use super::CHAR_W;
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
/// Narrowest page, px (the legend's longest line fits).
const MIN_PAGE_W: f64 = 1250.0;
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
        Region::Mouth(h) => format!("at hole {h}'s mouth"),
    }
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

/// A net laid out: everything its SVG is written from.
struct Laid<'a> {
    net: &'a Net,
    best: Option<&'a BestPath>,
    layers: layered::Layers,
    /// Crossings of the order kept and of the first order.
    crossings: [usize; 2],
    arrows: Vec<Arrow>,
    /// Hole names, sorted (for fills).
    holes: Vec<String>,
    boxes: Vec<NodeBox>,
    /// Node boxes on the page: [x0, y0, x1, y1].
    rect: Vec<[f64; 4]>,
    /// Each arrow's Bézier pieces.
    geometry: Vec<Vec<[[f64; 2]; 4]>>,
    /// Page size.
    page: [f64; 2],
}

/// Legend rows and their spacing, px.
const LEGEND_ROWS: usize = 8;
const LEGEND_ROW_H: f64 = 17.0;
/// Top of the legend, px.
const LEGEND_TOP: f64 = MARGIN + 22.0;

impl Laid<'_> {
    fn fill(&self, r: &Region) -> &'static str {
        match r {
            // A mouth is open space, named apart in the node's text.
            Region::Open | Region::Mouth(_) => FILLS[0],
            Region::InHole(h) => {
                FILLS[1 + self.holes.iter().position(|x| x == h).unwrap_or(0) % (FILLS.len() - 1)]
            }
        }
    }
}

fn node_box(net: &Net, i: usize, reachable: bool) -> NodeBox {
    let node = &net.nodes[i];
    let mut lines = wrap_situation(&node.situation);
    let mut info = format!("#{i} · {}", region_text(&node.region));
    for (mark, on) in [(" · start", i == net.start), (" · goal", node.goal), (" · not reached", !reachable)]
    {
        if on {
            info.push_str(mark);
        }
    }
    lines.push(info);
    let chars = lines.iter().map(|l| l.chars().count()).max().unwrap_or(1);
    NodeBox { w: chars as f64 * CHAR_W + 14.0, h: lines.len() as f64 * LINE_H + 8.0, lines }
}

/// Lays `net` out (see the module docs).
fn lay_out<'a>(net: &'a Net, best: Option<&'a BestPath>) -> Laid<'a> {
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
    let mut holes: Vec<String> = net
        .nodes
        .iter()
        .filter_map(|n| match &n.region {
            Region::InHole(h) => Some(h.clone()),
            Region::Open | Region::Mouth(_) => None,
        })
        .collect();
    holes.sort_unstable();
    holes.dedup();
    let boxes: Vec<NodeBox> = (0..n).map(|i| node_box(net, i, layers.reachable[i])).collect();

    // Columns, then heights in them.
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
    let height = |it: Item| match it {
        Item::Node(i) => boxes[i].h,
        Item::Dummy(_) => PASS_H,
    };
    let ys = layered::place(&order, &height, ROW_GAP);
    let top = LEGEND_TOP + LEGEND_ROWS as f64 * LEGEND_ROW_H + 16.0;
    let mut rect = vec![[0.0; 4]; n];
    // Where each arrow passes columns: (column, height).
    let mut passes = vec![Vec::new(); edges.len()];
    for (l, row) in order.rows.iter().enumerate() {
        for (k, &it) in row.iter().enumerate() {
            let y = top + ys[l][k];
            match it {
                Item::Node(i) => {
                    let b = &boxes[i];
                    let x0 = col_x[l] + (col_w[l] - b.w) / 2.0;
                    rect[i] = [x0, y - b.h / 2.0, x0 + b.w, y + b.h / 2.0];
                }
                Item::Dummy(e) => passes[e].push((l, y)),
            }
        }
    }
    // From source to target.
    for (e, a) in arrows.iter().enumerate() {
        if layers.layer[a.source] > layers.layer[a.target] {
            passes[e].reverse();
        }
    }
    let columns: Vec<[f64; 2]> = col_x.iter().zip(&col_w).map(|(x, w)| [*x, x + w]).collect();
    let geometry = routes(&arrows, &layers.layer, &rect, &passes, &columns);
    let page_w = (x - COL_GAP + MARGIN).max(MIN_PAGE_W).ceil();
    let page_h = (rect.iter().map(|r| r[3]).fold(top, f64::max) + MARGIN).ceil();
    Laid {
        net,
        best,
        layers,
        crossings: [order.crossings, order.initial_crossings],
        arrows,
        holes,
        boxes,
        rect,
        geometry,
        page: [page_w, page_h],
    }
}

/// The arrows' Bézier pieces, from the nodes' boxes `rect`, where they
/// pass columns (`passes`, source to target) and the columns' x ranges.
fn routes(
    arrows: &[Arrow],
    layer: &[usize],
    rect: &[[f64; 4]],
    passes: &[Vec<(usize, f64)>],
    columns: &[[f64; 2]],
) -> Vec<Vec<[[f64; 2]; 4]>> {
    let mid = |i: usize| (rect[i][1] + rect[i][3]) / 2.0;
    // Ports: arrows at each node's side (0 left, 1 right) spread over 60 %
    // of its height in the order of the heights they come from or go to.
    let mut ports: Vec<[Vec<(f64, usize, usize)>; 2]> = vec![[Vec::new(), Vec::new()]; rect.len()];
    for (e, a) in arrows.iter().enumerate() {
        let (s, t) = (a.source, a.target);
        if s == t {
            continue;
        }
        // The height of the first point after an end toward the other.
        let next = |to: usize, first: bool| {
            let p = if first { passes[e].first() } else { passes[e].last() };
            p.map_or(mid(to), |&(_, y)| y)
        };
        let (side_s, side_t) = match layer[s].cmp(&layer[t]) {
            std::cmp::Ordering::Less => (1, 0),
            std::cmp::Ordering::Greater => (0, 1),
            std::cmp::Ordering::Equal => (1, 1),
        };
        ports[s][side_s].push((next(t, true), e, 0));
        ports[t][side_t].push((next(s, false), e, 1));
    }
    let mut end_y = vec![[0.0f64; 2]; arrows.len()];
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
    arrows
        .iter()
        .enumerate()
        .map(|(e, a)| {
            let (s, t) = (a.source, a.target);
            let (rs, rt) = (rect[s], rect[t]);
            if s == t {
                // A loop on the node's top.
                let (x, y) = (rs[2] - 30.0, rs[1]);
                return vec![[[x, y], [x, y - 12.0], [x + 16.0, y - 12.0], [x + 16.0, y]]];
            }
            let (ls, lt) = (layer[s], layer[t]);
            if ls == lt {
                // Bowing out to the column's right.
                let (ys, yt) = (end_y[e][0], end_y[e][1]);
                let x = rs[2].max(rt[2]) + (20.0 + 0.15 * (ys - yt).abs()).min(70.0);
                return vec![[[rs[2], ys], [x, ys], [x, yt], [rt[2], yt]]];
            }
            let forward = ls < lt;
            let mut pts = vec![[if forward { rs[2] } else { rs[0] }, end_y[e][0]]];
            for &(l, y) in &passes[e] {
                let [x0, x1] = columns[l];
                let (a, b) = if forward { (x0, x1) } else { (x1, x0) };
                pts.push([a, y]);
                pts.push([b, y]);
            }
            pts.push([if forward { rt[0] } else { rt[2] }, end_y[e][1]]);
            pieces(&pts)
        })
        .collect()
}

/// The net as an SVG document (see the module docs for the layout and
/// what is drawn); `best` is the path to highlight, normally
/// [`best_path`](crate::net::path::best_path)'s.
pub fn net_svg(net: &Net, best: Option<&BestPath>) -> Result<String, NetSvgError> {
    check(net, best)?;
    let d = lay_out(net, best);
    Ok(draw::svg(&d))
}
