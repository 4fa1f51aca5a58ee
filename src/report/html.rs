//! The page: the data as JSON (the scene, the runs' steps, the sweep's
//! plot, table and failure causes) embedded with the viewer's script and
//! style into one HTML file that needs nothing else.

use std::fmt::Write;

use serde::Serialize;

use super::load::Trace;
use super::scene::SceneView;
use crate::contact::{ContactSituation, TransitionClass};
use crate::exec::trace::TraceBelief;
use crate::pbd::PoseRecord;

const SCRIPT: &str = include_str!("viewer.js");
const STYLE: &str = include_str!("viewer.css");

/// One step as the page shows it.
#[derive(Clone, Debug, Serialize)]
pub struct StepView {
    /// `link`, `recovery` or the program command.
    pub kind: String,
    /// The motion in words.
    pub motion: String,
    /// How it ended.
    pub status: String,
    /// The situation after it (gripper to manipulated end), paper notation.
    pub situation: String,
    /// The program's expected situation (open loop).
    pub expected: Option<String>,
    /// The class of the transition into this step's situation.
    pub transition: Option<String>,
    /// The cable's nodes, x y z each, m (rounded to 10 um).
    pub cable: Vec<f64>,
    /// The gripper's position, m.
    pub gripper: [f64; 3],
    /// The wrench read: force N, torque N m.
    pub wrench: [f64; 6],
    /// The belief's most likely nodes (closed loop).
    pub belief: Vec<TraceBelief>,
    /// The belief's mass outside the net (closed loop).
    pub outside: Option<f64>,
}

/// One run as the page shows it.
#[derive(Clone, Debug, Serialize)]
pub struct RunView {
    /// A one-line title: strategy, task, level, seed.
    pub title: String,
    /// The trace file.
    pub file: String,
    /// `open_loop` or `closed_loop`.
    pub strategy: String,
    /// Whether the goal held at the end.
    pub success: bool,
    /// Why not.
    pub failure: Option<String>,
    /// The situation at the end.
    pub final_situation: String,
    /// The environment's pose in this run's world.
    pub environment: PoseRecord,
    /// The steps.
    pub steps: Vec<StepView>,
}

fn r(x: f64) -> f64 {
    (x * 1e5).round() / 1e5
}

/// The transition class from `from` to `to` (paper or ASCII notation),
/// None when either does not parse.
fn transition(from: &str, to: &str) -> Option<String> {
    let a = from.parse::<ContactSituation>().ok()?;
    let b = to.parse::<ContactSituation>().ok()?;
    Some(TransitionClass::between(&a, &b, &[]).as_str().to_string())
}

impl RunView {
    /// The view of `trace`.
    pub fn of(trace: &Trace) -> Self {
        let h = &trace.header;
        let strategy = h.strategy.replace('_', " ");
        let title = format!("{strategy}, task {}, level {}, seed {}", h.task, h.level, h.seed);
        let mut before: Option<&str> = None;
        let steps = trace
            .steps
            .iter()
            .map(|s| {
                let derived = before.and_then(|b| transition(b, &s.true_situation));
                before = Some(&s.true_situation);
                StepView {
                    kind: s.kind.clone(),
                    motion: s.motion.clone(),
                    status: s.status.clone(),
                    situation: s.true_situation.clone(),
                    expected: s.expected_situation.clone(),
                    transition: s.transition.clone().or(derived),
                    cable: s.cable_nodes.iter().flat_map(|p| p.map(r)).collect(),
                    gripper: s.gripper.position.map(r),
                    wrench: s.wrench,
                    belief: s.belief.clone(),
                    outside: s.outside,
                }
            })
            .collect();
        RunView {
            title,
            file: trace.file.clone(),
            strategy: h.strategy.clone(),
            success: trace.end.success,
            failure: trace.end.failure.clone(),
            final_situation: trace.end.final_situation.clone(),
            environment: h.environment,
            steps,
        }
    }
}

