//! [`SimWorld`]: one rapier world with terrain and any number of robots, stepped at a fixed dt.

use super::robot::{NUM_FEET, PhysicalParams, RobotState, SimRobot};
use super::sensing::{self, HeightMap};
use super::terrain::{self, Terrain};
use crate::config::{GridConfig, RobotConfig, SceneConfig, SimConfig};
use crate::geom::{Pose, Quat, Vec3};
use crate::robot::RobotModel;
use rapier3d::prelude::*;
use std::sync::Arc;

/// A physics world: terrain, robots, the clock.
pub struct SimWorld {
    pub physics: PhysicsWorld,
    pub terrain: Terrain,
    pub robots: Vec<SimRobot>,
    cfg: SimConfig,
    robot_cfg: RobotConfig,
    model: Arc<RobotModel>,
    steps: u64,
}

impl SimWorld {
    /// A world with `scene`'s terrain and no robot yet.
    pub fn new(cfg: &SimConfig, robot_cfg: &RobotConfig, model: Arc<RobotModel>, scene: &SceneConfig) -> Self {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vec3::new(0.0, 0.0, -cfg.gravity_mps2);
        let p = &mut physics.integration_parameters;
        p.dt = cfg.dt_s;
        p.num_solver_iterations = cfg.solver_iterations;
        p.num_internal_pgs_iterations = cfg.internal_pgs_iterations;
        p.num_internal_stabilization_iterations = cfg.stabilization_iterations;
        p.warmstart_joints = cfg.warmstart_joints;
        p.max_ccd_substeps = usize::from(cfg.ccd);
        let terrain = terrain::build(&mut physics, scene);
        // One step of the terrain alone puts it in the broad phase, so scene queries see it at once.
        physics.step();
        Self { physics, terrain, robots: Vec::new(), cfg: cfg.clone(), robot_cfg: robot_cfg.clone(), model, steps: 0 }
    }

    /// Adds a robot standing at `world_from_base`; returns its index.
    pub fn add_robot(&mut self, world_from_base: Pose, params: PhysicalParams) -> usize {
        let r = SimRobot::build(
            &mut self.physics,
            self.model.clone(),
            &self.robot_cfg,
            self.cfg.joint_model,
            world_from_base,
            params,
        );
        if self.cfg.allow_sleeping {
            for h in r.body_handles() {
                if let Some(rb) = self.physics.bodies.get_mut(*h) {
                    *rb.activation_mut() = RigidBodyActivation::active();
                }
            }
        }
        self.robots.push(r);
        // Note: do not call `detect_collisions` here: run before the first step it consumes the "new
        // body" changes and the physics pipeline never simulates the robot (rapier 0.36).
        self.robots.len() - 1
    }

    /// The spawn pose of the robot config, shifted by `offset_xy` in m.
    pub fn spawn_pose(&self, offset_xy: [f32; 2]) -> Pose {
        let s = &self.robot_cfg.spawn;
        Pose::from_parts(
            Vec3::new(s.base_xy_m[0] + offset_xy[0], s.base_xy_m[1] + offset_xy[1], s.base_height_m),
            Quat::from_rotation_z(s.base_yaw_rad),
        )
    }

