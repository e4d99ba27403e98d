//! The 50 Hz control loop under everything that walks: every control period, read the robot's state,
//! scan and contacts, ask the tracker for joint targets, hold them for `decimation` physics steps.

use super::planner::VelocityCommand;
use super::tracker::{Sensed, VelocityTracker};
use crate::sim::SimWorld;

/// Physics steps per control period: 4 x 0.005 s = 50 Hz, the simulator's own update rate for joint targets
/// (the scripted pattern's too, so `lure sim --tracker` runs a tracker at its rate).
pub const DECIMATION: usize = crate::sim::scripted::DECIMATION as usize;

/// One control period for robot `robot` of `world`: the tracker acts, then the physics steps.
/// (With several robots in a world, call [`act`] for each, then [`step_physics`] once.)
pub fn control_step(world: &mut SimWorld, robot: usize, tracker: &mut dyn VelocityTracker, command: VelocityCommand) {
    act(world, robot, tracker, command);
    step_physics(world);
}

/// The tracker's joint targets for the coming period, applied to the robot.
pub fn act(world: &mut SimWorld, robot: usize, tracker: &mut dyn VelocityTracker, command: VelocityCommand) {
    let sensed = Sensed::read(world, robot);
    let input = sensed.input(command);
    let targets = tracker.act(&input);
    world.set_targets(robot, &targets);
}

/// The physics steps of one control period.
pub fn step_physics(world: &mut SimWorld) {
    for _ in 0..DECIMATION {
        world.step();
    }
}
