//! Motion capture at the luring session: the NatNet client (`natnet`, `client`), and the mapping from a
//! mocap frame (Motive's names and axes) to lure's roles in the world frame (z up): the six keypoints of
//! the person, the teaching rod's tip, the robot's base and the obstacles (`configs/mocap.toml`).

pub mod client;
pub mod natnet;
pub mod server;
pub mod sync;

use crate::config::{BoneCoordinates, MocapConfig, ObstacleConfig, ObstacleShape, UpAxis};
use crate::geom::{Pose, Quat, Vec3, yaw};
use crate::log::{HumanMsg, ObstacleMsg, RodMsg};
use natnet::{FrameOfData, ModelDef, RigidBodyData};
use std::collections::{BTreeMap, HashMap};

/// Why motion capture failed.
#[derive(Debug, thiserror::Error)]
pub enum MocapError {
    #[error("mocap URL `{url}`: {message}")]
    Url { url: String, message: String },
    #[error("mocap network error ({context}): {source}")]
    Io {
        context: String,
        #[source]
        source: std::io::Error,
    },
    #[error("no answer from the NatNet server at {addr} within {seconds} s ({waiting_for}); is Motive streaming?")]
    Timeout { addr: String, seconds: f32, waiting_for: &'static str },
    #[error("NatNet server at {addr}: {source}")]
    Protocol {
        addr: String,
        #[source]
        source: natnet::NatNetError,
    },
}

/// A tracked body in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    pub world_from_body: Pose,
    pub tracked: bool,
}

/// One mocap frame, named and in the world frame (z up).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MocapFrame {
    pub frame_number: i32,
    /// The server's clock, s.
    pub timestamp_s: f64,
    pub rigid_bodies: BTreeMap<String, Body>,
    /// Per skeleton name, its bones by name (in the world frame, whatever Motive's bone setting).
    pub skeletons: BTreeMap<String, BTreeMap<String, Body>>,
}

/// Where frames come from: a live NatNet stream, or a test's frames.
pub trait MocapSource {
    /// The next frame, waiting at most `timeout`; `None` when none came in time.
    fn next_frame(&mut self, timeout: std::time::Duration) -> Result<Option<MocapFrame>, MocapError>;
    /// Datagrams that could not be decoded (truncated, oversized, garbage), and other counters.
    fn stats(&self) -> SourceStats;
}

/// Counters of a mocap source.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SourceStats {
    pub frames: u64,
    pub malformed: u64,
    /// Frames that arrived with a frame number at or a little below the last one (dropped).
    pub stale: u64,
    /// Frames missing between consecutive frame numbers.
    pub missed: u64,
    /// Frames far from the stream's numbering, dropped unconfirmed ([`sync::FrameSync`]).
    pub unconfirmed: u64,
    /// Times the stream re-synchronised to a new numbering (a Motive restart, a wrap).
    pub resyncs: u64,
    /// Datagrams from senders other than the server (dropped).
    pub foreign: u64,
}

/// The rotation taking Motive's axes to ours.
fn axes(up: UpAxis) -> Quat {
    match up {
        // y up -> z up: (x, y, z) -> (x, -z, y), a +90 deg turn about x.
        UpAxis::Y => Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
        UpAxis::Z => Quat::IDENTITY,
    }
}

fn raw_pose(b: &RigidBodyData) -> Pose {
    let [x, y, z, w] = b.orientation_xyzw;
    let q = Quat::from_xyzw(x, y, z, w);
    let q = if q.length_squared() > 1e-12 && q.is_finite() { q.normalize() } else { Quat::IDENTITY };
    let p = Vec3::from_array(b.position_m);
    Pose::from_parts(if p.is_finite() { p } else { Vec3::ZERO }, q)
}

/// A skeleton's name and, per bone id, the bone's name and its parent's id.
type Skeleton = (String, HashMap<i32, (String, i32)>);

/// Names and bone parents from MODELDEF, and the conversion of frames.
#[derive(Debug, Clone)]
pub struct Mapper {
    rigid_bodies: HashMap<i32, String>,
    /// Skeleton id -> (name, bone id -> (bone name, parent bone id)).
    skeletons: HashMap<i32, Skeleton>,
    up: UpAxis,
    bones: BoneCoordinates,
}

