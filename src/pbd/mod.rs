//! Programming by demonstration (DESIGN §8, the paper's §4-6): from a
//! demonstrated gripper trajectory to a task program like Fig. 7.

pub mod demo;
pub mod program;
pub mod segment;
pub mod teach;

pub use demo::{DemoError, DemoSample, Demonstration};
pub use program::{Command, PoseRecord, Program, ProgramError, ProgramStep, PROGRAM_FORMAT};
pub use teach::{teach, Taught, TeachError, TeachSettings};
