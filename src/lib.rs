//! lure: teach a quadruped agile navigation by luring (LURE), from simulation to deployment.
//!
//! The crate is one binary, `lure`, over this library. The modules follow the pipeline's stages; see
//! the README for the commands and `configs/` for every tunable.

pub mod cli;
pub mod config;
pub mod geom;
pub mod rng;
pub mod robot;
pub mod sim;
