//! The motion-capture mapping (`configs/mocap.toml`): which names in the Motive scene play which role at
//! a luring session, Motive's streaming settings, and the recording rate.

use super::ConfigFile;
use serde::{Deserialize, Serialize};

/// Motive's up axis (Motive streams y-up by default; z-up is a streaming option).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    Y,
    Z,
}

/// How Motive streams skeleton bones (its "Skeleton Coordinates" setting).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BoneCoordinates {
    /// Every bone in the world frame.
    Global,
    /// Every bone relative to its parent bone (Motive's "Local").
    Local,
}

/// The person: the skeleton and the bones whose origins are the six keypoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HumanMapping {
    /// Skeleton name in Motive; empty: the first skeleton streamed. Default "".
    pub skeleton: String,
    /// Bone names (matched exactly, or as `<skeleton>_<bone>` as Motive 2.x names them). Motive's baseline
    /// skeleton: the upper arm starts at the shoulder, the forearm at the elbow, the hand at the wrist.
    pub left_shoulder: String,
    pub left_elbow: String,
    pub left_wrist: String,
    pub right_shoulder: String,
    pub right_elbow: String,
    pub right_wrist: String,
    /// The root bone, the person's position. Default "Hip".
    pub pelvis: String,
}

impl Default for HumanMapping {
    fn default() -> Self {
        Self {
            skeleton: String::new(),
            left_shoulder: "LUArm".into(),
            left_elbow: "LFArm".into(),
            left_wrist: "LHand".into(),
            right_shoulder: "RUArm".into(),
            right_elbow: "RFArm".into(),
            right_wrist: "RHand".into(),
            pelvis: "Hip".into(),
        }
    }
}

/// A rigid body with a point of interest on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyMapping {
    /// Rigid body name in Motive.
    pub rigid_body: String,
    /// The point of interest (rod tip, robot base origin) in the body's frame after the up-axis
    /// conversion (x forward, y left, z up), m. Default [0, 0, 0].
    #[serde(default)]
    pub offset_m: [f32; 3],
}

/// An obstacle's shape, measured in advance (its pose comes from its rigid body).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ObstacleShape {
    /// `size_m` = [depth along the body's x, width along its y, height], m.
    Box {
        size_m: [f32; 3],
    },
    Cylinder {
        radius_m: f32,
        height_m: f32,
    },
    Tire {
        outer_radius_m: f32,
        width_m: f32,
        height_m: f32,
    },
}

/// A tracked obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleMapping {
    pub rigid_body: String,
    pub shape: ObstacleShape,
    /// Not part of the task (the paper's square and circular distractors). Default false.
    #[serde(default)]
    pub distractor: bool,
}

/// The whole mapping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MocapConfig {
    /// Motive's up axis: "y" (Motive's default) or "z". Default "y".
    pub up_axis: UpAxis,
    /// Skeleton bones streamed in "global" or parent-"local" coordinates. Default "global".
    pub bone_coordinates: BoneCoordinates,
    /// Rate the session is recorded at, Hz (the paper: 10). Default 10.
    pub record_hz: f32,
    /// A mocap stream silent for longer than this is reported, s. Default 0.5.
    pub stream_timeout_s: f32,
    /// How long to wait for SERVERINFO and MODELDEF at start, s. Default 3.
    pub connect_timeout_s: f32,
    /// Unicast: a KEEPALIVE is sent this often, s. Default 1.
    pub keepalive_s: f32,
    /// An obstacle is logged again when it moves more than this, m (or turns more than 5 deg). Default 0.02.
    pub obstacle_move_m: f32,
    /// With no fresh frame for this long, the person, rod and robot are logged as not tracked, s. Default 0.1.
    pub stale_after_s: f32,
    /// The local IPv4 address lure's NatNet sockets bind to and join multicast on; "" (default): loopback for
    /// a server on loopback, else every interface.
    pub interface: String,
    /// Verbal commands over UDP.
    pub verbal: VerbalLimits,
    pub human: HumanMapping,
    /// The teaching rod; `offset_m` is the tip. Default body "rod", tip 0.
    pub rod: BodyMapping,
    /// The robot; `offset_m` is the base origin in the body's frame. Default body "robot".
    pub robot: BodyMapping,
    /// The obstacles, each a rigid body with its measured shape.
    pub obstacles: Vec<ObstacleMapping>,
}

