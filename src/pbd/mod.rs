//! Programming by demonstration (DESIGN §8, the paper's §4-6): from a
//! demonstrated gripper trajectory to a task program like Fig. 7.
//!
//! [`demo`] reads demonstrations and [`family`] generates them; teaching is
//! a forward pipeline of stages, one module each ([`teach()`] chains them):
//! [`trace`] → [`runs`] → [`pieces`] → [`steps`] → [`sizing`] → [`replay`].
//! [`program`] is what comes out, the file `dlonet exec` reads.

pub mod demo;
pub mod family;
pub mod pieces;
pub mod program;
pub mod replay;
pub mod runs;
pub mod sizing;
pub mod steps;
pub mod teach;
pub mod trace;

pub use demo::{DemoError, DemoSample, Demonstration};
pub use program::{Command, PoseRecord, Program, ProgramError, ProgramStep, PROGRAM_FORMAT};
pub use teach::{teach, Taught, TeachError, TeachSettings};
