//! One robot in a rapier world: bodies, colliders and joints from a [`RobotModel`], PD actuation by
//! rapier's force-based joint motors, and the joint and base state read back.
//!
//! PD actuation, tau = clip(kp (q* - q) - kd qdot, +-effort), in one of two ways (robot config
//! `pd.actuation`): explicit, the torque computed from the joint state before every physics step and
//! applied to the joint's two bodies, as the robot's motor drivers do; or implicit, rapier's force-based
//! joint motor (a spring-damper row in the solver, its impulse clipped to the effort limit).
//!
//! Joint coordinates: rapier measures a joint's angle (and applies its limits) within +-pi of the joint
//! frames' zero, so each joint's frames are built with the zero in the middle of its range:
//! `q = q_mid + angle`. Every Go2 range is under 2 pi, so no reading ever crosses the wrap (the rear
//! thighs' -0.52..4.54 rad would, measured from standing).

use super::terrain::{ROBOT_GROUP, TERRAIN_GROUP};
use crate::config::{Actuation, JointModel as JointFormulation, RobotConfig};
use crate::geom::{Pose, Quat, Vec3, wrap_angle};
use crate::robot::{RobotModel, Shape};
use rapier3d::math::Matrix as Mat3;
use rapier3d::prelude::*;
use std::f32::consts::FRAC_PI_2;
use std::sync::Arc;

/// Number of actuated joints of a quadruped.
pub const NUM_JOINTS: usize = 12;
/// Number of feet.
pub const NUM_FEET: usize = 4;

/// Per-robot physical parameters: what domain randomisation changes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicalParams {
    /// Mass added to the base, kg.
    pub added_mass_kg: f32,
    /// Offset of the base's centre of mass, m, base frame.
    pub com_offset_m: Vec3,
    /// Factor on every body's inertia tensor.
    pub inertia_scale: f32,
    /// Friction coefficient of every robot collider.
    pub friction: f32,
    /// Factor on PD gains and torque limits.
    pub motor_strength: f32,
}

