//! The demo (`dlonet demo`): on paper_block, the same perturbed worlds run
//! open loop (the taught program) and closed loop (the shipped net), side
//! by side, with every run traced for the report.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::load::{parse_trace, Trace};
use super::runs::{traced_closed_loop, traced_open_loop};
use super::ReportError;
use crate::exec::{ExecOptions, SceneSource};
use crate::navigate::{Navigator, RunOptions};
use crate::pbd::Program;

/// Why the demo cannot run.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// The scene, a program or a net cannot be used (bad input).
    #[error("{0}")]
    Input(String),
    /// A run failed to simulate (not a task failure: an error).
    #[error("{0}")]
    Run(String),
    /// A trace the demo wrote does not read back (a bug).
    #[error(transparent)]
    Trace(#[from] Box<ReportError>),
}

impl DemoError {
    /// Whether the error is the input's (exit status 2) rather than a run's.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, DemoError::Run(_))
    }
}

/// One task of the demo: its program and its net.
#[derive(Clone, Debug)]
pub struct DemoTask {
    /// The task's name.
    pub task: String,
    /// The open-loop program file.
    pub program: PathBuf,
    /// The net file.
    pub net: PathBuf,
}

/// One world run both ways.
#[derive(Clone, Debug)]
pub struct DemoRow {
    /// The task.
    pub task: String,
    /// The world's seed.
    pub seed: u64,
    /// The open-loop run's trace.
    pub open_loop: Trace,
    /// The closed-loop run's trace.
    pub closed_loop: Trace,
    /// The traces' text, open loop then closed loop.
    pub texts: [String; 2],
}

impl DemoRow {
    /// The file names of the row's traces (open loop, closed loop).
    pub fn names(task: &str, seed: u64) -> [String; 2] {
        ["open_loop", "closed_loop"].map(|s| format!("{task}-{s}-seed{seed}.jsonl"))
    }
}

/// Runs every task in the worlds of (`level`, seed) for each of `seeds`
/// of the scene at `scene` both ways, in parallel over seeds (each run a
/// function of its seed). The traces are named as files in `trace_dir`
/// ([`DemoRow::names`]), where the caller may write them.
pub fn run_demo(
    scene: &Path,
    tasks: &[DemoTask],
    level: f64,
    seeds: &[u64],
    trace_dir: &Path,
) -> Result<Vec<DemoRow>, DemoError> {
    let scene_file = scene.display().to_string();
    let source = SceneSource::load(scene).map_err(|e| DemoError::Input(e.to_string()))?;
    let mut rows = Vec::new();
    for t in tasks {
        let program_file = t.program.display().to_string();
        let program = Program::load(&t.program).map_err(|e| DemoError::Input(e.to_string()))?;
        crate::exec::check_program(source.nominal(), &program, &program_file, Some(&t.task))
            .map_err(|e| DemoError::Input(e.to_string()))?;
        let net =
            crate::net::load(&t.net, Some(source.nominal())).map_err(|e| DemoError::Input(e.to_string()))?;
        if net.header.task != t.task {
            return Err(DemoError::Input(format!(
                "{}: header.task: {:?}, expected {:?}",
                t.net.display(),
                net.header.task,
                t.task
            )));
        }
        let net_file = t.net.display().to_string();
        let nav = Navigator::new(&net, None);
        let (ol_opts, cl_opts) = (ExecOptions::default(), RunOptions::default());
        let pairs: Vec<Result<(String, String), DemoError>> = seeds
            .par_iter()
            .map(|&seed| {
                let (_, ol) =
                    traced_open_loop(&source, &scene_file, &program, &program_file, level, seed, &ol_opts)
                        .map_err(|e| DemoError::Run(format!("open loop, seed {seed}: {e}")))?;
                let (_, cl) =
                    traced_closed_loop(&source, &scene_file, &nav, &net_file, level, seed, &cl_opts)
                        .map_err(|e| DemoError::Run(format!("closed loop, seed {seed}: {e}")))?;
                Ok((ol, cl))
            })
            .collect();
        for (&seed, pair) in seeds.iter().zip(pairs) {
            let (ol, cl) = pair?;
            let [a, b] = DemoRow::names(&t.task, seed).map(|n| trace_dir.join(n).display().to_string());
            rows.push(DemoRow {
                task: t.task.clone(),
                seed,
                open_loop: parse_trace(&ol, &a).map_err(Box::new)?,
                closed_loop: parse_trace(&cl, &b).map_err(Box::new)?,
                texts: [ol, cl],
            });
        }
    }
    Ok(rows)
}

/// A run's outcome in a few words.
pub fn outcome(t: &Trace) -> String {
    let n = t.steps.len();
    let recoveries = t.steps.iter().filter(|s| s.kind == "recovery").count();
    let extra = match recoveries {
        0 => String::new(),
        1 => ", 1 recovery".to_string(),
        n => format!(", {n} recoveries"),
    };
    match (&t.end.failure, t.end.success) {
        (_, true) => format!("success ({n} steps{extra})"),
        (Some(f), false) => {
            let cause = f.split(':').next().unwrap_or(f);
            format!("failure: {cause} ({n} steps{extra})")
        }
        (None, false) => format!("failure ({n} steps)"),
    }
}

/// The side-by-side table of `rows`, for people.
pub fn demo_table(rows: &[DemoRow], level: f64) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let mut tasks: Vec<&str> = rows.iter().map(|r| r.task.as_str()).collect();
    tasks.dedup();
    for task in tasks {
        let of_task: Vec<&DemoRow> = rows.iter().filter(|r| r.task == task).collect();
        let first = &of_task[0];
        let _ = writeln!(
            o,
            "task {task}, level {level}: the same perturbed worlds, open loop ({}) against closed loop ({})",
            first.open_loop.header.driver, first.closed_loop.header.driver
        );
        let _ = writeln!(o, "  {:>5}  {:<44} closed loop", "seed", "open loop");
        for r in &of_task {
            let _ = writeln!(o, "  {:>5}  {:<44} {}", r.seed, outcome(&r.open_loop), outcome(&r.closed_loop));
        }
        let wins = |f: &dyn Fn(&DemoRow) -> bool| of_task.iter().filter(|r| f(r)).count();
        let (ol, cl) = (wins(&|r| r.open_loop.end.success), wins(&|r| r.closed_loop.end.success));
        let n = of_task.len();
        let open = format!("{ol}/{n} succeed");
        let _ = writeln!(o, "  {:>5}  {open:<44} {cl}/{n} succeed\n", "total");
    }
    o
}