    /// Advances the physics by one dt.
    pub fn step(&mut self) {
        for r in &self.robots {
            r.apply_pd_torques(&mut self.physics);
        }
        self.physics.step();
        self.steps += 1;
    }

    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.cfg.dt_s as f64
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn dt_s(&self) -> f32 {
        self.cfg.dt_s
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    pub fn robot_config(&self) -> &RobotConfig {
        &self.robot_cfg
    }

    pub fn state(&self, robot: usize) -> RobotState {
        self.robots[robot].state(&self.physics)
    }

    pub fn set_targets(&mut self, robot: usize, targets: &[f32; 12]) {
        self.robots[robot].set_targets(&mut self.physics, targets);
    }

    /// The robot-centric heightmap on `grid` (defaults: the config's `heightmap`).
    pub fn heightmap(&self, robot: usize, grid: Option<&GridConfig>) -> HeightMap {
        let pose = *self.physics.bodies[self.robots[robot].base()].position();
        sensing::heightmap(&self.physics, grid.unwrap_or(&self.cfg.heightmap), &pose)
    }

    /// The binary obstacle map on the config's `obstacle_map` grid.
    pub fn obstacle_map(&self, robot: usize) -> Vec<u8> {
        self.heightmap(robot, Some(&self.cfg.obstacle_map)).obstacle_map(self.cfg.obstacle_threshold_m)
    }

    /// Which feet (FL, FR, RL, RR) touch anything.
    pub fn foot_contacts(&self, robot: usize) -> [bool; NUM_FEET] {
        let feet = self.robots[robot].foot_colliders();
        std::array::from_fn(|i| sensing::in_contact(&self.physics, feet[i]))
    }

    /// The horizontal speed of each foot's lowest point (where a foot on the ground touches it), m/s: 0 for a
    /// foot that rolls without slipping.
    pub fn foot_slip_mps(&self, robot: usize) -> [f32; NUM_FEET] {
        let feet = self.robots[robot].foot_colliders();
        std::array::from_fn(|i| {
            let c = &self.physics.colliders[feet[i]];
            let Some(body) = c.parent().map(|h| &self.physics.bodies[h]) else { return 0.0 };
            let lowest = c.compute_aabb().mins.z;
            let p = c.position().translation;
            body.velocity_at_point(Vec3::new(p.x, p.y, lowest)).truncate().length()
        })
    }

    /// Contact force on each foot during the last step, N.
    pub fn foot_forces_n(&self, robot: usize) -> [f32; NUM_FEET] {
        let feet = self.robots[robot].foot_colliders();
        std::array::from_fn(|i| sensing::contact_force_n(&self.physics, feet[i], self.cfg.dt_s))
    }

    /// Number of robot colliders other than feet touching the terrain (trunk, thigh or calf collisions).
    pub fn body_collisions(&self, robot: usize) -> usize {
        let r = &self.robots[robot];
        let feet = r.foot_colliders();
        r.colliders().filter(|(h, _)| !feet.contains(h)).filter(|(h, _)| sensing::in_contact(&self.physics, *h)).count()
    }

    /// Whether any foot of a robot touches an obstacle (not the ground), e.g. steps on a tire.
    pub fn touches_obstacle(&self, robot: usize) -> bool {
        self.robots[robot].foot_colliders().iter().any(|f| {
            self.physics
                .narrow_phase
                .contact_pairs_with(*f)
                .filter(|p| p.manifolds().iter().any(|m| m.points.iter().any(|pt| pt.dist <= 1e-3)))
                .any(|p| {
                    let other = if p.collider1 == *f { p.collider2 } else { p.collider1 };
                    self.terrain.obstacle_of(other).is_some()
                })
        })
    }

    /// Pins a robot's base in place (or frees it): for actuator tests with the legs in the air.
    pub fn fix_base(&mut self, robot: usize, fixed: bool) {
        let h = self.robots[robot].base();
        if let Some(rb) = self.physics.bodies.get_mut(h) {
            let t = if fixed { RigidBodyType::Fixed } else { RigidBodyType::Dynamic };
            rb.set_body_type(t, true);
        }
    }

    /// Pushes a robot: adds `dv_world` (m/s) to its base velocity.
    pub fn push(&mut self, robot: usize, dv_world: Vec3) {
        self.robots[robot].push(&mut self.physics, dv_world);
    }

    /// Puts a robot back at `world_from_base`, standing, at rest.
    pub fn reset_robot(&mut self, robot: usize, world_from_base: Pose) {
        self.robots[robot].reset(&mut self.physics, world_from_base);
    }

    /// Puts a robot back at `world_from_base` with the given joint positions (default standing), at rest.
    pub fn reset_robot_with_joints(&mut self, robot: usize, world_from_base: Pose, joints: Option<&[f32; 12]>) {
        self.robots[robot].reset_with_joints(&mut self.physics, world_from_base, joints);
    }

    /// Changes a robot's physical parameters (domain randomisation).
    pub fn set_params(&mut self, robot: usize, params: PhysicalParams) {
        self.robots[robot].set_params(&mut self.physics, params);
    }

    /// Total mechanical energy of a robot: kinetic + gravitational potential, J, from the robot model's
    /// masses and inertias (with the robot's randomised parameters), not from rapier's lazily updated copy.
    pub fn mechanical_energy_j(&self, robot: usize) -> f32 {
        let g = self.cfg.gravity_mps2;
        let r = &self.robots[robot];
        let p = r.params();
        r.model()
            .bodies
            .iter()
            .zip(r.body_handles())
            .enumerate()
            .map(|(i, (b, h))| {
                let rb = &self.physics.bodies[*h];
                let (mut m, mut com) = (b.inertial.mass_kg, b.inertial.com_in_body);
                if i == 0 {
                    m += p.added_mass_kg;
                    com += p.com_offset_m;
                }
                let inertia = b.inertial.inertia * p.inertia_scale;
                let pose = rb.position();
                let w_body = pose.rotation.inverse() * rb.angvel();
                let com_world = pose.transform_point(com);
                // rapier's linvel is the velocity of the body's centre of mass, the same point.
                let v = rb.linvel();
                0.5 * m * v.length_squared() + 0.5 * w_body.dot(inertia * w_body) + m * g * com_world.z
            })
            .sum()
    }
}
