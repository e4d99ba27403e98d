//! The navigation module (paper III, IV-C to IV-E): the policy (`policy`) and its input contract (`obs`),
//! replaying an episode's interaction to robots (`cueing`: timelines, the local expert, progressive goal
//! cueing), episodes made ready to simulate (`episode`), the goal sources (`source`) and rollouts
//! (`rollout`), training data and fitting (`data`), the data set a command reads (`context`), and the
//! methods: LURE, DAgger and BC (`train`, over `rounds`) and GAIL (`gail`).

pub mod context;
pub mod cueing;
pub mod data;
pub mod episode;
pub mod gail;
pub mod obs;
pub mod policy;
pub mod rollout;
pub mod rounds;
pub mod source;
pub mod train;

pub use cueing::{Cue, Cueing, Timeline, expert_goal, expert_goal_on_path};
