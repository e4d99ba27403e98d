//! The quadruped simulator on rapier3d: z up, dt 0.005 s, PD-actuated joints, terrain and obstacles,
//! heightmap sensing, domain randomisation, and many robots in parallel.

mod batch;
pub mod pattern;
mod randomize;
mod robot;
pub mod scripted;
mod sensing;
pub mod setup;
mod terrain;
mod world;

pub use batch::{BatchSim, Layout};
pub use randomize::{PushSchedule, sample_params};
pub use robot::{NUM_FEET, NUM_JOINTS, PhysicalParams, RobotState, SimRobot};
pub use sensing::{HeightMap, axis_sample, axis_spacing, grid_points};
pub use setup::Setup;
pub use terrain::{ROBOT_GROUP, TERRAIN_GROUP, Terrain};
pub use world::SimWorld;
