//! `dlonet net build SCENE --task T [-o NET] [--samples K] [--level X]
//! [--seed S] [--json]`, `dlonet net show NET [--scene SCENE] [--dot FILE]
//! [--svg FILE] [--json]`,
//! `dlonet net program NET [--scene SCENE] -o PROGRAM` (DESIGN §12).
//!
//! `show` and `program` check the net against its scene (the folder
//! `scenes/<name>` beside the net's `nets/` folder unless `--scene` names
//! it): a net of another scene or cable is refused as stale, exit 2.
//!
//! `show` writes its drawings (`--dot`, `--svg`) atomically; a path that
//! cannot be written to (no such folder, a folder, no permission) is bad
//! input, exit 2, with the file named.

use std::path::{Path, PathBuf};

use serde_json::json;

use super::CliError;
use crate::exec::SceneSource;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::navigate::policy::{default_horizon, Policy};
use crate::net::build::{build_with, BuildSettings};
use crate::net::path::{best_path, link_step, to_dot, to_program, BestPath};
use crate::net::{load, save, Net};
use crate::scene::Scene;

/// Arguments of `dlonet net`.
#[derive(Debug, clap::Args)]
pub struct NetArgs {
    /// What to do with a net.
    #[command(subcommand)]
    pub command: NetCommand,
}

/// The `net` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum NetCommand {
    /// Build the net of a task by simulation.
    Build {
        /// The scene file (TOML), or a folder holding its scene.toml.
        scene: PathBuf,
        /// The task.
        #[arg(long)]
        task: String,
        /// Where to write the net (default: nets/SCENE-TASK.net.json).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Particles per node (K).
        #[arg(long, default_value_t = 32)]
        samples: usize,
        /// Uncertainty level X.
        #[arg(long, default_value_t = 1.0)]
        level: f64,
        /// Seed of the build.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Node budget: nodes expanded at most.
        #[arg(long, default_value_t = BuildSettings::default().max_nodes)]
        max_nodes: usize,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Print a net's statistics and its most reliable path as a Fig. 7 table.
    Show {
        /// The net file.
        net: PathBuf,
        /// The scene it must be of (default: found from the net's name).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Also write the net in Graphviz's DOT language here.
        #[arg(long)]
        dot: Option<PathBuf>,
        /// Also write a drawing of the net here (SVG, laid out in layers
        /// from the start, the most reliable path highlighted).
        #[arg(long)]
        svg: Option<PathBuf>,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Write the most reliable path as a program `dlonet exec` runs.
    Program {
        /// The net file.
        net: PathBuf,
        /// The scene it must be of (default: found from the net's name).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// The program file to write.
        #[arg(short, long)]
        output: PathBuf,
    },
}

fn net_error(e: crate::net::NetError) -> CliError {
    CliError::Net(e.to_string())
}

/// The scene a net names: `--scene`, else `scenes/<name>` beside the
/// net's folder's parent, else `scenes/<name>` here.
fn scene_of(net_path: &Path, name: &str, given: Option<&PathBuf>) -> PathBuf {
    if let Some(p) = given {
        return p.clone();
    }
    let beside = net_path.parent().and_then(Path::parent).map(|d| d.join("scenes").join(name));
    beside.filter(|p| p.exists()).unwrap_or_else(|| PathBuf::from("scenes").join(name))
}

fn load_checked(path: &Path, scene: Option<&PathBuf>) -> Result<(Net, Scene), CliError> {
    let unchecked = load(path, None).map_err(net_error)?;
    let scene = Scene::load(&scene_of(path, &unchecked.header.scene, scene))?;
    let net = load(path, Some(&scene)).map_err(net_error)?;
    Ok((net, scene))
}

fn summary(net: &Net, best: Option<&BestPath>) -> serde_json::Value {
    json!({
        "scene": net.header.scene,
        "task": net.header.task,
        "nodes": net.nodes.len(),
        "links": net.links.len(),
        "goal_nodes": net.nodes.iter().filter(|n| n.goal).count(),
        "goal_reachable": best.is_some(),
        "best_path_success": best.map(|b| b.success),
        "policy_start_value": start_value(net),
        "best_path_interval": best.map(|b| b.interval),
        "best_path": best.map(|b| b.links.iter().zip(&b.nodes[1..]).zip(&b.counts).map(|((&i, &t), &reached)| {
            let l = &net.links[i];
            json!({"command": l.step.command, "transition": l.step.transition,
                   "motion": l.step.direction_words, "situation": net.nodes[t].situation,
                   "reached": reached, "trials": l.trials, "recognition": l.recognition})
        }).collect::<Vec<_>>()),
    })
}

/// The closed loop's policy's value at the start: its probability of the
/// goal within its horizon if it knew the node after every link.
fn start_value(net: &Net) -> f64 {
    let policy = Policy::new(net, default_horizon(net));
    policy.value.get(net.start).copied().unwrap_or(0.0)
}

fn table(net: &Net, best: Option<&BestPath>) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(o, "{}", net.title());
    // On paper_block A the first attempts of 200 trials succeeded within
    // 0.01 of this on two nets, and 0.25 below it on a third (BENCHMARKS,
    // thirteenth version): a sweep measures the real rate.
    let _ = writeln!(
        o,
        "closed loop: the policy expects the goal on a first attempt with probability {:.2} \
         (if it knew the node after every link; `dlonet sweep` measures it)",
        start_value(net)
    );
    match best {
        None => {
            let _ = writeln!(o, "no path of the net reaches the goal");
        }
        Some(b) => {
            let _ = writeln!(
                o,
                "most reliable path: success {:.2} (each step's 95 % interval at once: [{:.2}, {:.2}])\n",
                b.success, b.interval[0], b.interval[1]
            );
            let row =
                |o: &mut String, cmd: &str, motion: &str, situation: &str, class: &str, reached: &str| {
                    let _ = writeln!(o, "{cmd:<6} {motion:<34} {situation:<44} {class:<14} {reached}");
                };
            row(&mut o, "cmd", "motion", "contact situation", "transition", "reached, recognised by");
            row(&mut o, "nop", "-", &net.nodes[net.start].situation, "-", "");
            for ((&i, &t), &reached) in b.links.iter().zip(&b.nodes[1..]).zip(&b.counts) {
                let l = &net.links[i];
                let step = link_step(net, i, t);
                let press = step.press.as_deref().cloned();
                for (k, step) in std::iter::once(step).chain(press).enumerate() {
                    let class = step.transition.map_or("-".to_string(), |c| format!("{c:?}").to_lowercase());
                    let motion = match (step.force_target_n, step.fixed_distance_m) {
                        (Some(_), Some(d)) => format!("{}, at most {:.0} mm", step.direction_words, d * 1e3),
                        (None, Some(d)) => format!("{}, fixed {:.0} mm", step.direction_words, d * 1e3),
                        _ => format!("{}, up to {:.0} mm", step.direction_words, step.max_distance_m * 1e3),
                    };
                    let cmd = format!("{:?}", step.command).to_lowercase();
                    let reached = match (k, &l.recognition) {
                        (0, Some(r)) => {
                            format!("{reached}/{}, by {:?} {:.1} sd", l.trials, r.signal, r.margin_sd)
                        }
                        (0, None) => format!("{reached}/{}", l.trials),
                        _ => String::new(),
                    };
                    row(&mut o, &cmd, &motion, &net.nodes[t].situation, &class, &reached);
                }
            }
            row(&mut o, "open", "-", "", "-", "");
        }
    }
    o
}

