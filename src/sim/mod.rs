//! Quasi-static cable simulation with contact and friction.

pub mod env;

pub use env::{Environment, FreeSpace, Proximity};
