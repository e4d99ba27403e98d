//! Evaluation of navigation: the paper's protocol (V-C) with the scenarios' success criteria
//! ([`crate::scenario::success`]), reports and plots.

pub mod course;
pub mod nav;
pub mod paper;
pub mod report;
pub mod run_plot;
pub mod shard;
pub mod wordings;
