//! dlonet: environment-guided handling of deformable linear objects (DLOs).
//!
//! The pipeline, one module per stage (see `DESIGN.md` §2 of the project):
//! [`scene`] (polyhedral environment and its named features), [`dlo`] (the
//! immutable cable model), [`sim`] (quasi-static cable simulation with contact
//! and friction), [`contact`] (contact situations), [`skills`] (guarded
//! moves), [`pbd`] (teaching), [`exec`] (open-loop execution), [`net`] (the
//! net of contact situations), [`sweep`] (success rates over seeded trials)
//! and [`cli`] (the command line). SI units throughout.

// `!(x > 0.0)` is how input checks here reject NaN along with the bad
// values; clippy's rewrite to partial_cmp would hide that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cli;
pub mod contact;
pub mod dlo;
pub mod exec;
pub mod explore;
pub mod io;
pub mod navigate;
pub mod net;
pub mod pbd;
pub mod render;
pub mod report;
pub mod scene;
pub mod sim;
pub mod skills;
pub mod sweep;
