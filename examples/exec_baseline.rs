//! The open-loop baseline: each program run in N seeded perturbed worlds
//! per uncertainty level, success rates with Wilson 95 % intervals and the
//! failures by cause (BENCHMARKS.md, "Open-loop baseline").
//!
//! cargo run --release --example exec_baseline -- [--trials 100] [--levels 0.5,1,2]
//!
//! `dlonet sweep` is the command for sweeps (shards, merge, files, plot);
//! this example stays for its tables of the spread over programs and of
//! the solver's cost per increment.
//!
//! Trial i of a cell uses seed `--seed-base + i`; trials run in parallel
//! (rayon) and are collected in seed order, so the table does not depend on
//! the thread count.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use dlonet::exec::{run_program, wilson_interval, ExecOptions, ExecReport, NopCheck, SceneSource};
use dlonet::pbd::Program;
use rayon::prelude::*;

#[derive(Parser)]
struct Args {
    /// The scene.
    #[arg(long, default_value = "scenes/paper_block/scene.toml")]
    scene: PathBuf,
    /// Programs, one per task (default: the scene folder's program_a.json and
    /// program_b.json when there, else the hand-written Fig. 7 fixtures).
    #[arg(long = "program")]
    programs: Vec<PathBuf>,
    /// Trials per task and level.
    #[arg(long, default_value_t = 100)]
    trials: u64,
    /// Uncertainty levels, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.5,1,2")]
    levels: Vec<f64>,
    /// Seed of trial 0.
    #[arg(long, default_value_t = 0)]
    seed_base: u64,
    /// Let nops check nothing.
    #[arg(long, conflicts_with = "strict_nops")]
    no_verify_nops: bool,
    /// Let nops check their whole situation, incidental contacts included
    /// (default: the part the program relies on).
    #[arg(long)]
    strict_nops: bool,
    /// Fail a step whenever the force guard trips.
    #[arg(long)]
    abort_on_force_limit: bool,
    /// Also write every trial's report as JSON lines here.
    #[arg(long)]
    trace: Option<PathBuf>,
}

fn default_programs(scene: &Path) -> Vec<PathBuf> {
    let dir = scene.parent().unwrap_or(Path::new("."));
    ["a", "b"]
        .iter()
        .map(|t| {
            let shipped = dir.join(format!("program_{t}.json"));
            if shipped.exists() {
                shipped
            } else {
                PathBuf::from(format!("tests/data/program_{t}_fig7.json"))
            }
        })
        .collect()
}

