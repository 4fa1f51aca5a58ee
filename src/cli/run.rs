//! `dlonet run SCENE NET [--seed S] [--level X] [--observer off|situation]
//! [--recovery retreat|expand] [--explore] [--trace FILE] [--json]`: one
//! closed-loop trial on a net ([`crate::navigate`]) in the scene perturbed
//! at level X; with `--explore`, the sweep's `explore` strategy (the
//! closed loop with its exploration hook, [`crate::explore`]).
//!
//! The net is checked against the scene (a net of another scene or cable
//! is stale: exit 2); a level below 0 or beyond the scene's model is bad
//! input (exit 2). The exit status is 0 when the trial ran, whether or not
//! the goal was reached (`success` says which). `--trace` writes one JSON
//! line per step (cable nodes, gripper pose, wrench, belief, chosen link,
//! true node) between a header line (the scene's identity, the world)
//! and an end line ([`crate::exec::trace`]), atomically.

use std::path::PathBuf;

use super::CliError;
use crate::navigate::{run_trial, Navigator, RunOptions, RunReport};
use crate::report::traced_closed_loop;

/// Whether the situation observer is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Observer {
    /// Sensors only: pose, wrench, stop status and distance.
    Off,
    /// Also a situation observer, wrong 10 % of the time.
    Situation,
}

/// How the robot recovers once the world has left the net.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Recovery {
    /// Retreat to the start and relocalise there.
    Retreat,
    /// Retreat, and as the last recovery expand the net online first.
    Expand,
}

/// Whether the robot calibrates the held cable at the start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Calibrate {
    /// Read the hanging wrench at the start and correct every pose by it.
    On,
    /// Act on the model's cable as it is.
    Off,
}

/// Arguments of `dlonet run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The scene file (TOML), or a folder holding its scene.toml.
    pub scene: PathBuf,
    /// The net file (as `dlonet net build` writes it).
    pub net: PathBuf,
    /// Seed of the world's perturbation and of the sensors' noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Uncertainty level X.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub level: f64,
    /// The situation observer.
    #[arg(long, value_enum, default_value_t = Observer::Off)]
    pub observer: Observer,
    /// Write one JSON line per step here.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Links run at most.
    #[arg(long, default_value_t = RunOptions::default().max_steps)]
    pub max_steps: usize,
    /// Recoveries at most.
    #[arg(long, default_value_t = RunOptions::default().max_recoveries)]
    pub max_recoveries: usize,
    /// How to recover.
    #[arg(long, value_enum, default_value_t = Recovery::Retreat)]
    pub recovery: Recovery,
    /// The in-hand calibration at the start (`navigate::hand`).
    #[arg(long, value_enum, default_value_t = Calibrate::On)]
    pub calibrate: Calibrate,
    /// Explore where the net's probability of reaching the goal from the
    /// belief is below the exploration threshold (the sweep's `explore`).
    #[arg(long)]
    pub explore: bool,
    /// Print JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The report as a table for people.
pub fn report_text(r: &RunReport) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "run {} task {}: level {}, seed {}, observer {}",
        r.scene,
        r.task,
        r.level,
        r.seed,
        if r.observer { "situation" } else { "off" }
    );
    for s in &r.steps {
        let belief: Vec<String> =
            s.belief.iter().map(|b| format!("n{} {} {:.3}", b.node, b.situation, b.probability)).collect();
        let link = s.link.map_or("-".to_string(), |l| format!("l{l}"));
        let _ = writeln!(o, "\n  {:>2} {:<8} {link:<6} {}", s.index, s.kind, s.motion);
        let w = s.wrench;
        let f = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let _ = writeln!(
            o,
            "     observed: {} after {:.4} m, |F| {:.3} N (F {:.3} {:.3} {:.3}){}",
            s.status,
            s.distance_m,
            f,
            w[0],
            w[1],
            w[2],
            s.observed_situation.as_ref().map_or(String::new(), |x| format!(", observer says {x}"))
        );
        let truth = s.true_node.map_or("outside the net".to_string(), |n| format!("n{n}"));
        let _ = writeln!(o, "     true: {} ({truth})", s.true_situation);
        let _ = writeln!(
            o,
            "     belief: {}; outside {:.3}; entropy {:.2} bits",
            belief.join(", "),
            s.outside,
            s.entropy_bits
        );
    }
    let _ = writeln!(o, "\n  final situation: {}", r.final_situation);
    let _ = writeln!(
        o,
        "  motion {:.4} m, robot time {:.1} s, wall {:.2} s, recoveries {}",
        r.motion_length_m, r.robot_time_s, r.wall_seconds, r.recoveries
    );
    match &r.failure {
        None => {
            let _ = writeln!(o, "  success: the goal of task {} holds", r.task);
        }
        Some(f) => {
            let _ = writeln!(o, "  failure: {f}");
        }
    }
    o
}

/// Runs `dlonet run`.
pub fn run(args: RunArgs) -> Result<(), CliError> {
    let source = super::exec::scene_at_level(&args.scene, args.level)?;
    let net =
        crate::net::load(&args.net, Some(source.nominal())).map_err(|e| CliError::Net(e.to_string()))?;
    if source.nominal().task(&net.header.task).is_none() {
        return Err(CliError::Net(format!(
            "{}: header.task: the scene has no task {:?}",
            args.net.display(),
            net.header.task
        )));
    }
    let opts = RunOptions {
        observer: args.observer == Observer::Situation,
        max_steps: args.max_steps,
        max_recoveries: args.max_recoveries,
        expand: args.recovery == Recovery::Expand,
        calibrate: args.calibrate == Calibrate::On,
        explore_below: args.explore.then_some(crate::explore::EXPLORE_BELOW),
        ..RunOptions::default()
    };
    let nav = Navigator::new(&net, opts.horizon);
    let solver = |e: crate::navigate::NavigateError| CliError::Solver { what: e.to_string() };
    let report = match &args.trace {
        None => run_trial(&source, &nav, args.level, args.seed, &opts, None).map_err(solver)?,
        Some(path) => {
            let (scene_file, net_file) = (args.scene.display().to_string(), args.net.display().to_string());
            let (report, text) =
                traced_closed_loop(&source, &scene_file, &nav, &net_file, args.level, args.seed, &opts)
                    .map_err(solver)?;
            super::write_output(path, &text)?;
            report
        }
    };
    super::print_result(args.json, &report, report_text);
    Ok(())
}
