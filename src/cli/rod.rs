//! `dlonet rod`: the cable on its own (cantilever equilibrium, EI calibration).

use clap::{Args, Subcommand};

use super::CliError;
use crate::sim::cantilever::{calibrate_bending_stiffness, CalibrationError, CantileverSpec};
use crate::sim::StepStatus;

/// Arguments of `dlonet rod`.
#[derive(Debug, Args)]
pub struct RodArgs {
    /// What to compute.
    #[command(subcommand)]
    pub command: RodCommand,
}

/// The `rod` subcommands.
#[derive(Debug, Subcommand)]
pub enum RodCommand {
    /// Static equilibrium of a horizontal cantilever from straight (clamp at
    /// the origin pointing +x, gravity -z).
    #[command(allow_negative_numbers = true)]
    Cantilever {
        /// Length, m.
        #[arg(long)]
        length: f64,
        /// Bending stiffness EI, N m^2.
        #[arg(long)]
        ei: f64,
        /// Mass per length, kg/m.
        #[arg(long)]
        mass_per_length: f64,
        /// Number of segments.
        #[arg(long, default_value_t = 50)]
        segments: usize,
        /// Downward force at the free end, N.
        #[arg(long, default_value_t = 0.0)]
        tip_load: f64,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// The EI that makes a horizontal cantilever sag by a measured amount.
    #[command(allow_negative_numbers = true)]
    Calibrate {
        /// Length, m.
        #[arg(long)]
        length: f64,
        /// Mass per length, kg/m.
        #[arg(long)]
        mass_per_length: f64,
        /// Measured tip sag below the clamp, m.
        #[arg(long)]
        sag: f64,
        /// Number of segments.
        #[arg(long, default_value_t = 50)]
        segments: usize,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
}

fn to_json<T: serde::Serialize>(v: &T) -> String {
    // Serialising plain structs of numbers cannot fail.
    serde_json::to_string_pretty(v).unwrap_or_default()
}

/// Runs `dlonet rod ...`.
pub fn run(args: RodArgs) -> Result<(), CliError> {
    match args.command {
        RodCommand::Cantilever { length, ei, mass_per_length, segments, tip_load, json } => {
            let spec = CantileverSpec { length, bending_stiffness: ei, mass_per_length, segments, tip_load };
            let s = spec.solve().map_err(|source| CliError::Rod { source })?;
            if s.status != StepStatus::Converged {
                return Err(CliError::Solver { what: format!("cantilever equilibrium: {:?}", s.status) });
            }
            if json {
                outln!("{}", to_json(&s));
            } else {
                outln!("tip        [{:.6}, {:.6}, {:.6}] m", s.tip[0], s.tip[1], s.tip[2]);
                outln!("iterations {}", s.iterations);
                outln!("residual   {:.3e} N", s.residual);
                outln!("seconds    {:.6}", s.seconds);
            }
            Ok(())
        }
        RodCommand::Calibrate { length, mass_per_length, sag, segments, json } => {
            let c =
                calibrate_bending_stiffness(length, mass_per_length, sag, segments).map_err(|e| match e {
                    CalibrationError::Input(source) => CliError::Rod { source },
                    other => CliError::Solver { what: other.to_string() },
                })?;
            if json {
                outln!("{}", to_json(&c));
            } else {
                outln!("ei      {:.6e} N m^2", c.ei);
                outln!("sag     {:.6} m", c.sag);
                outln!("solves  {}", c.solves);
                outln!("seconds {:.4}", c.seconds);
            }
            Ok(())
        }
    }
}
