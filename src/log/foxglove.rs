//! Foxglove's well-known message types, field for field as in its JSON schemas
//! (`data/schemas/foxglove/`), so a session opens in Foxglove's 3D panel: `foxglove.FrameTransform`
//! (world to base), `foxglove.SceneUpdate` (obstacles, rod, keypoints) and `foxglove.Log` (verbal commands).

use super::messages::{HumanMsg, ObstacleMsg, RobotStateMsg, RodMsg, VerbalMsg};
use crate::config::ObstacleConfig;
use serde::Serialize;

/// The schemas, exactly as Foxglove publishes them.
pub const FRAME_TRANSFORM_SCHEMA: &str = include_str!("../../data/schemas/foxglove/FrameTransform.json");
pub const SCENE_UPDATE_SCHEMA: &str = include_str!("../../data/schemas/foxglove/SceneUpdate.json");
pub const LOG_SCHEMA: &str = include_str!("../../data/schemas/foxglove/Log.json");

/// The world frame's and the robot base's frame ids.
pub const WORLD_FRAME: &str = "world";
pub const BASE_FRAME: &str = "base";

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    pub fn from_ns(t_ns: u64) -> Self {
        Self { sec: (t_ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32, nsec: (t_ns % 1_000_000_000) as u32 }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Duration {
    pub sec: i32,
    pub nsec: u32,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl From<[f32; 3]> for Vector3 {
    fn from(v: [f32; 3]) -> Self {
        Self { x: v[0].into(), y: v[1].into(), z: v[2].into() }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Quaternion {
    fn yaw(yaw_rad: f32) -> Self {
        let h = f64::from(yaw_rad) * 0.5;
        Self { x: 0.0, y: 0.0, z: h.sin(), w: h.cos() }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl Pose {
    fn at(p: [f32; 3], yaw_rad: f32) -> Self {
        Self { position: p.into(), orientation: Quaternion::yaw(yaw_rad) }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

const OBSTACLE_COLOR: Color = Color { r: 0.55, g: 0.45, b: 0.35, a: 0.9 };
const DISTRACTOR_COLOR: Color = Color { r: 0.4, g: 0.4, b: 0.8, a: 0.7 };
const ROD_COLOR: Color = Color { r: 1.0, g: 0.3, b: 0.1, a: 1.0 };
const GOAL_COLOR: Color = Color { r: 0.1, g: 0.9, b: 0.2, a: 0.8 };
const HUMAN_COLOR: Color = Color { r: 0.2, g: 0.6, b: 1.0, a: 1.0 };

#[derive(Debug, Clone, Serialize)]
pub struct FrameTransform {
    pub timestamp: Time,
    pub parent_frame_id: String,
    pub child_frame_id: String,
    pub translation: Vector3,
    pub rotation: Quaternion,
}

impl FrameTransform {
    /// world -> base from a robot state.
    pub fn world_from_base(t_ns: u64, s: &RobotStateMsg) -> Self {
        let [x, y, z, w] = s.orientation_xyzw.map(f64::from);
        Self {
            timestamp: Time::from_ns(t_ns),
            parent_frame_id: WORLD_FRAME.into(),
            child_frame_id: BASE_FRAME.into(),
            translation: s.position_m.into(),
            rotation: Quaternion { x, y, z, w },
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Log {
    pub timestamp: Time,
    /// 2 = INFO.
    pub level: u8,
    pub message: String,
    pub name: String,
    pub file: String,
    pub line: u32,
}

impl Log {
    /// A session event (3 = WARNING).
    pub fn event(t_ns: u64, level: u8, name: &str, message: &str) -> Self {
        Self {
            timestamp: Time::from_ns(t_ns),
            level,
            message: message.to_string(),
            name: name.to_string(),
            file: String::new(),
            line: 0,
        }
    }

    pub fn verbal(t_ns: u64, v: &VerbalMsg) -> Self {
        Self {
            timestamp: Time::from_ns(t_ns),
            level: 2,
            message: v.text.clone(),
            name: format!("verbal/{:?}", v.source).to_lowercase(),
            file: String::new(),
            line: 0,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct KeyValuePair {
    pub key: String,
    pub value: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct CubePrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

#[derive(Debug, Clone, Serialize)]
pub struct SpherePrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

#[derive(Debug, Clone, Serialize)]
pub struct CylinderPrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub bottom_scale: f64,
    pub top_scale: f64,
    pub color: Color,
}

#[derive(Debug, Clone, Serialize)]
pub struct Point3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct LinePrimitive {
    /// 0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST.
    #[serde(rename = "type")]
    pub kind: u8,
    pub pose: Pose,
    pub thickness: f64,
    pub scale_invariant: bool,
    pub points: Vec<Point3>,
    pub color: Color,
    pub colors: Vec<Color>,
    pub indices: Vec<u32>,
}

#[derive(Debug, Clone, Serialize)]
pub struct TextPrimitive {
    pub pose: Pose,
    pub billboard: bool,
    pub font_size: f64,
    pub scale_invariant: bool,
    pub color: Color,
    pub text: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct SceneEntity {
    pub timestamp: Time,
    pub frame_id: String,
    pub id: String,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub metadata: Vec<KeyValuePair>,
    pub arrows: Vec<serde_json::Value>,
    pub cubes: Vec<CubePrimitive>,
    pub spheres: Vec<SpherePrimitive>,
    pub cylinders: Vec<CylinderPrimitive>,
    pub lines: Vec<LinePrimitive>,
    pub triangles: Vec<serde_json::Value>,
    pub texts: Vec<TextPrimitive>,
    pub models: Vec<serde_json::Value>,
}

impl SceneEntity {
    fn new(t_ns: u64, id: &str) -> Self {
        Self {
            timestamp: Time::from_ns(t_ns),
            frame_id: WORLD_FRAME.into(),
            id: id.into(),
            lifetime: Duration { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct SceneUpdate {
    pub deletions: Vec<serde_json::Value>,
    pub entities: Vec<SceneEntity>,
}

/// Number of boxes drawn per tire ring.
const TIRE_DRAW_SEGMENTS: usize = 12;

/// The scene as Foxglove draws it: obstacles, the rod and goal, the person's arms.
pub fn scene_update(
    t_ns: u64,
    obstacles: &[ObstacleMsg],
    rod: Option<&RodMsg>,
    human: Option<&HumanMsg>,
) -> SceneUpdate {
    let mut obs = SceneEntity::new(t_ns, "obstacles");
    for o in obstacles {
        let color = if o.distractor { DISTRACTOR_COLOR } else { OBSTACLE_COLOR };
        match o.shape {
            ObstacleConfig::Box { position_m: [x, y], size_m: [dx, dy, dz], yaw_rad } => {
                obs.cubes.push(CubePrimitive {
                    pose: Pose::at([x, y, dz * 0.5], yaw_rad),
                    size: [dx, dy, dz].into(),
                    color,
                });
            }
            ObstacleConfig::Cylinder { position_m: [x, y], radius_m, height_m } => {
                obs.cylinders.push(CylinderPrimitive {
                    pose: Pose::at([x, y, height_m * 0.5], 0.0),
                    size: [2.0 * radius_m, 2.0 * radius_m, height_m].into(),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color,
                })
            }
            ObstacleConfig::Tire { position_m: [x, y], outer_radius_m, width_m, height_m } => {
                let r = outer_radius_m - 0.5 * width_m;
                let len = std::f32::consts::TAU * r / TIRE_DRAW_SEGMENTS as f32;
                for k in 0..TIRE_DRAW_SEGMENTS {
                    let a = k as f32 / TIRE_DRAW_SEGMENTS as f32 * std::f32::consts::TAU;
                    obs.cubes.push(CubePrimitive {
                        pose: Pose::at([x + r * a.cos(), y + r * a.sin(), height_m * 0.5], a),
                        size: [width_m, len, height_m].into(),
                        color,
                    });
                }
            }
        }
    }
    let mut entities = vec![obs];
    if let Some(r) = rod.filter(|r| r.tracked) {
        let mut e = SceneEntity::new(t_ns, "rod");
        let ball =
            |p: [f32; 3], d: f32, color| SpherePrimitive { pose: Pose::at(p, 0.0), size: [d, d, d].into(), color };
        e.spheres.push(ball(r.tip_m, 0.06, ROD_COLOR));
        e.spheres.push(ball(r.goal_m, 0.12, GOAL_COLOR));
        entities.push(e);
    }
    if let Some(h) = human.filter(|h| h.tracked) {
        let mut e = SceneEntity::new(t_ns, "human");
        let p = |v: [f32; 3]| Point3 { x: v[0].into(), y: v[1].into(), z: v[2].into() };
        e.lines.push(LinePrimitive {
            kind: 0,
            pose: Pose::at([0.0; 3], 0.0),
            thickness: 0.03,
            scale_invariant: false,
            points: [
                h.left_wrist_m,
                h.left_elbow_m,
                h.left_shoulder_m,
                h.right_shoulder_m,
                h.right_elbow_m,
                h.right_wrist_m,
            ]
            .map(p)
            .into(),
            color: HUMAN_COLOR,
            colors: Vec::new(),
            indices: Vec::new(),
        });
        e.texts.push(TextPrimitive {
            pose: Pose::at([h.pelvis_m[0], h.pelvis_m[1], h.pelvis_m[2] + 1.2], h.yaw_rad),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: HUMAN_COLOR,
            text: "human".into(),
        });
        entities.push(e);
    }
    SceneUpdate { deletions: Vec::new(), entities }
}
