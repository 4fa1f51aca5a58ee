//! dlonet: environment-guided handling of deformable linear objects (DLOs).
//!
//! The pipeline, one module per stage (see `DESIGN.md` §2 of the project):
//! [`scene`] (polyhedral environment and its named features), [`dlo`] (the
//! immutable cable model), [`sim`] (quasi-static cable simulation with contact
//! and friction), and [`cli`] (the command line). SI units throughout.

pub mod cli;
pub mod contact;
pub mod dlo;
pub mod io;
pub mod render;
pub mod scene;
pub mod sim;
