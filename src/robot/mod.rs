//! The robot model: a URDF (read with urdf-rs) turned into rigid bodies, actuated joints and feet.
//!
//! Links joined by fixed joints are merged into one rigid body (their masses, inertias and collision
//! shapes combined), so a description with IMU, head or foot links loads as 13 bodies: the base and
//! three per leg. Nothing about the robot is hard-coded: the joint and foot names come from the robot
//! config, the geometry, masses and limits from the URDF.

mod urdf;

pub use urdf::load;

use crate::geom::{Pose, Quat, Vec3};
use rapier3d::math::Matrix as Mat3;

/// A URDF problem, naming the file and the joint or link.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("cannot read URDF {path}: {message}")]
    Read { path: String, message: String },
    #[error("URDF {path}: joint `{joint}` named in the robot config is not in the file (its joints: {known})")]
    MissingJoint { path: String, joint: String, known: String },
    #[error("URDF {path}: link `{link}` named in the robot config is not in the file")]
    MissingLink { path: String, link: String },
    #[error("URDF {path}: joint `{joint}`: {message}")]
    BadJoint { path: String, joint: String, message: String },
    #[error("URDF {path}: link `{link}`: {message}")]
    BadLink { path: String, link: String, message: String },
}

/// A collision primitive, in URDF conventions (cylinders and capsules along their local z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Box { half_extents: Vec3 },
    Sphere { radius: f32 },
    Cylinder { radius: f32, half_length: f32 },
    Capsule { radius: f32, half_length: f32 },
}

/// A collision shape of a body, with the link it came from.
#[derive(Debug, Clone)]
pub struct ColliderModel {
    pub link: String,
    pub shape: Shape,
    pub body_from_shape: Pose,
}

/// Mass properties in the body frame.
#[derive(Debug, Clone, Copy)]
pub struct Inertial {
    pub mass_kg: f32,
    pub com_in_body: Vec3,
    /// Inertia tensor about the centre of mass, in body axes, kg m^2.
    pub inertia: Mat3,
}

/// One rigid body: a moving link plus every link fixed to it.
#[derive(Debug, Clone)]
pub struct BodyModel {
    /// The URDF link whose frame is the body frame.
    pub link: String,
    /// Links merged into this body by fixed joints, this one first.
    pub merged_links: Vec<String>,
    pub inertial: Inertial,
    pub colliders: Vec<ColliderModel>,
}

/// An actuated revolute joint between two bodies.
#[derive(Debug, Clone)]
pub struct JointModel {
    pub name: String,
    pub parent: usize,
    pub child: usize,
    /// The joint frame at q = 0 in the parent body's frame; the child body's frame coincides with it.
    pub parent_from_joint: Pose,
    /// The rotation axis (unit) in the joint (= child body) frame.
    pub axis: Vec3,
    pub lower_rad: f32,
    pub upper_rad: f32,
    pub effort_nm: f32,
    pub velocity_radps: f32,
}

/// The whole robot. `bodies[0]` is the base; `joints` are in the robot config's order.
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub name: String,
    pub bodies: Vec<BodyModel>,
    pub joints: Vec<JointModel>,
    /// Per foot (config order): the body that carries it and the foot link name.
    pub feet: Vec<(usize, String)>,
    /// Things skipped while loading (mesh collisions), for the user to see.
    pub warnings: Vec<String>,
}

impl RobotModel {
    pub fn total_mass_kg(&self) -> f32 {
        self.bodies.iter().map(|b| b.inertial.mass_kg).sum()
    }

    /// World poses of every body for base pose `world_from_base` and joint positions `q` (config order).
    pub fn forward_kinematics(&self, world_from_base: Pose, q: &[f32]) -> Vec<Pose> {
        let mut poses = vec![world_from_base; self.bodies.len()];
        // Joints are stored parents-first (see `urdf::load`), so one pass suffices.
        for order in self.topological_joint_order() {
            let j = &self.joints[order];
            let rot = Quat::from_axis_angle(j.axis, q.get(order).copied().unwrap_or(0.0));
            poses[j.child] = poses[j.parent] * j.parent_from_joint * Pose::from_rotation(rot);
        }
        poses
    }

    /// Joint indices ordered so that a joint comes after the joint that moves its parent body.
    pub fn topological_joint_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.joints.len()).collect();
        order.sort_by_key(|&i| self.depth(self.joints[i].child));
        order
    }

    fn depth(&self, body: usize) -> usize {
        let mut d = 0;
        let mut b = body;
        while let Some(j) = self.joints.iter().find(|j| j.child == b) {
            d += 1;
            b = j.parent;
            if d > self.bodies.len() {
                break;
            }
        }
        d
    }
}
