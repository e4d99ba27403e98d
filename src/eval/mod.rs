//! Evaluation of navigation: the paper's success criteria per scenario (V-C) on trajectories.

pub mod nav;
pub mod report;
pub mod run_plot;
pub mod success;

pub use success::{FailureKind, Outcome, success, success_reference};
