//! The navigation module (paper III, IV-C to IV-E): replaying interaction to robots in training
//! (timelines, the local expert, progressive goal cueing).

pub mod cueing;
pub mod data;
pub mod gail;
pub mod policy;
pub mod rollout;
pub mod train;

pub use cueing::{Cue, Cueing, Timeline, expert_goal};
