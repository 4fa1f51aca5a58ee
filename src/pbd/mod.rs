//! Programming by demonstration (DESIGN §8, the paper's §4-6): from a
//! demonstrated gripper trajectory to a task program like Fig. 7.

pub mod program;

pub use program::{Command, PoseRecord, Program, ProgramError, ProgramStep, PROGRAM_FORMAT};
