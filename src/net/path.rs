//! The most reliable path of a net: from the start to a goal node, the
//! sequence of links and outcomes whose probabilities (the fraction of a
//! link's particles that reached that outcome's node) multiply to the most
//! (Dijkstra on -ln p), and that path as a program `exec` runs.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::Net;
use crate::pbd::{Command, PoseRecord, Program, ProgramStep, PROGRAM_FORMAT};
use crate::scene::Scene;

/// The most reliable path and its predicted success.
#[derive(Clone, Debug, PartialEq)]
pub struct BestPath {
    /// Link indices, in order.
    pub links: Vec<usize>,
    /// The nodes the path goes through, start to goal (one more than links).
    pub nodes: Vec<usize>,
    /// The product of the links' success rates.
    pub success: f64,
    /// The products of the outcomes' Wilson bounds: a conservative interval
    /// (each step's 95 % interval at once).
    pub interval: [f64; 2],
}

#[derive(PartialEq)]
struct Entry(f64, usize);

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        // A min-heap on cost; ties by node index for determinism.
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// The most reliable path from the start to a goal node (None: no goal
/// node is reachable along links that ever succeeded).
pub fn best_path(net: &Net) -> Option<BestPath> {
    let n = net.nodes.len();
    let mut cost = vec![f64::INFINITY; n];
    let mut via: Vec<Option<usize>> = vec![None; n];
    let mut heap = BinaryHeap::new();
    cost[net.start] = 0.0;
    heap.push(Entry(0.0, net.start));
    while let Some(Entry(c, u)) = heap.pop() {
        if c > cost[u] {
            continue;
        }
        for (i, l) in net.links.iter().enumerate().filter(|(_, l)| l.source == u) {
            for o in l.outcomes.iter().filter(|o| o.target != u && o.count > 0) {
                let nc = c - (o.count as f64 / l.trials as f64).ln();
                if nc < cost[o.target] {
                    cost[o.target] = nc;
                    via[o.target] = Some(i);
                    heap.push(Entry(nc, o.target));
                }
            }
        }
    }
    let goal = (0..n)
        .filter(|&i| net.nodes[i].goal && cost[i].is_finite())
        .min_by(|&a, &b| cost[a].total_cmp(&cost[b]))?;
    let mut links = Vec::new();
    let mut nodes = vec![goal];
    let mut at = goal;
    while let Some(i) = via[at] {
        links.push(i);
        at = net.links[i].source;
        nodes.push(at);
    }
    links.reverse();
    nodes.reverse();
    let (lo, hi) = links.iter().zip(&nodes[1..]).fold((1.0, 1.0), |(lo, hi), (&i, &t)| {
        let l = &net.links[i];
        let k = l.outcomes.iter().find(|o| o.target == t).map_or(0, |o| o.count);
        let (a, b) = crate::exec::wilson_interval(k, l.trials, 1.96);
        (lo * a, hi * b)
    });
    Some(BestPath { links, nodes, success: (-cost[goal]).exp(), interval: [lo, hi] })
}

/// The path as a program for `scene`'s task: the start's `nop`, the links'
/// steps, `open`.
pub fn to_program(net: &Net, scene: &Scene, path: &BestPath) -> Option<Program> {
    let task = scene.task(&net.header.task)?;
    let start = &net.nodes[net.start];
    let mut steps = vec![ProgramStep::still(Command::Nop, start.situation.clone(), None)];
    for (&i, &t) in path.links.iter().zip(&path.nodes[1..]) {
        let mut step = net.links[i].step.clone();
        step.situation = net.nodes[t].situation.clone();
        steps.push(step);
    }
    steps.push(ProgramStep::still(Command::Open, String::new(), None));
    Some(Program {
        format: PROGRAM_FORMAT,
        scene: net.header.scene.clone(),
        task: task.name.clone(),
        start: PoseRecord::from_isometry(&task.start),
        grip: task.grip,
        steps,
    })
}

/// The net in Graphviz's DOT language: nodes by situation (the start a
/// box, goal nodes doubled), links labelled with their motion, class and
/// particles reached out of trials, the most reliable path in bold.
pub fn to_dot(net: &Net, best: Option<&BestPath>) -> String {
    use std::fmt::Write;
    let on_path = |link: usize, target: usize| {
        best.is_some_and(|b| b.links.iter().zip(&b.nodes[1..]).any(|(&l, &t)| l == link && t == target))
    };
    let quote = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
    let mut o = String::from("digraph net {\n  rankdir=LR;\n  node [shape=ellipse, fontsize=10];\n");
    for (i, n) in net.nodes.iter().enumerate() {
        let shape = if i == net.start {
            "box"
        } else if n.goal {
            "doublecircle"
        } else {
            "ellipse"
        };
        let region = match &n.region {
            super::Region::Open => String::new(),
            super::Region::InHole(h) => format!("\\nin hole {h}"),
        };
        let _ = writeln!(o, "  n{i} [shape={shape}, label=\"{}{region}\"];", quote(&n.situation));
    }
    for (i, l) in net.links.iter().enumerate() {
        let class = l.class.map_or("-".to_string(), |c| format!("{c:?}").to_lowercase());
        for t in &l.outcomes {
            let bold = if on_path(i, t.target) { ", penwidth=3" } else { "" };
            let _ = writeln!(
                o,
                "  n{} -> n{} [label=\"{} {class} {}/{}\"{bold}];",
                l.source,
                t.target,
                quote(&l.step.direction_words),
                t.count,
                l.trials
            );
        }
    }
    o.push_str("}\n");
    o
}
