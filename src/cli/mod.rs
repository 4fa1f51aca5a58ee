//! The command line (DESIGN §12): argument definitions and the runner.
//! Each subcommand lives in its own submodule; the binary only parses
//! arguments and calls [`run()`].

use clap::{Parser, Subcommand};

/// `println!` to stdout that ignores a closed pipe (`dlonet net show N |
/// head`): the rest of the output is not wanted, and the command's work
/// and files must not be lost to a panic over it.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `print!` to stdout that ignores a closed pipe (see `outln!`).
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

pub mod demo;
pub mod exec;
pub mod net;
pub mod report;
pub mod rod;
pub mod run;
pub mod scene;
pub mod sweep;
pub mod teach;

/// dlonet: environment-guided handling of deformable linear objects.
#[derive(Debug, Parser)]
#[command(name = "dlonet", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate a scene and list its faces, edges and vertices.
    Scene(scene::SceneArgs),
    /// The cable on its own: cantilever equilibrium, EI calibration.
    Rod(rod::RodArgs),
    /// Run a task program open loop in a perturbed world.
    Exec(exec::ExecArgs),
    /// A demonstration (CSV) to a task program (Fig. 7 of the paper).
    Teach(teach::TeachArgs),
    /// The net of reachable contact situations: build, show, program.
    Net(net::NetArgs),
    /// One closed-loop trial on a net: belief, policy, recovery.
    Run(run::RunArgs),
    /// One offline HTML file showing traced runs in 3-D, step by step.
    Report(report::ReportArgs),
    /// Open loop against closed loop on paper_block: a table and a report.
    Demo(demo::DemoArgs),
    /// Success rates over seeded trials per strategy and uncertainty level;
    /// `sweep merge` joins a sweep's shards.
    Sweep(Box<sweep::SweepArgs>),
}

/// Everything a command can fail with; each carries its exit status.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Writing an output file failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file that could not be written.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// An output path given on the command line that cannot be written
    /// to: no such folder, a folder, no permission (bad input).
    #[error("cannot write {path}: {source}")]
    Output {
        /// The file that could not be written.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A scene file that cannot be read or is not a valid scene (bad input).
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// Invalid cable or simulator input.
    #[error("invalid rod input")]
    Rod {
        /// What was wrong.
        source: crate::sim::SimError,
    },
    /// A program that cannot be executed (bad input).
    #[error(transparent)]
    Exec(#[from] crate::exec::ExecError),
    /// A demonstration file that cannot be used (bad input).
    #[error(transparent)]
    Demo(#[from] crate::pbd::DemoError),
    /// No program can be made from the demonstration.
    #[error(transparent)]
    Teach(#[from] crate::pbd::TeachError),
    /// A net that cannot be built or used (bad input: a net file, its
    /// scene, the task).
    #[error("{0}")]
    Net(String),
    /// A sweep that cannot run, or results that cannot be merged.
    #[error(transparent)]
    Sweep(#[from] crate::sweep::SweepError),
    /// The demo cannot run (its files: bad input) or a run failed.
    #[error(transparent)]
    Showcase(Box<crate::report::demo::DemoError>),
    /// Traces that cannot be reported (bad input).
    #[error(transparent)]
    Report(Box<crate::report::ReportError>),
    /// The solver did not reach an answer.
    #[error("solver failed: {what}")]
    Solver {
        /// What did not converge.
        what: String,
    },
}

impl From<crate::report::ReportError> for CliError {
    fn from(e: crate::report::ReportError) -> Self {
        CliError::Report(Box::new(e))
    }
}

impl From<crate::report::demo::DemoError> for CliError {
    fn from(e: crate::report::demo::DemoError) -> Self {
        CliError::Showcase(Box::new(e))
    }
}

impl CliError {
    /// The process exit status: 2 for bad input, 1 for everything else.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Write { .. } | CliError::Solver { .. } => 1,
            CliError::Output { .. }
            | CliError::Scene(_)
            | CliError::Rod { .. }
            | CliError::Exec(_)
            | CliError::Demo(_)
            | CliError::Net(_) => 2,
            CliError::Sweep(e) => {
                if e.is_bad_input() {
                    2
                } else {
                    1
                }
            }
            CliError::Report(e) => {
                if e.is_bad_input() {
                    2
                } else {
                    1
                }
            }
            CliError::Showcase(e) => {
                if e.is_bad_input() {
                    2
                } else {
                    1
                }
            }
            CliError::Teach(e) => {
                if e.is_bad_input() {
                    2
                } else {
                    1
                }
            }
        }
    }
}

/// Runs one parsed command line, printing its results on stdout.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Scene(args) => scene::run(args),
        Command::Rod(args) => rod::run(args),
        Command::Exec(args) => exec::run(args),
        Command::Teach(args) => teach::run(args),
        Command::Net(args) => net::run(args),
        Command::Run(args) => run::run(args),
        Command::Sweep(args) => sweep::run(*args),
        Command::Report(args) => report::run(args),
        Command::Demo(args) => demo::run(args),
    }
}

/// Writes an output file asked for on the command line, atomically: a
/// path that cannot be written to (no such folder, a folder, no
/// permission) is bad input; other failures are not.
pub(crate) fn write_output(path: &std::path::Path, text: &str) -> Result<(), CliError> {
    crate::io::write_atomic(path, text.as_bytes()).map_err(|source| {
        use std::io::ErrorKind as K;
        let path = path.display().to_string();
        match source.kind() {
            K::NotFound
            | K::NotADirectory
            | K::IsADirectory
            | K::PermissionDenied
            | K::InvalidInput
            | K::ReadOnlyFilesystem => CliError::Output { path, source },
            _ => CliError::Write { path, source },
        }
    })
}

/// Prints a command's result: pretty JSON under `--json`, else its text
/// for people.
fn print_result<T: serde::Serialize>(json: bool, result: &T, text: impl FnOnce(&T) -> String) {
    if json {
        outln!("{}", serde_json::to_string_pretty(result).unwrap_or_default());
    } else {
        out!("{}", text(result));
    }
}
