//! The robot config: which URDF, which of its joints and links play which role, PD gains, spawn pose.

use super::{ConfigFile, resolve};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The robot: a URDF with 12 actuated revolute joints (4 legs x hip, thigh, calf) and 4 feet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// URDF file, relative to this config file. Default `../assets/robots/go2/go2.urdf`.
    pub urdf: PathBuf,
    /// The floating base link. Default `base`.
    pub base_link: String,
    /// The 12 actuated joints in policy order: FL, FR, RL, RR legs, each hip, thigh, calf.
    /// Default: the Unitree names `FL_hip_joint`, `FL_thigh_joint`, `FL_calf_joint`, ...
    pub joint_names: Vec<String>,
    /// The 4 foot links (FL, FR, RL, RR) whose collision shapes are the contact points.
    /// Default `FL_foot`, `FR_foot`, `RL_foot`, `RR_foot`.
    pub foot_links: Vec<String>,
    /// Standing joint positions in rad, in `joint_names` order. Default hip 0, thigh 0.9, calf -1.8.
    pub default_joint_pos_rad: Vec<f32>,
    /// Joint PD actuation.
    pub pd: PdConfig,
    /// Initial base pose.
    pub spawn: SpawnConfig,
    /// Collision shapes and materials.
    pub collision: CollisionConfig,
}

/// How the PD law reaches the joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Actuation {
    /// The torque is computed every physics step from the joint state and applied to the two bodies of
    /// the joint, as on the robot (and in legged_gym): exact, clipped, no extra solver rows.
    Explicit,
    /// rapier's force-based joint motor: an implicit spring-damper solved with the joint constraints.
    /// Stable at any gain, but only as exact as the solver has iterations.
    Implicit,
}

/// PD actuation: torque = kp (q_target - q) - kd qdot, clipped to the URDF effort limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PdConfig {
    /// How the torque law is applied. Default `explicit` (see assets/benchmarks/README.md).
    pub actuation: Actuation,
    /// Stiffness in N m/rad. Default 40. Real range 20-40: at 20 (legged_gym's Go2 value) this 15 kg robot
    /// sags 8 cm from the 0.9 / -1.8 rad stance and stands pitched by 7 deg (assets/benchmarks/README.md).
    pub kp_nm_per_rad: f32,
    /// Damping in N m s/rad. Default 1.0. Real range 0.5-1.
    pub kd_nm_s_per_rad: f32,
    /// Multiplies every URDF effort limit (N m). Default 1.0.
    pub effort_scale: f32,
    /// Reflected rotor inertia of each joint's motor and gearbox, kg m^2. Default 0.01 (the figure
    /// MuJoCo Menagerie's Go2 uses). With impulse joints it is added to the child link's inertia about
    /// the joint axis; with multibody joints it is the joint's exact armature.
    pub armature_kg_m2: f32,
}

/// Where the robot starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpawnConfig {
    /// Base height above the ground in m at reset, legs in the standing pose. Default 0.29.
    pub base_height_m: f32,
    /// Base position x, y in the world in m. Default [0, 0].
    pub base_xy_m: [f32; 2],
    /// Base yaw in rad. Default 0.
    pub base_yaw_rad: f32,
}

/// Collision shapes and contact materials of the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionConfig {
    /// Replace URDF cylinders by capsules of the same radius and length (as legged_gym does):
    /// much cheaper contacts. Default true.
    pub replace_cylinder_with_capsule: bool,
    /// Friction coefficient of every robot collider (feet included). Default 1.0.
    pub friction: f32,
    /// Collisions between the robot's own links. Default false.
    pub self_collisions: bool,
}

impl RobotConfig {
    /// The standing joint positions as an array (validation holds `default_joint_pos_rad` to 12 values).
    pub fn standing_rad(&self) -> [f32; 12] {
        std::array::from_fn(|i| self.default_joint_pos_rad.get(i).copied().unwrap_or(0.0))
    }
}

impl Default for RobotConfig {
    fn default() -> Self {
        let legs = ["FL", "FR", "RL", "RR"];
        let joint_names =
            legs.iter().flat_map(|l| ["hip", "thigh", "calf"].map(|j| format!("{l}_{j}_joint"))).collect();
        Self {
            urdf: PathBuf::from("../assets/robots/go2/go2.urdf"),
            base_link: "base".into(),
            joint_names,
            foot_links: legs.iter().map(|l| format!("{l}_foot")).collect(),
            default_joint_pos_rad: [0.0, 0.9, -1.8].repeat(4),
            pd: PdConfig::default(),
            spawn: SpawnConfig::default(),
            collision: CollisionConfig::default(),
        }
    }
}

impl Default for PdConfig {
    fn default() -> Self {
        Self {
            actuation: Actuation::Explicit,
            kp_nm_per_rad: 40.0,
            kd_nm_s_per_rad: 1.0,
            effort_scale: 1.0,
            armature_kg_m2: 0.01,
        }
    }
}

impl Default for SpawnConfig {
    fn default() -> Self {
        Self { base_height_m: 0.29, base_xy_m: [0.0, 0.0], base_yaw_rad: 0.0 }
    }
}

impl Default for CollisionConfig {
    fn default() -> Self {
        Self { replace_cylinder_with_capsule: true, friction: 1.0, self_collisions: false }
    }
}

impl ConfigFile for RobotConfig {
    const NAME: &'static str = "robot";
    const DEFAULT_PATH: &'static str = "configs/robot.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/robot.toml");

    fn resolve_paths(&mut self, base_dir: &Path) {
        self.urdf = resolve(base_dir, &self.urdf);
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, m: String| Err((k.to_string(), m));
        if self.joint_names.len() != 12 {
            return bad("joint_names", format!("expected 12 joints, got {}", self.joint_names.len()));
        }
        if self.foot_links.len() != 4 {
            return bad("foot_links", format!("expected 4 feet, got {}", self.foot_links.len()));
        }
        if self.default_joint_pos_rad.len() != 12 {
            return bad(
                "default_joint_pos_rad",
                format!("expected 12 values, got {}", self.default_joint_pos_rad.len()),
            );
        }
        use super::in_range;
        in_range("pd.kp_nm_per_rad", f64::from(self.pd.kp_nm_per_rad), 0.0, 1e4, "a stiffness in N m/rad")?;
        in_range("pd.kd_nm_s_per_rad", f64::from(self.pd.kd_nm_s_per_rad), 0.0, 1e3, "a damping in N m s/rad")?;
        in_range("pd.armature_kg_m2", f64::from(self.pd.armature_kg_m2), 0.0, 10.0, "an inertia in kg m^2")?;
        in_range("pd.effort_scale", f64::from(self.pd.effort_scale), 1e-3, 100.0, "a factor")?;
        in_range("spawn.base_height_m", f64::from(self.spawn.base_height_m), 1e-3, 5.0, "a height in m")?;
        for (i, v) in self.spawn.base_xy_m.iter().enumerate() {
            in_range(&format!("spawn.base_xy_m[{i}]"), f64::from(*v), -1e4, 1e4, "a position in m")?;
        }
        in_range("spawn.base_yaw_rad", f64::from(self.spawn.base_yaw_rad), -100.0, 100.0, "an angle in rad")?;
        for (i, v) in self.default_joint_pos_rad.iter().enumerate() {
            in_range(&format!("default_joint_pos_rad[{i}]"), f64::from(*v), -10.0, 10.0, "an angle in rad")?;
        }
        Ok(())
    }
}
