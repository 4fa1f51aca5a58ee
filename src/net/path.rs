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
    /// The product of the steps' fractions of particles (the path is chosen
    /// by [`step_estimate`], reported by fractions).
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

/// The fraction of link `l`'s particles that reached a goal node, and the
/// goal node most of them reached (None: none did). A link's goal outcomes
/// are one success however the goal's situation varies: the task asks
/// for the goal, not for one of its situations.
pub fn goal_outcome(net: &Net, l: &super::Link) -> Option<(usize, usize)> {
    let goals = l.outcomes.iter().filter(|o| net.nodes[o.target].goal && o.count > 0);
    let count = goals.clone().map(|o| o.count).sum();
    goals.max_by_key(|o| (o.count, std::cmp::Reverse(o.target))).map(|o| (count, o.target))
}

/// What a path step counts as its probability when paths are compared:
/// the lower bound of the one-sigma Wilson interval of `count` of
/// `trials`, not the bare fraction. Among hundreds of paths the one whose
/// few particles happened to do best would win on fractions (the winner's
/// curse); the bound charges a step for how few particles it rests on.
pub fn step_estimate(count: usize, trials: usize) -> f64 {
    crate::exec::wilson_interval(count, trials, 1.0).0.max(f64::MIN_POSITIVE)
}

/// The most reliable path from the start to a goal node (None: no goal
/// node is reachable along links that ever succeeded). A step into the
/// goal counts every goal node its link reached ([`goal_outcome`]).
pub fn best_path(net: &Net) -> Option<BestPath> {
    let n = net.nodes.len();
    // Node n stands for "any goal node".
    let goal = n;
    let mut cost = vec![f64::INFINITY; n + 1];
    let mut via: Vec<Option<(usize, usize, usize)>> = vec![None; n + 1];
    let mut heap = BinaryHeap::new();
    cost[net.start] = 0.0;
    heap.push(Entry(0.0, net.start));
    while let Some(Entry(c, u)) = heap.pop() {
        if c > cost[u] || u == goal {
            continue;
        }
        for (i, l) in net.links.iter().enumerate().filter(|(_, l)| l.source == u) {
            let steps = l
                .outcomes
                .iter()
                .filter(|o| o.target != u && o.count > 0 && !net.nodes[o.target].goal)
                .map(|o| (o.target, o.count, o.target))
                .chain(goal_outcome(net, l).map(|(count, node)| (goal, count, node)));
            for (to, count, node) in steps {
                let nc = c - step_estimate(count, l.trials).ln();
                if nc < cost[to] {
                    cost[to] = nc;
                    via[to] = Some((i, count, node));
                    heap.push(Entry(nc, to));
                }
            }
        }
    }
    if !cost[goal].is_finite() {
        return None;
    }
    let (mut links, mut nodes, mut counts) = (Vec::new(), Vec::new(), Vec::new());
    let mut at = goal;
    while let Some((i, count, node)) = via[at] {
        links.push(i);
        nodes.push(node);
        counts.push(count);
        at = net.links[i].source;
    }
    nodes.push(net.start);
    links.reverse();
    nodes.reverse();
    counts.reverse();
    let (lo, hi, success) = links.iter().zip(&counts).fold((1.0, 1.0, 1.0), |(lo, hi, p), (&i, &k)| {
        let trials = net.links[i].trials;
        let (a, b) = crate::exec::wilson_interval(k, trials, 1.96);
        (lo * a, hi * b, p * k as f64 / trials as f64)
    });
    Some(BestPath { links, nodes, success, interval: [lo, hi] })
}

/// The program steps of link `link` followed to node `target`: its motion
/// and the press after it, each with `target`'s situation.
pub fn link_steps(net: &Net, link: usize, target: usize) -> Vec<ProgramStep> {
    let l = &net.links[link];
    let situation = &net.nodes[target].situation;
    let motion = ProgramStep { situation: situation.clone(), aim: l.aim.clone(), ..l.step.clone() };
    std::iter::once(motion)
        .chain(l.press.iter().map(|p| ProgramStep { situation: situation.clone(), ..p.clone() }))
        .collect()
}

/// The path as a program for `scene`'s task: the start's `nop`, the links'
/// steps, `open`.
pub fn to_program(net: &Net, scene: &Scene, path: &BestPath) -> Option<Program> {
    let task = scene.task(&net.header.task)?;
    let start = &net.nodes[net.start];
    let mut steps = vec![ProgramStep::still(Command::Nop, start.situation.clone(), None)];
    for (&i, &t) in path.links.iter().zip(&path.nodes[1..]) {
        steps.extend(link_steps(net, i, t));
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
