//! lure: teach a quadruped agile navigation by luring (LURE), from simulation to deployment.
//!
//! The crate is one binary, `lure`, over this library. The modules follow the pipeline's stages; see
//! the README for the commands and `configs/` for every tunable.

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cli;
pub mod cluster;
pub mod config;
pub mod deploy;
pub mod eval;
pub mod geom;
pub mod human;
pub mod interaction;
pub mod live;
pub mod locomotion;
pub mod log;
pub mod mocap;
pub mod nav;
pub mod nn;
pub mod rng;
pub mod robot;
pub mod scenario;
pub mod scene;
pub mod sim;
