//! Sweeps (DESIGN §11): N seeded trials per strategy and uncertainty
//! level, the success rate of each (strategy, level) cell with its Wilson
//! 95 % interval, the mean motion (m) and robot time (s), and the failures
//! by cause.
//!
//! - [`strategy`]: what a trial runs (the taught open-loop program, the
//!   open-loop program of a net's most reliable path, and the place of the
//!   closed loop), and the per-trial result [`TrialResult`];
//! - [`seeds`]: the trial seeds, one per (level index, trial index), the
//!   same for every strategy (paired), disjoint from a net's particle seeds;
//! - [`setup`]: the arguments checked and the inputs loaded, the run;
//! - [`run`]: the work units (strategy, level, trial), shards of them, and
//!   running them in parallel, collected in unit order;
//! - [`report`]: the cells, the sweep's JSON and CSV files, the table, and
//!   the merge of shards;
//! - [`plot`]: the SVG plot of success rate against level.
//!
//! Reproducible from the seed alone: a trial's world depends on its seed
//! only, units are collected in their canonical order whatever the thread
//! count, and the cells are computed from the sorted per-trial records, so
//! the merge of shards is byte for byte the unsharded run. Wall times are
//! kept apart (`timing.json`), out of everything that is compared.

pub mod plot;
pub mod report;
pub mod run;
pub mod seeds;
pub mod setup;
pub mod strategy;

pub use report::{cells, merge, read_dir, write_dir, Cell, Settings, SweepReport, TrialRecord, SWEEP_FORMAT};
pub use run::{run_units, units, Shard, Unit};
pub use seeds::{net_seeds, trial_seed, trial_seeds, DEFAULT_SWEEP_SEED};
pub use setup::{default_program, Sweep, SweepConfig};
pub use strategy::{
    prepare, ClosedLoopFn, FitErrorRecord, Localisation, Strategy, Trial, TrialError, TrialResult,
    CLOSED_LOOP, CLOSED_LOOP_OBSERVED, STRATEGIES,
};

/// Why a sweep cannot run or its results cannot be read, merged or
/// written. Bad input ([`SweepError::is_bad_input`]) names the argument,
/// file or field.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A command-line argument out of its range.
    #[error("argument {name} = {value}: expected {expected}")]
    Argument {
        /// The argument, e.g. `--levels`.
        name: &'static str,
        /// Its value as given.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// The scene cannot be read or built.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The open-loop program cannot be read or does not fit the task.
    #[error(transparent)]
    Program(#[from] crate::pbd::ProgramError),
    /// The net file cannot be read, is broken or is stale.
    #[error(transparent)]
    NetFile(#[from] crate::net::NetError),
    /// The net is of another scene or task, or has no path for `net-path`.
    #[error("{file}: {problem}")]
    Net {
        /// The net file.
        file: String,
        /// What is wrong, naming the field.
        problem: String,
    },
    /// A strategy this build cannot run yet.
    #[error("--strategies: {strategy}: {why}")]
    NotAvailable {
        /// The strategy's name.
        strategy: &'static str,
        /// Why, and what to use instead.
        why: &'static str,
    },
    /// A sweep file that cannot be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: String,
        /// Why.
        source: std::io::Error,
    },
    /// A sweep file that is not a sweep's JSON.
    #[error("{file}: line {line}, column {column}: not a dlonet sweep: {what}")]
    Parse {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said.
        what: String,
    },
    /// Sweeps that cannot be merged, or a sweep file that contradicts
    /// itself: the file and the field.
    #[error("{file}: {field}: {problem}")]
    Merge {
        /// The file.
        file: String,
        /// The field (`settings.task`, `records[3].trial`).
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// A file that cannot be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file or folder.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The plot cannot be drawn.
    #[error("plot: {0}")]
    Plot(String),
    /// A trial that could not run (not a failed trial: those are results).
    #[error("strategy {strategy}, level {level}, trial {trial} (seed {seed}): {source}")]
    Trial {
        /// The strategy's name.
        strategy: &'static str,
        /// The level.
        level: f64,
        /// The trial index.
        trial: usize,
        /// The trial's seed.
        seed: u64,
        /// What the strategy said.
        source: TrialError,
    },
}

impl SweepError {
    /// Whether the error is bad input (exit 2) rather than a failure of the
    /// tool or the machine (exit 1). A trial error is bad input when the
    /// executor says so (a program step it cannot execute).
    pub fn is_bad_input(&self) -> bool {
        match self {
            SweepError::Write { .. } | SweepError::Plot(_) => false,
            SweepError::NetFile(e) => !matches!(e, crate::net::NetError::Write { .. }),
            SweepError::Trial { source, .. } => source.downcast_ref::<crate::exec::ExecError>().is_some(),
            _ => true,
        }
    }
}