/// What verbal input accepts (`--verbal udp://...` and typed lines).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VerbalLimits {
    /// A command longer than this many characters is refused. Default 200.
    pub max_chars: usize,
    /// Commands beyond this many per second are refused (counted). Default 5.
    pub max_per_s: f32,
    /// Senders UDP commands are taken from (IP addresses). Default ["127.0.0.1", "::1"] (this machine).
    pub allow: Vec<String>,
}

impl Default for VerbalLimits {
    fn default() -> Self {
        Self { max_chars: 200, max_per_s: 5.0, allow: vec!["127.0.0.1".into(), "::1".into()] }
    }
}

impl Default for MocapConfig {
    fn default() -> Self {
        Self {
            up_axis: UpAxis::Y,
            bone_coordinates: BoneCoordinates::Global,
            record_hz: 10.0,
            stream_timeout_s: 0.5,
            connect_timeout_s: 3.0,
            keepalive_s: 1.0,
            obstacle_move_m: 0.02,
            stale_after_s: 0.1,
            interface: String::new(),
            verbal: VerbalLimits::default(),
            human: HumanMapping::default(),
            rod: BodyMapping { rigid_body: "rod".into(), offset_m: [0.0; 3] },
            robot: BodyMapping { rigid_body: "robot".into(), offset_m: [0.0; 3] },
            obstacles: Vec::new(),
        }
    }
}

impl ConfigFile for MocapConfig {
    const NAME: &'static str = "mocap";
    const DEFAULT_PATH: &'static str = "configs/mocap.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/mocap.toml");

    fn validate(&self) -> Result<(), (String, String)> {
        use super::in_range;
        in_range("record_hz", f64::from(self.record_hz), 0.1, 1000.0, "Hz")?;
        for (k, v) in [
            ("stream_timeout_s", self.stream_timeout_s),
            ("connect_timeout_s", self.connect_timeout_s),
            ("keepalive_s", self.keepalive_s),
        ] {
            in_range(k, f64::from(v), 0.01, 3600.0, "seconds")?;
        }
        in_range("stale_after_s", f64::from(self.stale_after_s), 0.001, 60.0, "seconds")?;
        in_range("obstacle_move_m", f64::from(self.obstacle_move_m), 0.0, 10.0, "m")?;
        if !self.interface.is_empty() && self.interface.parse::<std::net::Ipv4Addr>().is_err() {
            return Err((
                "interface".into(),
                format!("expected an IPv4 address of this machine, got {:?}", self.interface),
            ));
        }
        in_range("verbal.max_chars", self.verbal.max_chars as f64, 1.0, 10_000.0, "characters")?;
        in_range("verbal.max_per_s", f64::from(self.verbal.max_per_s), 0.01, 1000.0, "commands per second")?;
        for (i, a) in self.verbal.allow.iter().enumerate() {
            if a.parse::<std::net::IpAddr>().is_err() {
                return Err((format!("verbal.allow[{i}]"), format!("expected an IP address, got {a:?}")));
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let dims: Vec<f32> = match &o.shape {
                ObstacleShape::Box { size_m } => size_m.to_vec(),
                ObstacleShape::Cylinder { radius_m, height_m } => vec![*radius_m, *height_m],
                ObstacleShape::Tire { outer_radius_m, width_m, height_m } => vec![*outer_radius_m, *width_m, *height_m],
            };
            if dims.iter().any(|d| !(*d > 0.0 && d.is_finite())) {
                return Err((format!("obstacles[{i}].shape"), format!("dimensions must be positive, got {dims:?}")));
            }
        }
        Ok(())
    }
}
