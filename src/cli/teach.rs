//! `dlonet teach SCENE DEMO.csv [--task T] [-o PROGRAM.json] [--json]
//! [--listing FILE]`: a demonstration to a task program (DESIGN §8, the
//! paper's Fig. 7).
//!
//! Prints the program as a table with Fig. 7's columns, or with `--json`
//! the program's JSON (the format `-o` writes, `steps[]` at the top) with a
//! `teach` object besides: the mistakes filtered, the hand's rests, the
//! transfers sized, the replay's problems and whether the goal holds after
//! it, and the simulator's work (`increments`, `newton_iterations`, `snaps`)
//! for the whole run, per stage and per step of the replay. `--listing`
//! writes the program as plain robot-language text, one command a line.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::json;

use super::CliError;
use crate::pbd::teach::world_for;
use crate::pbd::{teach, Command, Demonstration, Program, Taught, TeachError, TeachSettings};
use crate::scene::Scene;
use crate::skills::{SimCounts, Slope};

/// Arguments of `dlonet teach`.
#[derive(Debug, clap::Args)]
pub struct TeachArgs {
    /// The scene file (TOML), or a folder holding its scene.toml.
    pub scene: PathBuf,
    /// The demonstration (CSV: t,x,y,z,qw,qx,qy,qz).
    pub demo: PathBuf,
    /// The scene's task demonstrated; by default the one whose start
    /// position is nearest the demonstration's first pose.
    #[arg(long)]
    pub task: Option<String>,
    /// Write the program (JSON) here.
    #[arg(short = 'o', long = "output", value_name = "PROGRAM")]
    pub output: Option<PathBuf>,
    /// Print JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also write the program as a robot-language listing to this file.
    #[arg(long, value_name = "FILE")]
    pub listing: Option<PathBuf>,
}

/// A task start farther than this from the demonstration's first pose is not its task, m.
const TASK_MATCH_M: f64 = 0.05;