/// Runs `dlonet net`.
pub fn run(args: NetArgs) -> Result<(), CliError> {
    match args.command {
        NetCommand::Build { scene, task, output, samples, level, seed, max_nodes, json } => {
            let source = SceneSource::load(&scene)?;
            if source.nominal().task(&task).is_none() {
                return Err(CliError::Net(format!("{}: no task {task:?}", scene.display())));
            }
            let settings = BuildSettings { samples, level, seed, max_nodes, ..BuildSettings::default() };
            let clock = std::time::Instant::now();
            // On stderr, drawn only when it is a terminal; none under --json.
            let bar = if json {
                ProgressBar::hidden()
            } else {
                ProgressBar::with_draw_target(Some(max_nodes as u64), ProgressDrawTarget::stderr())
            };
            bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} nodes {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            let net = build_with(&source, &task, &settings, &mut |p| {
                bar.set_position(p.expanded.min(p.max_nodes) as u64);
                bar.set_message(format!("{} expanded, goal reached with {:.2}", p.expanded, p.goal));
            })
            .map_err(|e| CliError::Net(e.to_string()))?;
            bar.finish_and_clear();
            let seconds = clock.elapsed().as_secs_f64();
            let out = output.unwrap_or_else(|| {
                PathBuf::from("nets").join(format!("{}-{}.net.json", source.nominal().name(), task))
            });
            if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .map_err(|source| CliError::Write { path: dir.display().to_string(), source })?;
            }
            save(&net, &out).map_err(|e| match e {
                crate::net::NetError::Write { file, source } => CliError::Write { path: file, source },
                other => net_error(other),
            })?;
            let best = best_path(&net);
            if json {
                let mut v = summary(&net, best.as_ref());
                v["seconds"] = json!(seconds);
                v["file"] = json!(out.display().to_string());
                outln!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
            } else {
                out!("{}", table(&net, best.as_ref()));
                outln!("\nbuilt in {seconds:.1} s, written to {}", out.display());
            }
            Ok(())
        }
        NetCommand::Show { net, scene, dot, svg, json } => {
            let (n, _) = load_checked(&net, scene.as_ref())?;
            let best = best_path(&n);
            if let Some(path) = &dot {
                super::write_output(path, &to_dot(&n, best.as_ref()))?;
            }
            if let Some(path) = &svg {
                let drawing = crate::render::net_svg(&n, best.as_ref())
                    .map_err(|e| CliError::Net(format!("{}: {e}", net.display())))?;
                super::write_output(path, &drawing)?;
            }
            if json {
                outln!("{}", serde_json::to_string_pretty(&summary(&n, best.as_ref())).unwrap_or_default());
            } else {
                out!("{}", table(&n, best.as_ref()));
            }
            Ok(())
        }
        NetCommand::Program { net, scene, output } => {
            let (n, s) = load_checked(&net, scene.as_ref())?;
            let best = best_path(&n).ok_or_else(|| {
                CliError::Net(format!("{}: no path of the net reaches the goal", net.display()))
            })?;
            let program = to_program(&n, &s, &best).ok_or_else(|| {
                CliError::Net(format!("{}: the scene has no task {}", net.display(), n.header.task))
            })?;
            program
                .save(&output)
                .map_err(|source| CliError::Write { path: output.display().to_string(), source })?;
            outln!(
                "wrote {} ({} steps, predicted success {:.2})",
                output.display(),
                program.steps.len(),
                best.success
            );
            Ok(())
        }
    }
}
