//! Runs with their traces: the open-loop program and the closed loop on a
//! net in the world of (level, seed), each with the trace file's text
//! ([`crate::exec::trace`]). `dlonet exec --trace`, `dlonet run --trace`,
//! the demo and a sweep's report all run through here.

use crate::exec::trace::{paper_notation, trace_text, TraceEnd, TraceHeader, TraceStep};
use crate::exec::{run_program_recorded, ExecError, ExecOptions, ExecReport, SceneSource};
use crate::navigate::{run_trial, NavigateError, Navigator, RunOptions, RunReport};
use crate::pbd::Program;

/// `program` (read from `file`) run open loop in the world of (`level`,
/// `seed`) of `source` (loaded from `scene_file`), and its trace.
pub fn traced_open_loop(
    source: &SceneSource,
    scene_file: &str,
    program: &Program,
    file: &str,
    level: f64,
    seed: u64,
    opts: &ExecOptions,
) -> Result<(ExecReport, String), ExecError> {
    let header = TraceHeader::new(source, scene_file, &program.task, "open_loop", file, level, seed)?;
    let mut lines = Vec::new();
    let mut wrench = [0.0; 6];
    let report = run_program_recorded(source, program, file, level, seed, opts, &mut |pw, record| {
        let line = TraceStep::open_loop(pw, &program.steps[record.index], record, wrench);
        wrench = line.wrench;
        lines.push(serde_json::to_string(&line).unwrap_or_default());
    })?;
    let failure = report.failure.as_ref().map(|f| format!("{}: {}", f.cause.as_str(), f.message));
    let end = TraceEnd {
        success: report.success,
        failure,
        final_situation: paper_notation(&report.final_part),
        steps: report.steps.len(),
    };
    Ok((report, trace_text(&header, &lines, &end)))
}

/// One closed-loop trial of `nav`'s net (read from `net_file`) in the world
/// of (`level`, `seed`) of `source` (loaded from `scene_file`), and its trace.
pub fn traced_closed_loop(
    source: &SceneSource,
    scene_file: &str,
    nav: &Navigator<'_>,
    net_file: &str,
    level: f64,
    seed: u64,
    opts: &RunOptions,
) -> Result<(RunReport, String), NavigateError> {
    let task = &nav.net.header.task;
    let header = TraceHeader::new(source, scene_file, task, "closed_loop", net_file, level, seed)?;
    let mut lines = Vec::new();
    let report = run_trial(source, nav, level, seed, opts, Some(&mut lines))?;
    let end = TraceEnd {
        success: report.success,
        failure: report.failure.clone(),
        final_situation: paper_notation(&report.final_situation),
        steps: report.steps.len(),
    };
    Ok((report, trace_text(&header, &lines, &end)))
}
