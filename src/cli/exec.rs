//! `dlonet exec SCENE PROGRAM [--task T] [--seed S] [--level X]
//! [--strict-nops | --no-verify-nops] [--trace FILE] [--json]`: runs a task program open
//! loop (see [`crate::exec::open_loop`] for what each command does and when
//! a step fails) in the scene perturbed by its uncertainty model scaled by
//! X (0: the nominal world, at most [`crate::exec::max_level`]).
//!
//! `--trace` writes the run's trace ([`crate::exec::trace`]) atomically.
//!
//! The exit status is 0 when the program ran, whether or not the goal was
//! reached (`success` says which); 2 for bad input.

use std::path::PathBuf;

use super::CliError;
use crate::contact::ContactSituation;
use crate::exec::{run_program, ExecError, ExecOptions, ExecReport, NopCheck, SceneSource};
use crate::pbd::Program;
use crate::report::traced_open_loop;

/// Arguments of `dlonet exec`.
#[derive(Debug, clap::Args)]
pub struct ExecArgs {
    /// The scene file (TOML), or a folder holding its scene.toml.
    pub scene: PathBuf,
    /// The program file (JSON, as `dlonet teach` writes it).
    pub program: PathBuf,
    /// The task the program must be for (default: the program's own).
    #[arg(long)]
    pub task: Option<String>,
    /// Seed of the world's perturbation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Uncertainty level X: the scene's model scaled by X (0: nominal).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub level: f64,
    /// Let `nop` steps check nothing (default: each checks the part of its
    /// situation the rest of the program relies on).
    #[arg(long, conflicts_with = "strict_nops")]
    pub no_verify_nops: bool,
    /// Let `nop` steps check their whole target situation, incidental
    /// body contacts included.
    #[arg(long)]
    pub strict_nops: bool,
    /// Fail a step whenever the force guard trips (default: the guard ends
    /// the motion and the step is judged by its situation).
    #[arg(long)]
    pub abort_on_force_limit: bool,
    /// Write the run's trace here: one JSON line per step (cable nodes,
    /// gripper pose, wrench, situation), as `dlonet report` reads it.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Print JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The report as a table for people.
pub fn report_text(r: &ExecReport) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let p = &r.perturbation;
    let _ = writeln!(o, "exec {} task {}: level {}, seed {}", r.scene, r.task, r.level, r.seed);
    let t = p.environment_translation;
    let q = p.environment_rotation.map(f64::to_degrees);
    let _ = writeln!(
        o,
        "  world: environment moved ({:.2}, {:.2}, {:.2}) mm, turned ({:.2}, {:.2}, {:.2}) deg; EI x {:.3}; mu {:.3};",
        t[0] * 1e3,
        t[1] * 1e3,
        t[2] * 1e3,
        q[0],
        q[1],
        q[2],
        p.bending_stiffness_factor,
        p.friction
    );
    let k = p.rest_curvature_offset;
    let tilt = nalgebra::Vector3::from(p.grip_tilt).norm().to_degrees();
    let _ = writeln!(
        o,
        "         rest curvature + ({:.2}, {:.2}) 1/m; grip {:+.2} mm along the cable, tilted {:.2} deg",
        k[0],
        k[1],
        p.grip_distance_offset * 1e3,
        tilt
    );
    let _ = writeln!(
        o,
        "\n  {:>2}  {:<5} {:<13} {:<40} {:<40} {:>8}  status",
        "#", "cmd", "transition", "expected", "observed", "dist m"
    );
    // Both columns in the paper's notation, whichever the program file used.
    let paper =
        |text: &str| text.parse::<ContactSituation>().map_or_else(|_| text.to_string(), |s| s.to_string());
    for s in &r.steps {
        let cmd = serde_json::to_value(s.command).ok().and_then(|v| v.as_str().map(str::to_string));
        let _ = writeln!(
            o,
            "  {:>2}  {:<5} {:<13} {:<40} {:<40} {:>8.4}  {}",
            s.index,
            cmd.unwrap_or_default(),
            s.transition.map_or("-", |t| t.as_str()),
            paper(&s.expected_situation),
            paper(&s.observed_situation),
            s.distance_m,
            s.status
        );
        if !s.passed.is_empty() {
            let _ = writeln!(o, "      passed {}", s.passed.join(", "));
        }
    }
    let _ = writeln!(o, "\n  final situation: {}", paper(&r.final_situation));
    let _ = writeln!(
        o,
        "  motion {:.4} m, robot time {:.1} s, wall {:.2} s",
        r.motion_length_m, r.robot_time_s, r.wall_seconds
    );
    let c = &r.counts;
    let _ = writeln!(
        o,
        "  simulation: {} increments, {} Newton iterations, {} snaps",
        c.increments, c.newton_iterations, c.snaps
    );
    match &r.failure {
        None => {
            let _ = writeln!(o, "  success: the goal of task {} holds", r.task);
        }
        Some(f) => {
            let at = f.step.map_or(String::new(), |i| format!(" at step {i}"));
            let _ = writeln!(o, "  failure{at}: {}: {}", f.cause.as_str(), f.message);
        }
    }
    o
}

/// The scene of `path`, checked to take uncertainty level `level`
/// (finite, >= 0 and within the scene's model).
pub(crate) fn scene_at_level(path: &std::path::Path, level: f64) -> Result<SceneSource, CliError> {
    let bad_level =
        |expected: String| ExecError::Argument { name: "--level", value: level.to_string(), expected };
    if !(level.is_finite() && level >= 0.0) {
        return Err(bad_level("a finite uncertainty level >= 0".into()).into());
    }
    let source = SceneSource::load(path).map_err(ExecError::from)?;
    let (max, why) = source.max_level();
    if level > max {
        return Err(bad_level(format!(
            "at most {max:.3} for scene {} (beyond, {why})",
            source.nominal().name()
        ))
        .into());
    }
    Ok(source)
}

/// Runs `dlonet exec`.
pub fn run(args: ExecArgs) -> Result<(), CliError> {
    let source = scene_at_level(&args.scene, args.level)?;
    let file = args.program.display().to_string();
    let program = Program::load(&args.program).map_err(ExecError::from)?;
    crate::exec::check_program(source.nominal(), &program, &file, args.task.as_deref())
        .map_err(ExecError::from)?;
    let nops = match (args.no_verify_nops, args.strict_nops) {
        (true, _) => NopCheck::Off,
        (false, true) => NopCheck::Strict,
        (false, false) => NopCheck::ReliedOn,
    };
    let opts =
        ExecOptions { nops, abort_on_force_limit: args.abort_on_force_limit, ..ExecOptions::default() };
    let report = match &args.trace {
        None => run_program(&source, &program, &file, args.level, args.seed, &opts)?,
        Some(path) => {
            let scene_file = args.scene.display().to_string();
            let (report, text) =
                traced_open_loop(&source, &scene_file, &program, &file, args.level, args.seed, &opts)?;
            super::write_output(path, &text)?;
            report
        }
    };
    super::print_result(args.json, &report, report_text);
    Ok(())
}
