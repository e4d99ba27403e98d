//! The lure message types (schema `lure.*`, JSON-encoded), one per topic. Positions are in the world
//! frame (z up) in m, angles in rad, times in u64 nanoseconds. Every type derives its JSON schema, which
//! the writer stores in the log beside the channel.

use crate::config::ObstacleConfig;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Version of the lure log schema. Readers accept every version up to their own.
pub const SCHEMA_VERSION: u32 = 1;

/// Where a session came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum SessionSource {
    /// Recorded at a luring session with motion capture.
    Live,
    /// Played by the synthetic human and rod handler in the simulator.
    Synthetic,
    /// A plain simulator run (`lure sim --out`): robot state only.
    Sim,
}

/// `/lure/session`, once at the start: who, what, with which robot and software.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SessionInfo {
    pub schema_version: u32,
    pub source: SessionSource,
    pub subject: String,
    /// Scenarios this session covers (`go-there`, `jump-over`, ...).
    pub scenarios: Vec<String>,
    pub robot_model: String,
    /// The 12 joint names, in the order of `joint_positions_rad`.
    pub joint_names: Vec<String>,
    pub software_version: String,
    pub notes: String,
}

impl SessionInfo {
    /// A session header of this software version for `robot_model` with `joint_names`.
    pub fn new(
        source: SessionSource,
        subject: &str,
        scenarios: Vec<String>,
        robot_model: &str,
        joint_names: &[String],
        notes: String,
    ) -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            source,
            subject: subject.into(),
            scenarios,
            robot_model: robot_model.into(),
            joint_names: joint_names.to_vec(),
            software_version: env!("CARGO_PKG_VERSION").into(),
            notes,
        }
    }
}

/// `/lure/robot_state`: base pose and velocities (world frame) and joint states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RobotStateMsg {
    pub position_m: [f32; 3],
    /// world_from_base rotation as a unit quaternion (x, y, z, w).
    pub orientation_xyzw: [f32; 4],
    pub linear_velocity_mps: [f32; 3],
    pub angular_velocity_radps: [f32; 3],
    pub joint_positions_rad: Vec<f32>,
    pub joint_velocities_radps: Vec<f32>,
}

/// `/lure/rod`: the teaching rod's tip and the target goal g* it defines (the tip on the ground).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RodMsg {
    pub tip_m: [f32; 3],
    pub goal_m: [f32; 3],
    /// Whether the mocap system tracks the rod in this frame.
    pub tracked: bool,
}

/// `/lure/human`: the six upper-body keypoints and the person's pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct HumanMsg {
    pub left_shoulder_m: [f32; 3],
    pub left_elbow_m: [f32; 3],
    pub left_wrist_m: [f32; 3],
    pub right_shoulder_m: [f32; 3],
    pub right_elbow_m: [f32; 3],
    pub right_wrist_m: [f32; 3],
    /// Pelvis (or torso) position.
    pub pelvis_m: [f32; 3],
    /// Heading of the person about world z: the direction they face.
    pub yaw_rad: f32,
    pub tracked: bool,
}

impl HumanMsg {
    /// The six arm keypoints, to move or perturb them together.
    pub fn arm_keypoints_mut(&mut self) -> [&mut [f32; 3]; 6] {
        [
            &mut self.left_shoulder_m,
            &mut self.left_elbow_m,
            &mut self.left_wrist_m,
            &mut self.right_shoulder_m,
            &mut self.right_elbow_m,
            &mut self.right_wrist_m,
        ]
    }
}

/// One obstacle: its shape (box, cylinder, tire, as in scene configs) and whether it is a distractor
/// (square or circular objects that are not part of the task).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ObstacleMsg {
    pub id: u32,
    pub distractor: bool,
    pub shape: ObstacleConfig,
}

/// `/lure/obstacles`: every obstacle, at the start and whenever one moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ObstaclesMsg {
    pub obstacles: Vec<ObstacleMsg>,
}

/// How a verbal command reached us.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum VerbalSource {
    Typed,
    Asr,
    Replay,
    Synthetic,
}

/// `/lure/verbal`: one verbal command. Logged at its end time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct VerbalMsg {
    pub text: String,
    pub start_ns: u64,
    pub end_ns: u64,
    pub source: VerbalSource,
    /// Recogniser confidence in [0, 1]; 1 for typed commands.
    pub confidence: f32,
}

/// Scenario and episode boundaries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum MarkerKind {
    ScenarioStart,
    ScenarioEnd,
    EpisodeStart,
    EpisodeEnd,
}

/// `/lure/mocap_frame` (live sessions): the mocap frame the record tick used, on both clocks: Motive's own
/// timestamp and when lure received it (ns since the session start, the log's clock), so latency can be
/// measured and the two clocks related.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MocapFrameMsg {
    pub frame_number: i32,
    /// Motive's timestamp of the frame, s since its stream started.
    pub motive_timestamp_s: f64,
    /// When the frame arrived, ns on the log's clock.
    pub received_ns: u64,
}

/// `/lure/deploy` (`lure deploy` runs): one control period of the runtime.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct DeployTickMsg {
    /// ramp, settle, drive, hold or damp.
    pub mode: String,
    /// The navigation goal in force (world frame), if any.
    pub goal_m: Option<[f32; 3]>,
    /// The velocity command sent to the tracker: forward m/s, yaw rate rad/s, stand.
    pub forward_mps: f32,
    pub yaw_rate_radps: f32,
    pub stand: bool,
    /// The joint targets sent (empty when damped), rad.
    pub targets_rad: Vec<f32>,
    /// The estimator's base position (world) and velocity.
    pub estimate_position_m: [f32; 3],
    pub estimate_velocity_mps: [f32; 3],
    /// The true base position, where the robot is simulated.
    pub true_position_m: Option<[f32; 3]>,
    /// Whether a foot is on an obstacle, where the robot is simulated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub touching_obstacle: Option<bool>,
    /// How late the tick started after its deadline, and its compute time, s.
    pub late_s: f32,
    pub compute_s: f32,
    /// Age of the freshest person frame, s.
    pub person_age_s: f32,
}

/// `/lure/markers`: a scenario or episode boundary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MarkerMsg {
    pub kind: MarkerKind,
    pub scenario: String,
    pub episode: u32,
}

impl From<&crate::sim::RobotState> for RobotStateMsg {
    fn from(s: &crate::sim::RobotState) -> Self {
        Self {
            position_m: s.world_from_base.translation.to_array(),
            orientation_xyzw: s.world_from_base.rotation.to_array(),
            linear_velocity_mps: s.base_linvel_world.to_array(),
            angular_velocity_radps: s.base_angvel_world.to_array(),
            joint_positions_rad: s.joint_pos_rad.to_vec(),
            joint_velocities_radps: s.joint_vel_radps.to_vec(),
        }
    }
}