/// With several programs of one task (taught from different
/// demonstrations): per level, the success rate's mean and sample standard
/// deviation over the programs, and its range.
fn print_spread_over_programs(runs: &[ExecReport], levels: &[f64]) {
    let mut tasks: Vec<&str> = runs.iter().map(|r| r.task.as_str()).collect();
    tasks.dedup();
    let mut header = false;
    for task in tasks {
        for &level in levels {
            // One rate per program: the runs of a cell are consecutive, a
            // cell per (program, level).
            let rates: Vec<f64> = runs
                .chunk_by(|a, b| a.task == b.task && a.level == b.level && a.seed < b.seed)
                .filter(|c| c[0].task == task && c[0].level == level)
                .map(|c| c.iter().filter(|r| r.success).count() as f64 / c.len() as f64)
                .collect();
            if rates.len() < 2 {
                continue;
            }
            if !header {
                println!();
                println!("| task | level | programs | mean rate | sd over programs | min | max |");
                println!("|---|---|---|---|---|---|---|");
                header = true;
            }
            let n = rates.len() as f64;
            let mean = rates.iter().sum::<f64>() / n;
            let sd = (rates.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let (lo, hi) = rates.iter().fold((1.0f64, 0.0f64), |(lo, hi), &r| (lo.min(r), hi.max(r)));
            println!("| {task} | {level} | {} | {mean:.3} | {sd:.3} | {lo:.2} | {hi:.2} |", rates.len());
        }
    }
}

/// What the simulator paid per task over all cells: the slowest trial and
/// the Newton iterations of every 1 mm gripper increment.
fn print_solver_cost(runs: &[ExecReport]) {
    println!();
    println!("| task | trials | mean trial wall s | max trial wall s | increments | Newton iterations per increment: median | p95 | p99 | max |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut tasks: Vec<&str> = runs.iter().map(|r| r.task.as_str()).collect();
    tasks.dedup();
    for task in tasks {
        let of_task: Vec<&ExecReport> = runs.iter().filter(|r| r.task == task).collect();
        let mut its: Vec<usize> = of_task
            .iter()
            .flat_map(|r| r.steps.iter().flat_map(|s| s.increment_iterations.iter().copied()))
            .collect();
        its.sort_unstable();
        let q = |p: f64| its.get(((its.len() as f64 - 1.0) * p).round() as usize).copied().unwrap_or(0);
        let wall = of_task.iter().map(|r| r.wall_seconds).fold(0.0, f64::max);
        let mean_wall = of_task.iter().map(|r| r.wall_seconds).sum::<f64>() / of_task.len() as f64;
        println!(
            "| {task} | {} | {mean_wall:.3} | {wall:.2} | {} | {} | {} | {} | {} |",
            of_task.len(),
            its.len(),
            q(0.5),
            q(0.95),
            q(0.99),
            its.last().copied().unwrap_or(0)
        );
    }
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let source = SceneSource::load(&args.scene)?;
    let programs =
        if args.programs.is_empty() { default_programs(&args.scene) } else { args.programs.clone() };
    let opts = ExecOptions {
        nops: match (args.no_verify_nops, args.strict_nops) {
            (true, _) => NopCheck::Off,
            (false, true) => NopCheck::Strict,
            (false, false) => NopCheck::ReliedOn,
        },
        abort_on_force_limit: args.abort_on_force_limit,
        ..ExecOptions::default()
    };
    let mut trace = Vec::new();
    println!(
        "scene {}, {} trials per cell, seeds {}.., nops check: {:?}, abort on force limit: {}",
        source.nominal().name(),
        args.trials,
        args.seed_base,
        opts.nops,
        opts.abort_on_force_limit
    );
    println!();
    println!("| task | program | level | trials | successes | rate | Wilson 95 % | mean motion m | mean robot s | failures by cause |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let clock = Instant::now();
    for path in &programs {
        let program = Program::load(path)?;
        let file = path.display().to_string();
        for &level in &args.levels {
            let runs: Vec<ExecReport> = (0..args.trials)
                .into_par_iter()
                .map(|i| run_program(&source, &program, &file, level, args.seed_base + i, &opts))
                .collect::<Result<_, _>>()?;
            let n = runs.len();
            let ok = runs.iter().filter(|r| r.success).count();
            let (lo, hi) = wilson_interval(ok, n, 1.96);
            let mut causes: BTreeMap<String, usize> = BTreeMap::new();
            for r in runs.iter().filter(|r| !r.success) {
                if let Some(f) = &r.failure {
                    let at = f.step.map_or(String::new(), |s| format!(" (step {s})"));
                    *causes.entry(format!("{}{at}", f.cause.as_str())).or_default() += 1;
                }
            }
            let mean = |f: &dyn Fn(&ExecReport) -> f64| runs.iter().map(f).sum::<f64>() / n.max(1) as f64;
            let causes: Vec<String> = causes.iter().map(|(c, k)| format!("{c}: {k}")).collect();
            println!(
                "| {} | {} | {level} | {n} | {ok} | {:.2} | [{lo:.2}, {hi:.2}] | {:.3} | {:.1} | {} |",
                program.task,
                path.file_name().and_then(|f| f.to_str()).unwrap_or(""),
                ok as f64 / n.max(1) as f64,
                mean(&|r| r.motion_length_m),
                mean(&|r| r.robot_time_s),
                if causes.is_empty() { "-".to_string() } else { causes.join(", ") }
            );
            trace.extend(runs);
        }
    }
    println!();
    println!("wall time {:.0} s on {} threads", clock.elapsed().as_secs_f64(), rayon::current_num_threads());
    print_spread_over_programs(&trace, &args.levels);
    print_solver_cost(&trace);
    if let Some(path) = &args.trace {
        let lines: Vec<String> = trace.iter().map(|r| serde_json::to_string(r).unwrap_or_default()).collect();
        std::fs::write(path, lines.join("\n") + "\n")?;
    }
    Ok(())
}
