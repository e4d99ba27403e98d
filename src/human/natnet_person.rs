//! The synthetic person streamed as Motive streams a person: the human model's keypoints for a gesture, as
//! the baseline skeleton's bones (`Hip`, `LUArm`, `LFArm`, `LHand`, `RUArm`, `RFArm`, `RHand`; y up,
//! global coordinates, the names `configs/mocap.toml` maps), and the robot's rigid body where it stands.

use super::Style;
use super::body::{Gesture, keypoints};
use crate::geom::Vec3;
use crate::log::HumanMsg;
use crate::mocap::natnet::{FrameOfData, ModelDef, RigidBodyData, RigidBodyDef, SkeletonData, SkeletonDef};
use crate::mocap::server::Scene;

/// Motive's baseline skeleton's upper body: each bone's name, id and parent (1 = Hip), in the order the frames
/// list them.
pub const BONES: [(&str, i32, i32); 7] = [
    ("Hip", 1, 0),
    ("LUArm", 2, 1),
    ("LFArm", 3, 2),
    ("LHand", 4, 3),
    ("RUArm", 5, 1),
    ("RFArm", 6, 5),
    ("RHand", 7, 6),
];
pub const SKELETON_ID: i32 = 9;
/// The robot's rigid body's streaming id.
pub const ROBOT_BODY_ID: i32 = 2;

/// The scene's model as Motive describes it: the robot's rigid body, the rigid bodies `named` (ids from
/// `first_id` up), and the person's skeleton.
pub fn person_model(named: &[String], first_id: i32) -> ModelDef {
    let def = |name: &str, id, parent_id| RigidBodyDef { name: name.into(), id, parent_id, offset_m: [0.0; 3] };
    let mut rigid_bodies = vec![def("robot", ROBOT_BODY_ID, -1)];
    rigid_bodies.extend(named.iter().zip(first_id..).map(|(name, id)| def(name, id, -1)));
    ModelDef {
        rigid_bodies,
        skeletons: vec![SkeletonDef {
            name: "Skeleton".into(),
            id: SKELETON_ID,
            bones: BONES.iter().map(|(n, id, p)| def(&format!("Skeleton_{n}"), *id, *p)).collect(),
        }],
        ..ModelDef::default()
    }
}

/// A rigid body at `p` (our frame, m) turned `yaw` about our z (rad), as Motive streams it: y up, so ours
/// (x, y, z) is Motive's (x, z, -y) and our yaw one about its y.
pub fn motive_body(id: i32, p: [f32; 3], yaw: f32) -> RigidBodyData {
    RigidBodyData {
        id,
        position_m: [p[0], p[2], -p[1]],
        orientation_xyzw: [0.0, (0.5 * yaw).sin(), 0.0, (0.5 * yaw).cos()],
        mean_error_m: 0.0005,
        tracked: true,
    }
}

/// The person's keypoints `h` as the skeleton's bones, as Motive streams them.
pub fn skeleton(h: &HumanMsg) -> SkeletonData {
    let bones = [
        h.pelvis_m,
        h.left_shoulder_m,
        h.left_elbow_m,
        h.left_wrist_m,
        h.right_shoulder_m,
        h.right_elbow_m,
        h.right_wrist_m,
    ];
    SkeletonData {
        id: SKELETON_ID,
        bones: BONES.iter().zip(bones).map(|((_, id, _), p)| motive_body((SKELETON_ID << 16) | id, p, 0.0)).collect(),
    }
}

/// A person at `position` facing `yaw`, making `gesture`, streamed for `stream_s` (then silent).
pub struct NatNetPerson {
    pub position: Vec3,
    pub yaw: f32,
    pub gesture: Gesture,
    pub style: Style,
    pub stream_s: f32,
    /// Where the robot's rigid body is (our frame), m.
    pub robot_at: Vec3,
}

impl Scene for NatNetPerson {
    fn model(&self) -> ModelDef {
        person_model(&[], 0)
    }

    fn frame(&mut self, n: i32, t_s: f32) -> Option<FrameOfData> {
        if t_s > self.stream_s {
            return None;
        }
        let h = keypoints(self.position, self.yaw, self.gesture, t_s, 1.0, &self.style);
        Some(FrameOfData {
            frame_number: n,
            rigid_bodies: vec![motive_body(ROBOT_BODY_ID, self.robot_at.to_array(), 0.0)],
            skeletons: vec![skeleton(&h)],
            timestamp_s: f64::from(t_s),
            ..FrameOfData::default()
        })
    }
}