/// A sweep's part of the page.
#[derive(Clone, Debug)]
pub struct SweepPart {
    /// The plot, SVG.
    pub svg: String,
    /// The table as the sweep prints it.
    pub table: String,
    /// Per failure cause met: (strategy, level, cause, trials with it,
    /// index of the run shown for it).
    pub causes: Vec<(String, f64, String, usize, usize)>,
}

#[derive(Serialize)]
struct Data<'a> {
    title: &'a str,
    scene: &'a SceneView,
    runs: &'a [RunView],
    initial: [usize; 2],
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The whole page; its two panes show the runs `initial` at first.
pub fn page(
    title: &str,
    scene: &SceneView,
    runs: &[RunView],
    initial: [usize; 2],
    sweep: Option<&SweepPart>,
) -> String {
    // Inside <script>, "</" must not appear; in JSON it can only be in a
    // string, where "<\/" means the same.
    let data = serde_json::to_string(&Data { title, scene, runs, initial })
        .unwrap_or_default()
        .replace("</", "<\\/");
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{t}</title>\n<style>\n{STYLE}</style></head>\n<body>\n<header><h1>{t}</h1><span id=\"status\">loading</span><span id=\"pixels\"></span></header>\n",
        t = esc(title)
    );
    if let Some(s) = sweep {
        o.push_str("<section id=\"sweep\"><h2>Sweep</h2>\n");
        let svg = s.svg.trim_start();
        // Inline SVG in HTML takes no XML declaration.
        let svg =
            if svg.starts_with("<?xml") { svg.split_once("?>").map_or(svg, |(_, rest)| rest) } else { svg };
        o.push_str(svg);
        let _ = write!(o, "\n<pre>{}</pre>\n", esc(&s.table));
        o.push_str("<table><tr><th>strategy</th><th>level</th><th>failure cause</th><th>trials</th><th>one run</th></tr>\n");
        for (strategy, level, cause, count, run) in &s.causes {
            let _ = writeln!(
                o,
                "<tr><td>{}</td><td>{level}</td><td>{}</td><td>{count}</td><td><button data-run=\"{run}\">show</button> {}</td></tr>",
                esc(strategy),
                esc(cause),
                esc(&runs.get(*run).map_or(String::new(), |r| r.title.clone()))
            );
        }
        o.push_str("</table></section>\n");
    }
    o.push_str(concat!(
        "<div id=\"controls\"><button id=\"play\">play</button><input id=\"slider\" type=\"range\" min=\"0\" max=\"0\" value=\"0\">",
        "<span id=\"stepno\">step 0</span>",
        "<label><input id=\"show-edges\" type=\"checkbox\" checked> edge names</label>",
        "<label><input id=\"show-vertices\" type=\"checkbox\"> vertex names</label>",
        "<label><input id=\"follow\" type=\"checkbox\"> follow the gripper</label>",
        "<span class=\"hint\">drag to turn, wheel to zoom; the cable orange, V_S green, V_E blue, the gripper grey; holes red</span></div>\n",
        "<div id=\"panes\"></div>\n",
        "<template id=\"pane-template\"><div class=\"pane\"><div class=\"head\"><select></select> <span class=\"runinfo\"></span></div>",
        "<div class=\"body\"><div class=\"view\"><canvas class=\"gl\" width=\"520\" height=\"400\"></canvas>",
        "<canvas class=\"labels\" width=\"520\" height=\"400\"></canvas></div>",
        "<div class=\"side\"><div class=\"stepno\"></div><div class=\"label\">situation (gripper to end)</div><div class=\"situation\"></div>",
        "<div class=\"label\">transition</div><div class=\"transition\"></div><div class=\"label\">motion and stop</div><div class=\"motion\"></div>",
        "<div class=\"expected\"></div><div class=\"label\">belief</div><div class=\"belief\"></div>",
        "<div class=\"label\">gripper force over the steps</div><canvas class=\"wrench\" width=\"280\" height=\"110\"></canvas></div></div></div></template>\n",
    ));
    let _ = write!(o, "<script type=\"application/json\" id=\"data\">{data}</script>\n<script>\n{SCRIPT}</script>\n</body></html>\n");
    o
}
