//! `dlonet sweep SCENE --task T --strategies LIST --levels LIST --trials N
//! [--net NET] [--program FILE] [--seed S] [--shard I/N] [-o DIR]
//! [--plot FILE] [--report FILE] [--json]` and `dlonet sweep merge DIR... -o DIR
//! [--plot FILE] [--json]` (DESIGN §11, §12; [`crate::sweep`]).
//!
//! The results go to DIR (default `sweeps/<scene>-<task>`, a shard's
//! `sweeps/<scene>-<task>-shard-I-of-N`): `sweep.json`, `sweep.csv`,
//! `trials.csv`, `timing.json`. The table goes to stdout, or with
//! `--json` the text of `sweep.json`. A progress bar is drawn on stderr
//! when it is a terminal and never under `--json`.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;

use super::CliError;
use crate::sweep::plot::plot_svg;
use crate::sweep::{
    merge, read_dir, write_dir, Shard, Strategy, Sweep, SweepConfig, SweepError, SweepReport,
};

/// Arguments of `dlonet sweep`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `merge`: merge the shards of a sweep.
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// The scene file (TOML), or a folder holding its scene.toml.
    #[arg(required = true)]
    pub scene: Option<PathBuf>,
    /// The task.
    #[arg(long, required = true)]
    pub task: Option<String>,
    /// Strategies, comma-separated: open-loop, net-path, net, net-observed, spiral, explore.
    #[arg(long, value_delimiter = ',', required = true)]
    pub strategies: Vec<String>,
    /// Uncertainty levels X, comma-separated (0: the nominal world).
    #[arg(long, value_delimiter = ',', required = true, allow_hyphen_values = true)]
    pub levels: Vec<f64>,
    /// Trials per strategy and level.
    #[arg(long, required = true)]
    pub trials: Option<usize>,
    /// The net (required by net-path and net; its particle seeds are kept
    /// out of the trial seeds).
    #[arg(long)]
    pub net: Option<PathBuf>,
    /// The open-loop program (default: program_TASK.json in the scene's folder).
    #[arg(long)]
    pub program: Option<PathBuf>,
    /// The sweep seed (trial seeds derive from it).
    #[arg(long, default_value_t = crate::sweep::DEFAULT_SWEEP_SEED)]
    pub seed: u64,
    /// Run only shard I of N (1 <= I <= N); `sweep merge` joins them.
    #[arg(long)]
    pub shard: Option<String>,
    /// The results folder.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write the SVG plot of success rate against level here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also write the report page here: the plot, the table and a traced
    /// rerun of the first trial of each failure cause ([`crate::report::sweep`]).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Print sweep.json on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// The `sweep` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum SweepCommand {
    /// Merge the folders of a sweep's shards into the whole sweep.
    Merge {
        /// The shards' folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged results folder.
        #[arg(short, long)]
        output: PathBuf,
        /// Also write the SVG plot here.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Print the merged sweep.json on stdout instead of the table.
        #[arg(long)]
        json: bool,
    },
}

fn sweep_error(e: SweepError) -> CliError {
    CliError::Sweep(e)
}

/// Writes the folder and the plot, and prints the table or the JSON.
fn finish(
    report: &SweepReport,
    timing: &serde_json::Value,
    dir: &Path,
    plot: Option<&PathBuf>,
    json: bool,
) -> Result<(), CliError> {
    let written = write_dir(dir, report, timing).map_err(sweep_error)?;
    if let Some(p) = plot {
        let svg = plot_svg(report).map_err(sweep_error)?;
        crate::io::write_atomic(p, svg.as_bytes())
            .map_err(|source| CliError::Write { path: p.display().to_string(), source })?;
    }
    if json {
        out!("{}", report.to_json());
    } else {
        out!("{}", report.table());
        let wall = timing["wall_seconds"].as_f64().unwrap_or(0.0);
        let what = if timing.get("merged_from").is_some() { "the inputs' wall, summed" } else { "wall" };
        outln!("\n{what} {wall:.1} s; written to {}", written.join(", "));
        if let Some(p) = plot {
            outln!("plot: {}", p.display());
        }
    }
    Ok(())
}

/// Runs `dlonet sweep`.
pub fn run(args: SweepArgs) -> Result<(), CliError> {
    if let Some(SweepCommand::Merge { dirs, output, plot, json }) = args.command {
        let mut inputs = Vec::new();
        let mut parts = Vec::new();
        for d in &dirs {
            let (report, timing) = read_dir(d).map_err(sweep_error)?;
            parts.push(json!({
                "dir": d.display().to_string(),
                "shard": report.shard,
                "wall_seconds": timing.as_ref().and_then(|t| t["wall_seconds"].as_f64()),
                "threads": timing.as_ref().and_then(|t| t["threads"].as_u64()),
            }));
            inputs.push((d.join("sweep.json").display().to_string(), report));
        }
        let merged = merge(&inputs).map_err(sweep_error)?;
        let wall: f64 = parts.iter().filter_map(|p| p["wall_seconds"].as_f64()).sum();
        let timing = json!({ "wall_seconds": wall, "merged_from": parts });
        return finish(&merged, &timing, &output, plot.as_ref(), json);
    }
    // clap makes these present without a subcommand.
    let (Some(scene), Some(task), Some(trials)) = (args.scene, args.task, args.trials) else {
        return Err(sweep_error(SweepError::Argument {
            name: "SCENE",
            value: String::new(),
            expected: "a scene, --task, --strategies, --levels and --trials".into(),
        }));
    };
    let strategies = args
        .strategies
        .iter()
        .map(|s| {
            s.trim().parse::<Strategy>().map_err(|expected| SweepError::Argument {
                name: "--strategies",
                value: args.strategies.join(","),
                expected,
            })
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(sweep_error)?;
    let shard = match &args.shard {
        Some(s) => s.parse::<Shard>().map_err(sweep_error)?,
        None => Shard::WHOLE,
    };
    let cfg = SweepConfig {
        scene,
        task,
        strategies,
        levels: args.levels,
        trials,
        seed: args.seed,
        net: args.net,
        program: args.program,
        shard,
    };
    let sweep = Sweep::new(&cfg).map_err(sweep_error)?;
    let s = sweep.settings();
    let dir = args.output.unwrap_or_else(|| {
        let name = format!("{}-{}", s.scene, s.task);
        let name = if shard == Shard::WHOLE {
            name
        } else {
            format!("{name}-shard-{}-of-{}", shard.index, shard.count)
        };
        PathBuf::from("sweeps").join(name)
    });
    // On stderr, drawn only when it is a terminal; none under --json.
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(sweep.len() as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} trials, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (report, timing) = sweep.run(&|| bar.inc(1)).map_err(sweep_error)?;
    bar.finish_and_clear();
    finish(&report, &timing, &dir, args.plot.as_ref(), args.json)?;
    if let Some(path) = &args.report {
        let html = crate::report::sweep::sweep_report_html(&cfg, &report)?;
        super::write_output(path, &html)?;
        if !args.json {
            outln!("report: {} ({} kB)", path.display(), html.len().div_ceil(1024));
        }
    }
    Ok(())
}
