//! The velocity tracker contract: at 50 Hz, from proprioception, the command and the terrain scan, the
//! 12 joint position targets the PD actuators track. Anything that walks can stand behind it: a learned
//! policy, the model-based trot controller here, or a robot's own walking controller.

use super::planner::VelocityCommand;
use crate::sim::{HeightMap, NUM_FEET, NUM_JOINTS, RobotState, SimWorld};

/// What a tracker sees each control period.
#[derive(Debug, Clone, Copy)]
pub struct TrackerInput<'a> {
    pub state: &'a RobotState,
    pub command: VelocityCommand,
    /// The robot-centric heightmap (the simulator's `heightmap` grid).
    pub heightmap: &'a HeightMap,
    pub foot_contacts: [bool; NUM_FEET],
    /// The standing joint positions, rad.
    pub default_joint_pos_rad: &'a [f32; NUM_JOINTS],
}

/// What the simulator senses of one robot for a tracker; [`Sensed::input`] lends it with a command.
#[derive(Debug, Clone)]
pub struct Sensed {
    pub state: RobotState,
    pub heightmap: HeightMap,
    pub foot_contacts: [bool; NUM_FEET],
    pub default_joint_pos_rad: [f32; NUM_JOINTS],
}

impl Sensed {
    /// Reads robot `robot` of `world`: state, the `heightmap` grid's scan, contacts.
    pub fn read(world: &SimWorld, robot: usize) -> Self {
        Self {
            state: world.state(robot),
            heightmap: world.heightmap(robot, None),
            foot_contacts: world.foot_contacts(robot),
            default_joint_pos_rad: *world.robots[robot].default_joint_pos(),
        }
    }

    pub fn input(&self, command: VelocityCommand) -> TrackerInput<'_> {
        TrackerInput {
            state: &self.state,
            command,
            heightmap: &self.heightmap,
            foot_contacts: self.foot_contacts,
            default_joint_pos_rad: &self.default_joint_pos_rad,
        }
    }
}

/// Turns velocity commands into joint targets.
pub trait VelocityTracker: Send {
    /// A name for reports.
    fn name(&self) -> String;
    /// Forget internal state (gait phase, action history): the robot was reset.
    fn reset(&mut self);
    /// Joint position targets for the next control period, rad.
    fn act(&mut self, input: &TrackerInput) -> [f32; NUM_JOINTS];
}

impl VelocityTracker for Box<dyn VelocityTracker> {
    fn name(&self) -> String {
        (**self).name()
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn act(&mut self, input: &TrackerInput) -> [f32; NUM_JOINTS] {
        (**self).act(input)
    }
}
