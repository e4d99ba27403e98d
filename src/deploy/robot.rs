//! Robots behind one trait: what `lure deploy` drives. `sim` is the rapier robot stepped in real time and
//! seen only through simulated sensors ([`SimSensors`]); `dry-run` has no robot and reports a robot standing
//! still, so the whole loop runs and logs what it would send.

use super::estimator::Proprioception;
use super::sim_sensors::{MocapSample, SimSensors};
use crate::config::DeployConfig;
use crate::geom::{Pose, Quat, Vec3};
use crate::sim::{NUM_FEET, NUM_JOINTS, PhysicalParams, Setup, SimWorld};

/// What the runtime sends each control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointCommand {
    /// Position targets for the PD loop, rad.
    Targets([f32; NUM_JOINTS]),
    /// Zero stiffness, damping only: what a fault ends in.
    Damp,
}

/// What a robot reports back.
#[derive(Debug, Clone)]
pub struct RobotReading {
    pub proprio: Proprioception,
    /// Mocap poses of the robot's own rigid body, where the robot provides them (the simulator's mocap).
    pub mocap: Vec<MocapSample>,
    /// The robot's clock, s.
    pub t_s: f64,
}

/// A robot the runtime drives.
pub trait Robot {
    fn name(&self) -> String;
    /// Runs the robot up to `t_s` of the session clock (the simulator steps its physics in real time), at
    /// most `max_steps` physics steps (a stalled process does not make the simulator race); the steps taken.
    fn advance(&mut self, t_s: f64, max_steps: usize) -> anyhow::Result<usize>;
    fn read(&mut self) -> anyhow::Result<RobotReading>;
    fn send(&mut self, cmd: &JointCommand) -> anyhow::Result<()>;
    /// Whether the robot's pose comes with the robot (`sim`) rather than from its rigid body in the mocap
    /// stream (which is then ignored).
    fn own_mocap(&self) -> bool;
    /// The true pose, where there is one to compare with (the simulator), for the log.
    fn true_pose(&self) -> Option<Pose> {
        None
    }
    /// Whether a foot is on an obstacle, where that is known (the simulator), for the log.
    fn touches_obstacle(&self) -> Option<bool> {
        None
    }
    /// What the robot's link counts, for the status line.
    fn status(&self) -> Option<String> {
        None
    }
}

/// The simulated robot.
pub struct SimRobotIo {
    world: SimWorld,
    sensors: SimSensors,
    command: JointCommand,
}

impl SimRobotIo {
    pub fn new(setup: &Setup, cfg: &DeployConfig, seed: u64) -> Self {
        let mut world = SimWorld::new(&setup.sim_cfg, &setup.robot_cfg, setup.model.clone(), &setup.scene);
        let mut start = world.spawn_pose(cfg.sim_start_xy_m);
        start.rotation = Quat::from_rotation_z(cfg.sim_start_yaw_rad);
        world.add_robot(start, PhysicalParams::nominal(&setup.robot_cfg));
        let default = *world.robots[0].default_joint_pos();
        Self { world, sensors: SimSensors::new(&cfg.sim_sensors, seed), command: JointCommand::Targets(default) }
    }
}

impl Robot for SimRobotIo {
    fn name(&self) -> String {
        "sim (real-time rapier, simulated sensors)".into()
    }

    fn advance(&mut self, t_s: f64, max_steps: usize) -> anyhow::Result<usize> {
        let dt = f64::from(self.world.dt_s());
        let mut steps = 0;
        while self.world.time_s() + 0.5 * dt <= t_s && steps < max_steps {
            if let JointCommand::Damp = self.command {
                // Targets at the joints' own positions: the PD law's stiffness does nothing, its damping acts.
                let q = self.world.state(0).joint_pos_rad;
                self.world.set_targets(0, &q);
            }
            self.world.step();
            self.sensors.after_physics_step(&self.world, 0);
            steps += 1;
        }
        Ok(steps)
    }

    fn read(&mut self) -> anyhow::Result<RobotReading> {
        let t_s = self.world.time_s();
        Ok(RobotReading {
            proprio: self.sensors.proprioception(&self.world, 0),
            mocap: self.sensors.mocap_arrived(t_s),
            t_s,
        })
    }

    fn send(&mut self, cmd: &JointCommand) -> anyhow::Result<()> {
        self.command = *cmd;
        if let JointCommand::Targets(t) = cmd {
            self.world.set_targets(0, t);
        }
        Ok(())
    }

    fn own_mocap(&self) -> bool {
        true
    }

    fn true_pose(&self) -> Option<Pose> {
        Some(self.world.state(0).world_from_base)
    }

    fn touches_obstacle(&self) -> Option<bool> {
        Some(self.world.touches_obstacle(0))
    }
}

/// No robot: it stands still at the standing pose (joints, level IMU, feet down) and takes every command.
pub struct DryRun {
    joints: [f32; NUM_JOINTS],
    t_s: f64,
}

impl DryRun {
    pub fn new(standing: [f32; NUM_JOINTS]) -> Self {
        Self { joints: standing, t_s: 0.0 }
    }
}

impl Robot for DryRun {
    fn name(&self) -> String {
        "dry-run (no robot; what would be sent is logged)".into()
    }

    fn advance(&mut self, t_s: f64, _max_steps: usize) -> anyhow::Result<usize> {
        self.t_s = self.t_s.max(t_s);
        Ok(0)
    }

    fn read(&mut self) -> anyhow::Result<RobotReading> {
        Ok(RobotReading {
            proprio: Proprioception {
                gyro_radps: Vec3::ZERO,
                accel_mps2: Vec3::new(0.0, 0.0, 9.81),
                joint_pos_rad: self.joints,
                joint_vel_radps: [0.0; NUM_JOINTS],
                foot_contacts: [true; NUM_FEET],
            },
            mocap: Vec::new(),
            t_s: self.t_s,
        })
    }

    fn send(&mut self, _cmd: &JointCommand) -> anyhow::Result<()> {
        Ok(())
    }

    fn own_mocap(&self) -> bool {
        false
    }
}
