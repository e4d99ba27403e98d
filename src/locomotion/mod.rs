//! Locomotion (paper IV-A): the velocity planner turns a navigation goal into a velocity command, a
//! velocity tracker turns the command into joint targets at 50 Hz.

pub mod planner;

pub use planner::{VelocityCommand, plan};
pub mod tracker;
pub mod trot;

pub use tracker::{Sensed, TrackerInput, VelocityTracker};
pub use trot::{TrotController, TrotParams};
pub mod closed_loop;
pub mod env;
pub mod eval;
pub mod integral;
pub mod obs;
pub mod policy;
pub mod ppo;
pub mod rollout;
pub mod train;