impl PhysicalParams {
    /// The nominal robot of `cfg`.
    pub fn nominal(cfg: &RobotConfig) -> Self {
        Self {
            added_mass_kg: 0.0,
            com_offset_m: Vec3::ZERO,
            inertia_scale: 1.0,
            friction: cfg.collision.friction,
            motor_strength: 1.0,
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum JointHandle {
    Impulse(ImpulseJointHandle),
    Multibody(MultibodyJointHandle),
}

/// A joint's fixed data for read-back: the joint frame in the parent and in the child body.
#[derive(Debug, Clone, Copy)]
struct JointFrames {
    parent_rot: Quat,
    child_rot: Quat,
}

/// Kinematic and dynamic state of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    pub world_from_base: Pose,
    pub base_linvel_world: Vec3,
    pub base_angvel_world: Vec3,
    pub joint_pos_rad: [f32; NUM_JOINTS],
    pub joint_vel_radps: [f32; NUM_JOINTS],
}

impl RobotState {
    pub fn base_linvel_in_base(&self) -> Vec3 {
        self.world_from_base.rotation.inverse() * self.base_linvel_world
    }

    pub fn base_angvel_in_base(&self) -> Vec3 {
        self.world_from_base.rotation.inverse() * self.base_angvel_world
    }
}

/// A robot living in a [`PhysicsWorld`].
#[derive(Debug, Clone)]
pub struct SimRobot {
    model: Arc<RobotModel>,
    bodies: Vec<RigidBodyHandle>,
    /// Colliders per body, with the link each came from.
    colliders: Vec<Vec<(ColliderHandle, String)>>,
    feet: [ColliderHandle; NUM_FEET],
    joints: Vec<JointHandle>,
    frames: Vec<JointFrames>,
    default_q: [f32; NUM_JOINTS],
    /// Joint angle at rapier's zero: the middle of each joint's range (standing for unlimited joints).
    ref_q: [f32; NUM_JOINTS],
    kp: f32,
    kd: f32,
    armature: f32,
    actuation: Actuation,
    params: PhysicalParams,
    targets: [f32; NUM_JOINTS],
}

fn collider_for(shape: Shape, replace_cylinder_with_capsule: bool) -> (ColliderBuilder, Quat) {
    match shape {
        Shape::Box { half_extents: h } => (ColliderBuilder::cuboid(h.x, h.y, h.z), Quat::IDENTITY),
        Shape::Sphere { radius } => (ColliderBuilder::ball(radius), Quat::IDENTITY),
        Shape::Capsule { radius, half_length } => (ColliderBuilder::capsule_z(half_length, radius), Quat::IDENTITY),
        Shape::Cylinder { radius, half_length } if replace_cylinder_with_capsule => {
            (ColliderBuilder::capsule_z(half_length, radius), Quat::IDENTITY)
        }
        // rapier cylinders run along local y; URDF cylinders along z.
        Shape::Cylinder { radius, half_length } => {
            (ColliderBuilder::cylinder(half_length, radius), Quat::from_rotation_x(FRAC_PI_2))
        }
    }
}

impl SimRobot {
    /// Builds the robot into `world` with its base at `world_from_base` and joints at the config's
    /// default positions.
    pub fn build(
        world: &mut PhysicsWorld,
        model: Arc<RobotModel>,
        cfg: &RobotConfig,
        formulation: JointFormulation,
        world_from_base: Pose,
        params: PhysicalParams,
    ) -> Self {
        let default_q: [f32; NUM_JOINTS] = cfg.standing_rad();
        let poses = model.forward_kinematics(world_from_base, &default_q);
        // rapier measures joint angles within +-pi of its zero, limits included: put the zero in the middle
        // of each joint's range (every range is under 2 pi), so q = ref_q + angle never wraps.
        let ref_q: [f32; NUM_JOINTS] = std::array::from_fn(|i| {
            let j = &model.joints[i];
            if j.lower_rad.is_finite() && j.upper_rad.is_finite() {
                0.5 * (j.lower_rad + j.upper_rad)
            } else {
                default_q[i]
            }
        });
        let robot_filter = if cfg.collision.self_collisions { TERRAIN_GROUP | ROBOT_GROUP } else { TERRAIN_GROUP };
        let groups = InteractionGroups::new(ROBOT_GROUP, robot_filter, InteractionTestMode::And);

        let mut bodies = Vec::with_capacity(model.bodies.len());
        let mut colliders = Vec::with_capacity(model.bodies.len());
        for (b, pose) in model.bodies.iter().zip(&poses) {
            let rb = RigidBodyBuilder::dynamic().pose(*pose).can_sleep(false);
            let handle = world.insert_body(rb);
            let mut cs = Vec::with_capacity(b.colliders.len());
            for c in &b.colliders {
                let (builder, fix) = collider_for(c.shape, cfg.collision.replace_cylinder_with_capsule);
                let local = Pose::from_parts(c.body_from_shape.translation, c.body_from_shape.rotation * fix);
                let builder = builder.position(local).density(0.0).friction(params.friction).collision_groups(groups);
                cs.push((world.insert_collider(builder, Some(handle)), c.link.clone()));
            }
            bodies.push(handle);
            colliders.push(cs);
        }
        let feet = std::array::from_fn(|i| {
            let (body, link) = &model.feet[i];
            colliders[*body]
                .iter()
                .find(|(_, l)| l == link)
                .map(|(h, _)| *h)
                .unwrap_or_else(|| unreachable!("robot::load checks that every foot link has a collider"))
        });

        let kp = cfg.pd.kp_nm_per_rad;
        let kd = cfg.pd.kd_nm_s_per_rad;
        let mut joints = Vec::with_capacity(NUM_JOINTS);
        let mut frames = Vec::with_capacity(NUM_JOINTS);
        // Multibody links must be inserted parents first.
        let order = model.topological_joint_order();
        let mut slots: Vec<Option<(JointHandle, JointFrames)>> = vec![None; NUM_JOINTS];
        for &i in &order {
            let j = &model.joints[i];
            let align = GenericJoint::complete_ang_frame(j.axis);
            // Frame 1 in the parent at the standing angle, frame 2 in the child: angle 0 = standing.
            let stand = Quat::from_axis_angle(j.axis, ref_q[i]);
            let frame1 =
                Pose::from_parts(j.parent_from_joint.translation, j.parent_from_joint.rotation * stand * align);
            let frame2 = Pose::from_parts(Vec3::ZERO, align);
            let effort = j.effort_nm * cfg.pd.effort_scale * params.motor_strength;
            let mut builder = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(frame1)
                .local_frame2(frame2)
                .contacts_enabled(false);
            if cfg.pd.actuation == Actuation::Implicit {
                let (kp, kd) = (kp * params.motor_strength, kd * params.motor_strength);
                builder = builder
                    .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                    .motor_position(JointAxis::AngX, 0.0, kp, kd)
                    .motor_max_force(JointAxis::AngX, effort);
            }
            if j.lower_rad.is_finite() && j.upper_rad.is_finite() {
                builder = builder.limits(JointAxis::AngX, [j.lower_rad - ref_q[i], j.upper_rad - ref_q[i]]);
            }
            let data = builder.build();
            let (parent, child) = (bodies[j.parent], bodies[j.child]);
            let handle = match formulation {
                JointFormulation::Impulse => JointHandle::Impulse(world.insert_impulse_joint(parent, child, data)),
                JointFormulation::Multibody => {
                    let h = world.multibody_joints.insert(parent, child, data, true);
                    JointHandle::Multibody(h.unwrap_or_else(|| unreachable!("a tree has no multibody loops")))
                }
            };
            let frames = JointFrames { parent_rot: frame1.rotation, child_rot: frame2.rotation };
            slots[i] = Some((handle, frames));
        }
        for s in slots.into_iter().flatten() {
            joints.push(s.0);
            frames.push(s.1);
        }
        let mut robot = Self {
            model,
            bodies,
            colliders,
            feet,
            joints,
            frames,
            default_q,
            ref_q,
            kp,
            kd,
            armature: cfg.pd.armature_kg_m2,
            actuation: cfg.pd.actuation,
            params,
            targets: default_q,
        };
        robot.set_params(world, params);
        robot.set_multibody_armature(world);
        // Multibody links start at their coordinates' zero (mid-range): put them in the standing pose.
        if formulation == JointFormulation::Multibody {
            robot.reset(world, world_from_base);
        }
        robot
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    pub fn base(&self) -> RigidBodyHandle {
        self.bodies[0]
    }

    pub fn body_handles(&self) -> &[RigidBodyHandle] {
        &self.bodies
    }

    pub fn foot_colliders(&self) -> &[ColliderHandle; NUM_FEET] {
        &self.feet
    }

    /// Every collider of the robot with the link it came from.
    pub fn colliders(&self) -> impl Iterator<Item = &(ColliderHandle, String)> {
        self.colliders.iter().flatten()
    }

    pub fn default_joint_pos(&self) -> &[f32; NUM_JOINTS] {
        &self.default_q
    }

    pub fn params(&self) -> &PhysicalParams {
        &self.params
    }

    pub fn targets(&self) -> &[f32; NUM_JOINTS] {
        &self.targets
    }

    /// Applies mass, inertia, friction and motor strength.
    pub fn set_params(&mut self, world: &mut PhysicsWorld, params: PhysicalParams) {
        self.params = params;
        for (i, (b, h)) in self.model.bodies.iter().zip(&self.bodies).enumerate() {
            let mut mass = b.inertial.mass_kg;
            let mut com = b.inertial.com_in_body;
            if i == 0 {
                com += params.com_offset_m;
                mass += params.added_mass_kg;
            }
            let mut inertia = b.inertial.inertia * params.inertia_scale;
            // Impulse joints: the motor's reflected inertia rides on the child link. It is added about every
            // axis, not only the joint's: an isotropic addition has no gyroscopic torque, while a large
            // inertia about one axis of a light link made fast tumbles blow up (a fallen robot, explicit PD).
            let impulse = matches!(self.joints.first(), Some(JointHandle::Impulse(_)));
            if impulse && self.model.joints.iter().any(|j| j.child == i) {
                inertia += Mat3::IDENTITY * self.armature;
            }
            let mp = MassProperties::with_inertia_matrix(com, mass, inertia);
            if let Some(rb) = world.bodies.get_mut(*h) {
                rb.set_additional_mass_properties(mp, true);
            }
        }
        for (h, _) in self.colliders.iter().flatten() {
            if let Some(c) = world.colliders.get_mut(*h) {
                c.set_friction(params.friction);
            }
        }
        #[allow(clippy::needless_range_loop)] // indexes targets, ref_q and joints together
        for i in 0..NUM_JOINTS {
            if self.actuation != Actuation::Implicit {
                break;
            }
            let effort = self.model.joints[i].effort_nm * params.motor_strength;
            let (kp, kd) = (self.kp * params.motor_strength, self.kd * params.motor_strength);
            let target = self.targets[i] - self.ref_q[i];
            self.with_joint_data(world, i, |d| {
                d.set_motor_position(JointAxis::AngX, target, kp, kd);
                d.set_motor_max_force(JointAxis::AngX, effort);
            });
        }
    }

    /// Multibody joints: the armature on every joint degree of freedom.
    fn set_multibody_armature(&self, world: &mut PhysicsWorld) {
        if let Some(JointHandle::Multibody(h)) = self.joints.first().copied()
            && let Some((mb, _)) = world.multibody_joints.get_mut(h)
        {
            let offsets: Vec<usize> = mb.links().skip(1).map(|l| l.assembly_id()).collect();
            let arm = mb.armature_mut();
            for o in offsets {
                if o < arm.len() {
                    arm[o] = self.armature;
                }
            }
        }
    }

    fn with_joint_data(&self, world: &mut PhysicsWorld, i: usize, f: impl FnOnce(&mut GenericJoint)) {
        match self.joints[i] {
            JointHandle::Impulse(h) => {
                if let Some(j) = world.impulse_joints.get_mut(h, false) {
                    f(&mut j.data);
                }
            }
            JointHandle::Multibody(h) => {
                if let Some((mb, link)) = world.multibody_joints.get_mut(h)
                    && let Some(l) = mb.link_mut(link)
                {
                    f(&mut l.joint.data);
                }
            }
        }
    }

    /// Sets the 12 joint position targets (rad, config order) the PD motors track.
    pub fn set_targets(&mut self, world: &mut PhysicsWorld, targets: &[f32; NUM_JOINTS]) {
        let (kp, kd) = (self.kp * self.params.motor_strength, self.kd * self.params.motor_strength);
        #[allow(clippy::needless_range_loop)] // indexes targets, ref_q and joints together
        for i in 0..NUM_JOINTS {
            let t = targets[i];
            if t.to_bits() == self.targets[i].to_bits() {
                continue;
            }
            self.targets[i] = t;
            if self.actuation != Actuation::Implicit {
                continue;
            }
            let target = t - self.ref_q[i];
            self.with_joint_data(world, i, |d| {
                d.set_motor_position(JointAxis::AngX, target, kp, kd);
            });
        }
    }

    /// Explicit actuation: computes the PD torques from the current joint state and applies them to the
    /// joints' bodies for the coming step. Does nothing for implicit actuation.
    pub fn apply_pd_torques(&self, world: &mut PhysicsWorld) {
        if self.actuation != Actuation::Explicit {
            return;
        }
        let mut torques = [Vec3::ZERO; 16];
        let n = self.bodies.len().min(torques.len());
        for (i, j) in self.model.joints.iter().enumerate() {
            let (q, qd, axis_world) = self.impulse_or_multibody_state(world, i);
            let t = axis_world * self.motor_torque(i, self.ref_q[i] + q, qd);
            if j.child < n && j.parent < n {
                torques[j.child] += t;
                torques[j.parent] -= t;
            }
        }
        for (h, t) in self.bodies.iter().zip(&torques[..n]) {
            if let Some(rb) = world.bodies.get_mut(*h) {
                rb.reset_torques(false);
                rb.add_torque(*t, false);
            }
        }
    }

    /// The motor torque of joint `i` at position `q` and rate `qd`: the PD law, clipped to the effort limit,
    /// and in the direction of motion to a torque-speed line that falls to zero at the velocity limit (an
    /// electric motor's back-EMF), N m.
    fn motor_torque(&self, i: usize, q: f32, qd: f32) -> f32 {
        let s = self.params.motor_strength;
        let j = &self.model.joints[i];
        let tau = s * (self.kp * (self.targets[i] - q) - self.kd * qd);
        let mut lim = j.effort_nm * s;
        if tau * qd > 0.0 && j.velocity_radps > 0.0 {
            lim *= (1.0 - qd.abs() / j.velocity_radps).max(0.0);
        }
        tau.clamp(-lim, lim)
    }

    /// The motors' torques for the current state (N m), as applied.
    pub fn pd_torques(&self, state: &RobotState) -> [f32; NUM_JOINTS] {
        std::array::from_fn(|i| self.motor_torque(i, state.joint_pos_rad[i], state.joint_vel_radps[i]))
    }

    /// Reads base pose, base velocities and joint positions and velocities.
    pub fn state(&self, world: &PhysicsWorld) -> RobotState {
        let base = &world.bodies[self.bodies[0]];
        let mut joint_pos_rad = [0.0; NUM_JOINTS];
        let mut joint_vel_radps = [0.0; NUM_JOINTS];
        #[allow(clippy::needless_range_loop)] // indexes targets, ref_q and joints together
        for i in 0..NUM_JOINTS {
            let (q, qd, _) = self.impulse_or_multibody_state(world, i);
            joint_pos_rad[i] = self.ref_q[i] + q;
            joint_vel_radps[i] = qd;
        }
        RobotState {
            world_from_base: *base.position(),
            base_linvel_world: base.linvel(),
            base_angvel_world: base.angvel(),
            joint_pos_rad,
            joint_vel_radps,
        }
    }

    /// Angle from standing, rate and world axis of joint `i`.
    fn impulse_or_multibody_state(&self, world: &PhysicsWorld, i: usize) -> (f32, f32, Vec3) {
        let (angle, rate, axis) = self.impulse_joint_state(world, i);
        match self.joints[i] {
            JointHandle::Impulse(_) => (angle, rate, axis),
            JointHandle::Multibody(h) => {
                match world.multibody_joints.get(h).and_then(|(mb, l)| Some((mb, mb.link(l)?))) {
                    Some((mb, l)) => (l.joint().coords()[3], mb.joint_velocity(l).get(0).copied().unwrap_or(0.0), axis),
                    None => (angle, rate, axis),
                }
            }
        }
    }

    /// Angle, rate and world axis of joint `i` from its two bodies.
    fn impulse_joint_state(&self, world: &PhysicsWorld, i: usize) -> (f32, f32, Vec3) {
        let j = &self.model.joints[i];
        let (p, c) = (&world.bodies[self.bodies[j.parent]], &world.bodies[self.bodies[j.child]]);
        let f1 = *p.rotation() * self.frames[i].parent_rot;
        let f2 = *c.rotation() * self.frames[i].child_rot;
        let rel = f1.inverse() * f2;
        // Twist about the joint's x axis.
        let angle = wrap_angle(2.0 * rel.x.atan2(rel.w));
        let axis_world = f1 * Vec3::X;
        let rate = (c.angvel() - p.angvel()).dot(axis_world);
        (angle, rate, axis_world)
    }

    /// Largest distance between the two anchors of any joint, m: how far the constraints are violated.
    pub fn max_joint_separation_m(&self, world: &PhysicsWorld) -> f32 {
        self.model
            .joints
            .iter()
            .map(|j| {
                let p = world.bodies[self.bodies[j.parent]].position();
                let c = world.bodies[self.bodies[j.child]].position();
                (p.transform_point(j.parent_from_joint.translation) - c.translation).length()
            })
            .fold(0.0, f32::max)
    }

    /// Puts the robot back at `world_from_base` in the standing pose, at rest, targets at default.
    pub fn reset(&mut self, world: &mut PhysicsWorld, world_from_base: Pose) {
        self.reset_with_joints(world, world_from_base, None);
    }

    /// Puts the robot at `world_from_base` with joints at `joints` (default: standing), at rest, each
    /// joint's target at its new position.
    pub fn reset_with_joints(
        &mut self,
        world: &mut PhysicsWorld,
        world_from_base: Pose,
        joints: Option<&[f32; NUM_JOINTS]>,
    ) {
        let q = *joints.unwrap_or(&self.default_q);
        let poses = self.model.forward_kinematics(world_from_base, &q);
        self.set_targets(world, &q);
        for (h, pose) in self.bodies.iter().zip(&poses) {
            if let Some(rb) = world.bodies.get_mut(*h) {
                rb.set_position(*pose, true);
                rb.set_linvel(Vec3::ZERO, true);
                rb.set_angvel(Vec3::ZERO, true);
            }
        }
        // Multibody joints keep their own coordinates (zero = standing): set them to q - q_default, zero
        // the velocities, then rebuild the link poses from the root body's new pose.
        if let Some(JointHandle::Multibody(first)) = self.joints.first().copied() {
            let mut wanted = Vec::with_capacity(NUM_JOINTS);
            for (i, j) in self.joints.iter().enumerate() {
                if let JointHandle::Multibody(h) = j
                    && let Some((mb, link)) = world.multibody_joints.get(*h)
                    && let Some(l) = mb.link(link)
                {
                    wanted.push((l.assembly_id(), q[i] - self.ref_q[i] - l.joint().coords()[3]));
                }
            }
            if let Some((mb, _)) = world.multibody_joints.get_mut(first) {
                let mut disp = vec![0.0; mb.ndofs()];
                for (dof, d) in wanted {
                    if let Some(slot) = disp.get_mut(dof) {
                        *slot = d;
                    }
                }
                mb.apply_displacements(&disp);
                mb.generalized_velocity_mut().fill(0.0);
                mb.forward_kinematics(&world.bodies, true);
                mb.update_rigid_bodies(&mut world.bodies, false);
            }
        }
    }

    /// Adds a velocity change to the base (a push), m/s in the world frame.
    pub fn push(&self, world: &mut PhysicsWorld, dv_world: Vec3) {
        if let Some(rb) = world.bodies.get_mut(self.bodies[0]) {
            let v = rb.linvel();
            rb.set_linvel(v + dv_world, true);
        }
    }
}
