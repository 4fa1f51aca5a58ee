//! `dlonet demo [--quick] [--seeds N] [--level X] [-o DIR] [--json]`: the
//! whole system on paper_block ([`crate::report::demo`]): the same
//! perturbed worlds run open loop (the taught programs
//! `scenes/paper_block/program_{a,b}.json`) and closed loop (the shipped
//! nets `nets/paper_block-{A,B}.net.json`), a side-by-side table on stdout,
//! and the report with every run in `DIR/report.html` (the traces beside
//! it in `DIR/traces/`). Paths are relative to the working directory: run
//! it in the repository's root.
//!
//! `--quick` runs task B in 8 worlds (about 10 s here); without
//! it, tasks A and B in 12 worlds each.

use std::path::{Path, PathBuf};

use super::CliError;
use crate::report::demo::{demo_table, outcome, run_demo, DemoRow, DemoTask};
use crate::report::report_html;

/// Arguments of `dlonet demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Task B in 8 worlds only.
    #[arg(long)]
    pub quick: bool,
    /// Worlds per task (default 8 with --quick, else 12).
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Uncertainty level X of the worlds.
    #[arg(long, default_value_t = 1.0)]
    pub level: f64,
    /// The folder to write the report and the traces to.
    #[arg(short, long, default_value = "demo")]
    pub output: PathBuf,
    /// Print JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

fn task(name: &str) -> DemoTask {
    DemoTask {
        task: name.to_string(),
        program: PathBuf::from(format!("scenes/paper_block/program_{}.json", name.to_lowercase())),
        net: PathBuf::from(format!("nets/paper_block-{name}.net.json")),
    }
}

/// The two runs shown first: the first world where the open loop fails
/// and the closed loop succeeds, else the first world.
fn initial(rows: &[DemoRow]) -> [usize; 2] {
    let i = rows.iter().position(|r| !r.open_loop.end.success && r.closed_loop.end.success).unwrap_or(0);
    [2 * i, 2 * i + 1]
}

/// Runs `dlonet demo`.
pub fn run(args: DemoArgs) -> Result<(), CliError> {
    let scene = Path::new("scenes/paper_block");
    let tasks: Vec<DemoTask> = if args.quick { vec![task("B")] } else { vec![task("A"), task("B")] };
    let n = args.seeds.unwrap_or(if args.quick { 8 } else { 12 });
    let seeds: Vec<u64> = (0..n).collect();
    let source = super::exec::scene_at_level(scene, args.level)?;
    let traces_dir = args.output.join("traces");
    let clock = std::time::Instant::now();
    let rows = run_demo(scene, &tasks, args.level, &seeds, &traces_dir)?;
    std::fs::create_dir_all(&traces_dir)
        .map_err(|source| CliError::Output { path: traces_dir.display().to_string(), source })?;
    let mut traces = Vec::new();
    for r in &rows {
        for (name, text) in DemoRow::names(&r.task, r.seed).iter().zip(&r.texts) {
            super::write_output(&traces_dir.join(name), text)?;
        }
        traces.push(r.open_loop.clone());
        traces.push(r.closed_loop.clone());
    }
    let title = "dlonet demo: paper_block, open loop against closed loop";
    let html = report_html(title, source.nominal(), &traces, initial(&rows), None);
    let report = args.output.join("report.html");
    super::write_output(&report, &html)?;
    let seconds = clock.elapsed().as_secs_f64();
    if args.json {
        let runs: Vec<_> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "task": r.task, "seed": r.seed,
                    "open_loop": {"success": r.open_loop.end.success, "outcome": outcome(&r.open_loop)},
                    "closed_loop": {"success": r.closed_loop.end.success, "outcome": outcome(&r.closed_loop)},
                })
            })
            .collect();
        let v = serde_json::json!({
            "report": report.display().to_string(), "bytes": html.len(), "level": args.level,
            "rows": runs, "seconds": seconds,
        });
        outln!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else {
        out!("{}", demo_table(&rows, args.level));
        outln!(
            "report: {} ({} kB, {} runs; open it in a browser, it needs no network)",
            report.display(),
            html.len().div_ceil(1024),
            traces.len()
        );
        outln!("traces: {}/ (dlonet report TRACE... makes a report of any of them)", traces_dir.display());
        outln!("finished in {seconds:.1} s");
    }
    Ok(())
}
