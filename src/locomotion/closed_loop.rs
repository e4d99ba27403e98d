//! The one closed loop (DESIGN "The one loop"): at 10 Hz a goal source proposes each robot's goal; the
//! velocity planner turns it into a command every control period (50 Hz), the tracker into joint targets,
//! the simulator steps (200 Hz). The rod handler (`collect --synthetic`), a live rod (`collect --robot
//! sim`), the local expert and the policies (`train nav`, `eval nav`, `deploy`) differ only in the source.

use super::planner::{VelocityCommand, plan};
use super::rollout::{act, step_physics};
use super::tracker::VelocityTracker;
use crate::config::PlannerConfig;
use crate::geom::Vec3;
use crate::sim::SimWorld;

/// Control periods per navigation period: 5 x 0.02 s = 10 Hz.
pub const NAV_DECIMATION: usize = 5;

/// Proposes every robot's goal at the navigation rate, in one call (so a policy runs one batched forward
/// pass for all robots).
pub trait GoalSource {
    /// Writes each robot's goal into `out` (one slot per robot; world frame, z ignored; `None`: stand).
    fn goals(&mut self, world: &SimWorld, out: &mut [Option<Vec3>]) -> anyhow::Result<()>;
}

/// One goal for every robot, or none (stand): a held rod, a live rod.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Held(pub Option<Vec3>);

impl GoalSource for Held {
    fn goals(&mut self, _world: &SimWorld, out: &mut [Option<Vec3>]) -> anyhow::Result<()> {
        out.fill(self.0);
        Ok(())
    }
}

/// Robots in a world, each with its tracker, driven toward goals.
pub struct ClosedLoop<T: VelocityTracker> {
    pub world: SimWorld,
    pub trackers: Vec<T>,
    pub planner: PlannerConfig,
    /// The goals of the current navigation period.
    pub goals: Vec<Option<Vec3>>,
    /// The last velocity commands.
    pub commands: Vec<VelocityCommand>,
}

impl<T: VelocityTracker> ClosedLoop<T> {
    /// `world` holds the robots already; one tracker per robot.
    pub fn new(world: SimWorld, mut trackers: Vec<T>, planner: PlannerConfig) -> Self {
        for t in &mut trackers {
            t.reset();
        }
        let n = trackers.len();
        Self { world, trackers, planner, goals: vec![None; n], commands: vec![VelocityCommand::default(); n] }
    }

    /// One navigation period (0.1 s): ask `source` for every robot's goal, then run the control periods.
    pub fn nav_step(&mut self, source: &mut dyn GoalSource) -> anyhow::Result<()> {
        self.ask(source)?;
        self.nav_period();
        Ok(())
    }

    /// Asks `source` for every robot's goal (held until the next ask).
    pub fn ask(&mut self, source: &mut dyn GoalSource) -> anyhow::Result<()> {
        source.goals(&self.world, &mut self.goals)
    }

    /// The control periods of one navigation period toward the held goals.
    pub fn nav_period(&mut self) {
        for _ in 0..NAV_DECIMATION {
            self.control_step();
        }
    }

    /// One control period toward the held goals.
    pub fn control_step(&mut self) {
        for (i, tracker) in self.trackers.iter_mut().enumerate() {
            let pose = self.world.state(i).world_from_base;
            let command = match self.goals[i] {
                Some(g) => plan(&self.planner, &pose, Vec3::new(g.x, g.y, pose.translation.z)),
                None => VelocityCommand { stand: true, ..VelocityCommand::default() },
            };
            self.commands[i] = command;
            act(&mut self.world, i, tracker, command);
        }
        step_physics(&mut self.world);
    }
}