impl Mapper {
    pub fn new(model: &ModelDef, cfg: &MocapConfig) -> Self {
        let rigid_bodies = model.rigid_bodies.iter().map(|r| (r.id, r.name.clone())).collect();
        let skeletons = model
            .skeletons
            .iter()
            .map(|s| {
                let bones = s.bones.iter().map(|b| (b.id & 0xffff, (strip(&b.name, &s.name), b.parent_id))).collect();
                (s.id, (s.name.clone(), bones))
            })
            .collect();
        Self { rigid_bodies, skeletons, up: cfg.up_axis, bones: cfg.bone_coordinates }
    }

    /// A frame in the world frame with names; ids MODELDEF did not name are called `id<N>`.
    pub fn frame(&self, f: &FrameOfData) -> MocapFrame {
        let r = axes(self.up);
        let to_world = |p: Pose| Pose::from_parts(r * p.translation, r * p.rotation * r.inverse());
        let mut out = MocapFrame { frame_number: f.frame_number, timestamp_s: f.timestamp_s, ..MocapFrame::default() };
        for b in &f.rigid_bodies {
            let name = self.rigid_bodies.get(&b.id).cloned().unwrap_or_else(|| format!("id{}", b.id));
            out.rigid_bodies.insert(name, Body { world_from_body: to_world(raw_pose(b)), tracked: b.tracked });
        }
        for s in &f.skeletons {
            let (name, defs) = match self.skeletons.get(&s.id) {
                Some((n, d)) => (n.clone(), Some(d)),
                None => (format!("skeleton{}", s.id), None),
            };
            let by_id: HashMap<i32, &RigidBodyData> = s.bones.iter().map(|b| (b.id & 0xffff, b)).collect();
            let mut bones = BTreeMap::new();
            for (bone_id, b) in &by_id {
                let mut pose = raw_pose(b);
                let mut tracked = b.tracked;
                if self.bones == BoneCoordinates::Local
                    && let Some(defs) = defs
                {
                    // Compose up the parent chain (bounded: a cycle in a bad MODELDEF ends it).
                    let mut parent = defs.get(bone_id).map_or(0, |d| d.1);
                    for _ in 0..64 {
                        let Some(p) = by_id.get(&parent) else { break };
                        pose = raw_pose(p) * pose;
                        tracked &= p.tracked;
                        parent = defs.get(&parent).map_or(0, |d| d.1);
                    }
                }
                let bone_name =
                    defs.and_then(|d| d.get(bone_id)).map_or_else(|| format!("bone{bone_id}"), |d| d.0.clone());
                bones.insert(bone_name, Body { world_from_body: to_world(pose), tracked });
            }
            out.skeletons.insert(name, bones);
        }
        out
    }
}

/// Motive 2.x names bones `<skeleton>_<bone>`; lure uses the bone's own name.
fn strip(bone: &str, skeleton: &str) -> String {
    bone.strip_prefix(skeleton).and_then(|b| b.strip_prefix('_')).unwrap_or(bone).to_string()
}

/// What a frame says about the luring session's roles.
#[derive(Debug, Clone, PartialEq)]
pub struct Roles {
    pub human: Option<HumanMsg>,
    pub rod: Option<RodMsg>,
    /// The robot's base pose.
    pub robot: Option<(Pose, bool)>,
    pub obstacles: Vec<ObstacleMsg>,
    /// Mapped names not in this frame or not tracked.
    pub lost: Vec<String>,
    pub tracked: Vec<String>,
}

