//! The most reliable path of a net: from the start to a goal node, the
//! sequence of links and outcomes whose probabilities (the fraction of a
//! link's particles that reached that outcome's node) multiply to the most
//! (along the ways in whose particles each node holds), and that path as a
//! program `exec` runs.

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
    /// Particles of each link that made its step (into the goal: every goal
    /// node together, see [`goal_outcome`]).
    pub counts: Vec<usize>,
    /// The product of the steps' fractions of particles (the path is chosen
    /// by [`step_estimate`], reported by fractions).
    pub success: f64,
    /// The products of the outcomes' Wilson bounds: a conservative interval
    /// (each step's 95 % interval at once).
    pub interval: [f64; 2],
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

/// One step of a path: the link, the node it reached, how many of the
/// link's particles reached it.
type PathStep = (usize, usize, usize);

/// The most reliable path from the start to a goal node (None: no goal
/// node is reachable along links that ever succeeded). A step into the
/// goal counts every goal node its link reached ([`goal_outcome`]).
///
/// A node's links were simulated from the particles of one way in, its
/// `via` link (`build`): only along that way do the states a path leaves
/// in a node match the states its next link was simulated from. So a path
/// is the chain of `via` links to a node, then one link into the goal; the
/// best is the one whose steps' [`step_estimate`]s multiply to the most.
pub fn best_path(net: &Net) -> Option<BestPath> {
    // The chain of (link, node) steps from the start to `node`; None when
    // the node was never reached along its own way in.
    let chain = |node: usize| -> Option<Vec<(usize, usize)>> {
        let mut steps = Vec::new();
        let mut at = node;
        while at != net.start {
            let l = net.nodes[at].via?;
            steps.push((l, at));
            at = net.links[l].source;
            if steps.len() > net.nodes.len() {
                return None;
            }
        }
        steps.reverse();
        Some(steps)
    };
    let count_to =
        |l: usize, t: usize| net.links[l].outcomes.iter().find(|o| o.target == t).map_or(0, |o| o.count);
    let mut best: Option<(f64, Vec<PathStep>)> = None;
    for (i, l) in net.links.iter().enumerate() {
        let Some((count, node)) = goal_outcome(net, l) else { continue };
        let Some(way) = chain(l.source) else { continue };
        let mut steps: Vec<PathStep> =
            way.into_iter().map(|(link, t)| (link, t, count_to(link, t))).collect();
        steps.push((i, node, count));
        let score: f64 =
            steps.iter().map(|&(link, _, k)| step_estimate(k, net.links[link].trials).ln()).sum();
        if best.as_ref().is_none_or(|(b, _)| score > *b) {
            best = Some((score, steps));
        }
    }
    let (_, steps) = best?;
    let links: Vec<usize> = steps.iter().map(|s| s.0).collect();
    let counts: Vec<usize> = steps.iter().map(|s| s.2).collect();
    let nodes: Vec<usize> = std::iter::once(net.start).chain(steps.iter().map(|s| s.1)).collect();
    let (lo, hi, success) = steps.iter().fold((1.0, 1.0, 1.0), |(lo, hi, p), &(i, _, k)| {
        let trials = net.links[i].trials;
        let (a, b) = crate::exec::wilson_interval(k, trials, 1.96);
        (lo * a, hi * b, p * k as f64 / trials as f64)
    });
    Some(BestPath { links, nodes, counts, success, interval: [lo, hi] })
}

/// The program step of link `link` followed to node `target`: its motion,
/// aimed as the net aimed it, with the press after it, `target`'s
/// situation expected at the end.
pub fn link_step(net: &Net, link: usize, target: usize) -> ProgramStep {
    let l = &net.links[link];
    ProgramStep {
        situation: net.nodes[target].situation.clone(),
        aim: l.aim.clone(),
        press: l.press.clone().map(Box::new),
        ..l.step.clone()
    }
}

/// The path as a program for `scene`'s task: the start's `nop`, the links'
/// steps, `open`.
pub fn to_program(net: &Net, scene: &Scene, path: &BestPath) -> Option<Program> {
    let task = scene.task(&net.header.task)?;
    let start = &net.nodes[net.start];
    let mut steps = vec![ProgramStep::still(Command::Nop, start.situation.clone(), None)];
    for (&i, &t) in path.links.iter().zip(&path.nodes[1..]) {
        steps.push(link_step(net, i, t));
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
            super::Region::Mouth(h) => format!("\\nat hole {h}'s mouth"),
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
