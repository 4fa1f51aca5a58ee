//! `dlonet report TRACE... [--scene SCENE] [-o FILE] [--json]`: one
//! self-contained HTML file of traced runs ([`crate::report`]).
//!
//! The traces must be of one scene: the one given with `--scene`, else
//! the scene file named in the first trace's header. A trace of another
//! scene, a truncated trace or one that is not JSON is bad input (exit 2),
//! named by file and line. The page is written atomically.

use std::path::PathBuf;

use super::CliError;
use crate::report::{read_traces, report_html};

/// Arguments of `dlonet report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Trace files (as `dlonet exec --trace` or `dlonet run --trace` write them).
    #[arg(required = true)]
    pub traces: Vec<PathBuf>,
    /// The scene (default: the one named in the first trace's header).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// The page to write.
    #[arg(short, long, default_value = "report.html")]
    pub output: PathBuf,
    /// Print JSON on stdout (the page's path, size and runs).
    #[arg(long)]
    pub json: bool,
}

/// Runs `dlonet report`.
pub fn run(args: ReportArgs) -> Result<(), CliError> {
    let (source, traces) = read_traces(&args.traces, args.scene.as_deref())?;
    let title = format!("dlonet report: {}", source.nominal().name());
    let html = report_html(&title, source.nominal(), &traces, [0, 1], None);
    super::write_output(&args.output, &html)?;
    let path = args.output.display().to_string();
    if args.json {
        let runs: Vec<_> = traces
            .iter()
            .map(|t| serde_json::json!({"file": t.file, "strategy": t.header.strategy, "steps": t.steps.len(), "success": t.end.success}))
            .collect();
        let v = serde_json::json!({"report": path, "bytes": html.len(), "runs": runs});
        outln!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else {
        outln!("report of {} runs: {path} ({} kB)", traces.len(), html.len().div_ceil(1024));
    }
    Ok(())
}