/// Picks the roles of `configs/mocap.toml` out of a frame.
pub fn roles(frame: &MocapFrame, cfg: &MocapConfig) -> Roles {
    let mut lost = Vec::new();
    let mut tracked = Vec::new();
    let mut body = |name: &str| -> Option<Body> {
        match frame.rigid_bodies.get(name) {
            Some(b) if b.tracked => {
                tracked.push(name.to_string());
                Some(*b)
            }
            Some(b) => {
                lost.push(name.to_string());
                Some(*b)
            }
            None => {
                lost.push(name.to_string());
                None
            }
        }
    };
    let rod = body(&cfg.rod.rigid_body).map(|b| {
        let tip = b.world_from_body.transform_point(Vec3::from_array(cfg.rod.offset_m));
        RodMsg { tip_m: tip.to_array(), goal_m: [tip.x, tip.y, 0.0], tracked: b.tracked }
    });
    let robot = body(&cfg.robot.rigid_body).map(|b| {
        let offset = Pose::from_translation(Vec3::from_array(cfg.robot.offset_m));
        (b.world_from_body * offset, b.tracked)
    });
    let mut obstacles = Vec::new();
    for (i, o) in cfg.obstacles.iter().enumerate() {
        if let Some(b) = body(&o.rigid_body) {
            let p = b.world_from_body.translation;
            let position_m = [p.x, p.y];
            let yaw_rad = yaw(b.world_from_body.rotation);
            let shape = match o.shape {
                ObstacleShape::Box { size_m } => ObstacleConfig::Box { position_m, size_m, yaw_rad },
                ObstacleShape::Cylinder { radius_m, height_m } => {
                    ObstacleConfig::Cylinder { position_m, radius_m, height_m }
                }
                ObstacleShape::Tire { outer_radius_m, width_m, height_m } => {
                    ObstacleConfig::Tire { position_m, outer_radius_m, width_m, height_m }
                }
            };
            obstacles.push(ObstacleMsg { id: i as u32, distractor: o.distractor, shape });
        }
    }
    let h = &cfg.human;
    let skeleton =
        if h.skeleton.is_empty() { frame.skeletons.values().next() } else { frame.skeletons.get(&h.skeleton) };
    let human = match skeleton {
        Some(bones) => {
            let mut ok = true;
            let mut p = |name: &str| -> [f32; 3] {
                match bones.get(name) {
                    Some(b) => {
                        ok &= b.tracked;
                        b.world_from_body.translation.to_array()
                    }
                    None => {
                        ok = false;
                        [0.0; 3]
                    }
                }
            };
            let (ls, le, lw) = (p(&h.left_shoulder), p(&h.left_elbow), p(&h.left_wrist));
            let (rs, re, rw) = (p(&h.right_shoulder), p(&h.right_elbow), p(&h.right_wrist));
            let pelvis = p(&h.pelvis);
            // Facing: the shoulder line (right to left) turned -90 deg about z.
            let d = Vec3::from_array(ls) - Vec3::from_array(rs);
            let yaw_rad = (-d.x).atan2(d.y);
            let name = if h.skeleton.is_empty() { "skeleton".to_string() } else { h.skeleton.clone() };
            if ok {
                tracked.push(name)
            } else {
                lost.push(name)
            }
            Some(HumanMsg {
                left_shoulder_m: ls,
                left_elbow_m: le,
                left_wrist_m: lw,
                right_shoulder_m: rs,
                right_elbow_m: re,
                right_wrist_m: rw,
                pelvis_m: pelvis,
                yaw_rad,
                tracked: ok,
            })
        }
        None => {
            lost.push(if h.skeleton.is_empty() { "skeleton".into() } else { h.skeleton.clone() });
            None
        }
    };
    Roles { human, rod, robot, obstacles, lost, tracked }
}

/// What the first frames of a session say about the set-up: a person standing (pelvis 0.5-1.5 m above the
/// floor, shoulders above the pelvis), the rod's tip and the robot's base near the floor (below 1.5 m and
/// 0.8 m, above -0.3 m). A scene that fails this is most often streamed with the other up axis, or in
/// centimetres; each problem names the setting to change.
pub fn setup_problems(r: &Roles, cfg: &MocapConfig) -> Vec<String> {
    let axis = match cfg.up_axis {
        UpAxis::Y => "y",
        UpAxis::Z => "z",
    };
    let hint =
        format!("check Motive's Up Axis against `mocap.up_axis` (now \"{axis}\") and that Motive streams metres");
    let mut out = Vec::new();
    if let Some(h) = r.human.as_ref().filter(|h| h.tracked) {
        let pelvis = h.pelvis_m[2];
        if !(0.5..=1.5).contains(&pelvis) {
            out.push(format!("the person's pelvis is {pelvis:.2} m above the floor, not 0.5-1.5 m: {hint}"));
        }
        let shoulders = 0.5 * (h.left_shoulder_m[2] + h.right_shoulder_m[2]);
        if shoulders <= pelvis {
            out.push(format!(
                "the person's shoulders ({shoulders:.2} m) are not above the pelvis ({pelvis:.2} m): {hint}"
            ));
        }
    }
    if let Some(rod) = r.rod.as_ref().filter(|r| r.tracked) {
        let z = rod.tip_m[2];
        if !(-0.3..=1.5).contains(&z) {
            out.push(format!("the rod's tip is {z:.2} m above the floor, not below 1.5 m: {hint}"));
        }
    }
    if let Some((pose, true)) = r.robot {
        let z = pose.translation.z;
        if !(-0.3..=0.8).contains(&z) {
            out.push(format!("the robot's base is {z:.2} m above the floor, not below 0.8 m: {hint}"));
        }
    }
    out
}