/// Runs `dlonet teach`.
pub fn run(args: TeachArgs) -> Result<(), CliError> {
    let scene = Scene::load(&args.scene)?;
    let demo = Demonstration::load(&args.demo)?;
    let first = demo.samples[0].pose;
    let names = || scene.tasks().iter().map(|t| t.name.clone()).collect::<Vec<_>>().join(", ");
    let task = match &args.task {
        Some(name) => scene.task(name).cloned().ok_or_else(|| TeachError::NoTask {
            file: scene.file().to_string(),
            task: name.clone(),
            available: names(),
        })?,
        None => {
            let nearest = scene
                .tasks()
                .iter()
                .map(|t| (t, (t.start.translation.vector - first.translation.vector).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match nearest {
                Some((t, d)) if d <= TASK_MATCH_M => t.clone(),
                _ => {
                    return Err(
                        TeachError::WhichTask { file: scene.file().to_string(), available: names() }.into()
                    )
                }
            }
        }
    };
    let settings = TeachSettings::new(scene.cable(), task.grip.distance);
    let mut world = world_for(scene, &task, &first)?;
    let taught = teach(&mut world, &task, &demo, &settings)?;
    let program = &taught.program;
    if let Some(path) = &args.output {
        program.save(path).map_err(|source| CliError::Write { path: path.display().to_string(), source })?;
    }
    if let Some(path) = &args.listing {
        let text = listing(program, &demo.file);
        crate::io::write_atomic(path, text.as_bytes())
            .map_err(|source| CliError::Write { path: path.display().to_string(), source })?;
    }
    if !taught.demonstration_reaches_goal() {
        eprintln!(
            "warning: {}: the demonstration itself does not reach the goal of task {}",
            demo.file, task.name
        );
    }
    for p in taught.replay_problems() {
        eprintln!("warning: replay in the nominal world: {p}");
    }
    for p in taught.replay_incidental() {
        eprintln!("note: replay in the nominal world, incidental contacts only: {p}");
    }
    if !taught.goal_reached() {
        eprintln!("warning: replay in the nominal world: goal of task {} not reached", task.name);
    }
    if args.json {
        let mut v = serde_json::to_value(program).map_err(|e| CliError::Solver { what: e.to_string() })?;
        v["teach"] = teach_json(&taught);
        outln!("{}", serde_json::to_string_pretty(&v).map_err(|e| CliError::Solver { what: e.to_string() })?);
    } else {
        out!("{}", table(&taught, &demo.file));
    }
    Ok(())
}

fn counts_json(c: &SimCounts) -> serde_json::Value {
    json!({"increments": c.increments, "newton_iterations": c.newton_iterations, "snaps": c.snaps})
}

fn teach_json(t: &Taught) -> serde_json::Value {
    let line = |i: usize| t.trace.records[i].line;
    let total = t.counts.total();
    json!({
        "mistakes": t.mistakes().iter().map(|m| json!({
            "first_line": m.lines.0, "last_line": m.lines.1, "situation": m.situation,
            "kind": m.kind.as_str(), "duration_s": m.duration_s, "force_n": m.force_n, "motion_m": m.motion_m,
        })).collect::<Vec<_>>(),
        "rests": t.pieces.rests.iter().map(|r| json!({"first_line": line(r.first), "last_line": line(r.last)})).collect::<Vec<_>>(),
        "transfers": t.transfers.iter().map(|x| json!({
            "step": x.step, "distance_m": x.distance, "force_n": x.force, "limit": x.limit.as_str(),
        })).collect::<Vec<_>>(),
        "replay_problems": t.replay_problems(),
        "replay_incidental": t.replay_incidental(),
        "goal_reached": t.goal_reached(),
        "demonstration_reaches_goal": t.demonstration_reaches_goal(),
        "increments": total.increments,
        "newton_iterations": total.newton_iterations,
        "snaps": total.snaps,
        "stages": {
            "trace": counts_json(&t.counts.trace),
            "sizing": counts_json(&t.counts.sizing),
            "replay": counts_json(&t.counts.replay),
        },
        "steps": t.replay.records.iter().map(|r| json!({
            "step": r.index, "status": r.status, "observed_situation": r.observed_situation,
            "increments": r.counts.increments, "newton_iterations": r.counts.newton_iterations, "snaps": r.counts.snaps,
        })).collect::<Vec<_>>(),
    })
}

/// The motion parameter column of Fig. 7.
fn motion_parameter(s: &crate::pbd::ProgramStep) -> String {
    if s.command != Command::Move {
        return "-".into();
    }
    let mut out = format!("Direction is {}", s.direction_words);
    if s.fixed_distance_m.is_none() {
        let _ = write!(out, ", {:.0}-{:.0} mm", s.min_distance_m * 1e3, s.max_distance_m * 1e3);
    }
    let _ = write!(out, "; Orientation {}", s.orientation_words);
    out
}

/// The program as Fig. 7's table.
pub fn table(t: &Taught, demo: &str) -> String {
    let p = &t.program;
    let mut out = format!("program for {} task {} from {demo}\n\n", p.scene, p.task);
    let rows: Vec<[String; 4]> = p
        .steps
        .iter()
        .map(|s| {
            let command = match s.command {
                Command::Move => "move",
                Command::Nop => "nop",
                Command::Open => "open",
            };
            // Fig. 7 leaves the transition of a nop blank: the move before it made it.
            let transition = match (s.command, s.transition) {
                (Command::Move, Some(c)) => c.as_str().replace('_', " "),
                _ => String::new(),
            };
            [command.to_string(), motion_parameter(s), s.situation.clone(), transition]
        })
        .collect();
    let head = ["robot command", "motion parameter", "contact situation", "transition/skill"];
    let width =
        |k: usize| rows.iter().map(|r| r[k].chars().count()).chain([head[k].len()]).max().unwrap_or(0);
    let w = [width(0), width(1), width(2), width(3)];
    let line = |r: &[String; 4]| {
        let pad = |s: &str, n: usize| format!("{s}{}", " ".repeat(n.saturating_sub(s.chars().count())));
        format!("{}  {}  {}  {}\n", pad(&r[0], w[0]), pad(&r[1], w[1]), pad(&r[2], w[2]), r[3])
            .trim_end()
            .to_string()
            + "\n"
    };
    out += &line(&head.map(String::from));
    for r in &rows {
        out += &line(r);
    }
    out.push('\n');
    for m in t.mistakes() {
        let (a, b) = m.lines;
        let _ = writeln!(
            out,
            "filtered ({}): {} at lines {a}-{b}, {:.2} s, {:.3} N, {:.1} mm of motion",
            m.kind.as_str(),
            m.situation,
            m.duration_s,
            m.force_n,
            m.motion_m * 1e3
        );
    }
    for x in &t.transfers {
        let _ = writeln!(
            out,
            "transfer of step {}: {:.0} mm, contact force {:.2} N ({})",
            x.step,
            x.distance * 1e3,
            x.force,
            x.limit.as_str()
        );
    }
    let _ = writeln!(
        out,
        "replay in the nominal world: goal {}",
        if t.goal_reached() { "reached" } else { "NOT reached" }
    );
    let c = &t.counts;
    let total = c.total();
    let _ = writeln!(
        out,
        "simulation: {} increments, {} Newton iterations, {} snaps (trace {}/{}/{}, sizing {}/{}/{}, replay {}/{}/{})",
        total.increments,
        total.newton_iterations,
        total.snaps,
        c.trace.increments,
        c.trace.newton_iterations,
        c.trace.snaps,
        c.sizing.increments,
        c.sizing.newton_iterations,
        c.sizing.snaps,
        c.replay.increments,
        c.replay.newton_iterations,
        c.replay.snaps
    );
    out
}

/// The program as plain robot-language text, one command a line.
pub fn listing(p: &Program, demo: &str) -> String {
    let v = |a: &[f64]| a.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(" ");
    let mut out = format!(
        "; dlonet program: scene {}, task {}, from {demo}\n; START POS {} QUAT {} GRIP {} {:.4}\n",
        p.scene,
        p.task,
        v(&p.start.position),
        v(&p.start.quaternion),
        match p.grip.end {
            crate::dlo::CableEnd::Start => "V_S",
            crate::dlo::CableEnd::End => "V_E",
        },
        p.grip.distance
    );
    for (i, s) in p.steps.iter().enumerate() {
        let situation = s.situation.replace(" ∧ ", " & ");
        let line = match s.command {
            Command::Nop => format!("NOP ; {situation}"),
            Command::Open => "OPEN".to_string(),
            Command::Move => {
                let mut m = match s.fixed_distance_m {
                    Some(d) => format!("MOVE_FIXED DIR {} DIST {d:.4}", v(&s.direction)),
                    None => format!(
                        "MOVE_GUARDED DIR {} MIN {:.4} MAX {:.4}",
                        v(&s.direction),
                        s.min_distance_m,
                        s.max_distance_m
                    ),
                };
                match s.slope {
                    Slope::None => {}
                    Slope::Degrees(a) => {
                        let _ = write!(m, " SLOPE {a:.1}");
                    }
                    Slope::FollowFace => m.push_str(" SLOPE FOLLOW_FACE"),
                }
                if let Some(q) = &s.orientation {
                    let _ = write!(m, " ORIENT {}", v(q));
                }
                if s.fixed_distance_m.is_none() {
                    let _ = write!(m, " UNTIL \"{situation}\"");
                }
                let class = s.transition.map_or("", |c| c.as_str());
                format!("{m} ; {class}")
            }
        };
        let _ = writeln!(out, "{line} ; step {i}");
    }
    out
}
