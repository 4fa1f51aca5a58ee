//! A sweep's report (`dlonet sweep ... --report FILE`): the sweep's plot
//! and table, and for every (strategy, level, failure cause) met, the
//! first trial with that cause rerun from its seed with a trace, shown a
//! click away. A trial is a function of its seed, so the rerun is the
//! trial the sweep counted.

use std::collections::BTreeMap;

use super::html::SweepPart;
use super::load::{parse_trace, Trace};
use super::runs::{traced_closed_loop, traced_open_loop};
use super::{report_html, ReportError};
use crate::exec::{ExecOptions, SceneSource};
use crate::navigate::{Navigator, RunOptions};
use crate::pbd::Program;
use crate::sweep::{default_program, Strategy, SweepConfig, SweepReport, TrialRecord};

/// At most this many failure causes get a run (the rest are listed).
pub const MAX_RUNS: usize = 40;

/// The first trial of each (strategy, level, failure cause) of `report`,
/// with how many trials had that cause, in the sweep's order.
pub fn failure_examples(report: &SweepReport) -> Vec<(&TrialRecord, usize)> {
    let mut first: BTreeMap<(usize, usize, &str), (&TrialRecord, usize)> = BTreeMap::new();
    let strategies = &report.settings.strategies;
    for r in &report.records {
        let Some(cause) = r.failure.as_deref() else { continue };
        let s = strategies.iter().position(|&x| x == r.strategy).unwrap_or(usize::MAX);
        let e = first.entry((s, r.level_index, cause)).or_insert((r, 0));
        if r.trial < e.0.trial {
            e.0 = r;
        }
        e.1 += 1;
    }
    first.into_values().collect()
}

/// The report page of the sweep `cfg` that gave `report`.
pub fn sweep_report_html(cfg: &SweepConfig, report: &SweepReport) -> Result<String, ReportError> {
    let rerun = |what: String| ReportError::Rerun { what };
    let scene_file = cfg.scene.display().to_string();
    let source = SceneSource::load(&cfg.scene).map_err(|e| rerun(e.to_string()))?;
    let net = match &cfg.net {
        Some(p) => Some((crate::net::load(p, Some(source.nominal())).map_err(|e| rerun(e.to_string()))?, p)),
        None => None,
    };
    let program_file = cfg.program.clone().unwrap_or_else(|| default_program(&cfg.scene, &cfg.task));
    let mut traces: Vec<Trace> = Vec::new();
    let mut causes = Vec::new();
    for (r, count) in failure_examples(report).into_iter().take(MAX_RUNS) {
        let name = format!("{}-level{}-trial{}-seed{}", r.strategy, r.level, r.trial, r.seed);
        let text = match r.strategy {
            Strategy::OpenLoop | Strategy::NetPath => {
                let (program, file) = if r.strategy == Strategy::OpenLoop {
                    let p = Program::load(&program_file).map_err(|e| rerun(e.to_string()))?;
                    (p, program_file.display().to_string())
                } else {
                    let (n, p) = net.as_ref().ok_or_else(|| rerun("net-path without a net".into()))?;
                    let best = crate::net::path::best_path(n).ok_or_else(|| rerun("no best path".into()))?;
                    let program = crate::net::path::to_program(n, source.nominal(), &best)
                        .ok_or_else(|| rerun("no program of the best path".into()))?;
                    (program, format!("{} (most reliable path)", p.display()))
                };
                let opts = ExecOptions::default();
                traced_open_loop(&source, &scene_file, &program, &file, r.level, r.seed, &opts)
                    .map_err(|e| rerun(format!("{name}: {e}")))?
                    .1
            }
            // The blind spiral has no traced run.
            Strategy::Spiral => continue,
            Strategy::Net | Strategy::NetObserved | Strategy::Explore => {
                let (n, p) = net.as_ref().ok_or_else(|| rerun("strategy net without a net".into()))?;
                let nav = Navigator::new(n, None);
                let file = p.display().to_string();
                // As the sweep ran them ([`crate::navigate::closed_loop`],
                // `closed_loop_observed`, `closed_loop_explore`).
                let opts = RunOptions {
                    observer: r.strategy == Strategy::NetObserved,
                    explore_below: (r.strategy == Strategy::Explore).then_some(crate::explore::EXPLORE_BELOW),
                    ..RunOptions::default()
                };
                traced_closed_loop(&source, &scene_file, &nav, &file, r.level, r.seed, &opts)
                    .map_err(|e| rerun(format!("{name}: {e}")))?
                    .1
            }
        };
        let trace = parse_trace(&text, &name)?;
        causes.push((
            r.strategy.to_string(),
            r.level,
            r.failure.clone().unwrap_or_default(),
            count,
            traces.len(),
        ));
        traces.push(trace);
    }
    let svg = crate::sweep::plot::plot_svg(report).map_err(|e| rerun(e.to_string()))?;
    let part = SweepPart { svg, table: report.table(), causes };
    let title = format!("dlonet sweep: {} task {}", report.settings.scene, report.settings.task);
    Ok(report_html(&title, source.nominal(), &traces, [0, 1], Some(&part)))
}
