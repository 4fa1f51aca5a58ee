//! The offline report (`dlonet report`, `dlonet demo`, `dlonet sweep
//! --report`): one self-contained HTML file showing runs in 3-D, step by
//! step, beside their contact situations, transitions, beliefs and wrenches.
//!
//! The renderer is a small WebGL 1 program of our own (`src/report/viewer.js`,
//! about 430 lines), not a vendored 3-D library: the scene is a few hundred
//! flat-shaded triangles, the cable a tube rebuilt per step and the gripper
//! a sphere, which needs only a camera, one shader and line drawing. A
//! library such as three.js would add about 600 kB minified to every
//! report, a build step or a vendored copy to keep up to date, and a
//! licence notice, for none of its features used. Labels are drawn on a
//! 2-D canvas over the picture and hidden where a scene triangle lies
//! between the feature and the eye (a ray test in the page).
//!
//! The page's data (the scene's triangles, edges, feature names and holes,
//! and per run the cable nodes, gripper position, wrench, situation,
//! transition and belief of every step) is embedded as JSON; nothing is
//! fetched. A report of two runs of paper_block is about 120 kB, the
//! quick demo's 16 runs about 550 kB.
//!
//! The page's script sets the element `#status` and the document's title
//! to `OK` once every pane has drawn, or to `ERROR: ...` on a script
//! error, and writes the number of distinct colours in each picture into
//! `#pixels` (`data-distinct`): the tests read both from the rendered DOM.

pub mod demo;
pub mod html;
pub mod load;
pub mod runs;
pub mod scene;
pub mod sweep;

use std::path::{Path, PathBuf};

pub use html::{page, RunView, StepView, SweepPart};
pub use load::{check_scene, parse_trace, read_trace, Trace};
pub use runs::{traced_closed_loop, traced_open_loop};
pub use scene::SceneView;

use crate::exec::SceneSource;

/// Why a report cannot be made (all bad input).
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A trace file cannot be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A line is not JSON.
    #[error("{file}:{line}: not JSON ({what}); expected a trace as `dlonet exec --trace` or `dlonet run --trace` writes it")]
    NotJson {
        /// The file.
        file: String,
        /// The line, from 1.
        line: usize,
        /// The parser's message.
        what: String,
    },
    /// A line is JSON but not what a trace has there.
    #[error("{file}:{line}: expected {expected}")]
    Invalid {
        /// The file.
        file: String,
        /// The line, from 1.
        line: usize,
        /// What was expected.
        expected: String,
    },
    /// The trace ends before its end line.
    #[error("{file}:{line}: the trace is cut short (no end line after line {line}): the run was interrupted or the file truncated")]
    Truncated {
        /// The file.
        file: String,
        /// Its last line.
        line: usize,
    },
    /// A trace of another scene than the report's.
    #[error("{file}:1: a trace of scene {found}, not of scene {expected}")]
    OtherScene {
        /// The file.
        file: String,
        /// The trace's scene and fingerprint.
        found: String,
        /// The report's.
        expected: String,
    },
    /// The scene cannot be loaded.
    #[error("{file}:1: header.scene_file: {source}")]
    Scene {
        /// The trace naming the scene.
        file: String,
        /// The cause.
        source: Box<crate::scene::SceneError>,
    },
    /// A sweep's trial could not be rerun for its trace (not bad input).
    #[error("rerunning a sweep's trial: {what}")]
    Rerun {
        /// What failed.
        what: String,
    },
    /// No trace given.
    #[error("no trace to report")]
    NoTrace,
}

impl ReportError {
    /// Whether the error is the input's (exit status 2).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, ReportError::Rerun { .. })
    }
}

/// Reads the traces at `paths` and checks them against one scene: the one
/// at `scene` if given, else the first trace's `header.scene_file`.
/// Returns the scene's source and the traces in order.
pub fn read_traces(
    paths: &[PathBuf],
    scene: Option<&Path>,
) -> Result<(SceneSource, Vec<Trace>), ReportError> {
    let traces = paths.iter().map(|p| read_trace(p)).collect::<Result<Vec<_>, _>>()?;
    let first = traces.first().ok_or(ReportError::NoTrace)?;
    let scene_path = scene.map_or_else(|| PathBuf::from(&first.header.scene_file), Path::to_path_buf);
    let source = SceneSource::load(&scene_path)
        .map_err(|e| ReportError::Scene { file: first.file.clone(), source: Box::new(e) })?;
    let shown = scene_path.display().to_string();
    for t in &traces {
        check_scene(t, source.nominal(), &shown)?;
    }
    Ok((source, traces))
}

/// The report page of `traces` in `scene`, the runs `initial` in its two
/// panes at first, with a sweep's part if given.
pub fn report_html(
    title: &str,
    scene: &crate::scene::Scene,
    traces: &[Trace],
    initial: [usize; 2],
    sweep: Option<&SweepPart>,
) -> String {
    let view = SceneView::of(scene);
    let runs: Vec<RunView> = traces.iter().map(RunView::of).collect();
    page(title, &view, &runs, initial, sweep)
}
