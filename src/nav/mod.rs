//! The navigation module (paper III, IV-C to IV-E): the policy and its inputs (`policy`), replaying an
//! episode's interaction to robots (`cueing`: timelines, the local expert, progressive goal cueing), robots
//! driven through reconstructed scenes (`rollout`), training data and fitting (`data`), and the methods:
//! LURE, DAgger and BC (`train`) and GAIL (`gail`).

pub mod cueing;
pub mod data;
pub mod gail;
pub mod policy;
pub mod rollout;
pub mod train;

pub use cueing::{Cue, Cueing, Timeline, expert_goal, expert_goal_on_path};
