//! The synthetic person streamed as Motive streams a person: the human model's keypoints for a gesture, as
//! the baseline skeleton's bones (`Hip`, `LUArm`, `LFArm`, `LHand`, `RUArm`, `RFArm`, `RHand`; y up,
//! global coordinates, the names `configs/mocap.toml` maps), and the robot's rigid body where it stands.

use super::Style;
use super::body::{Gesture, keypoints};
use crate::geom::Vec3;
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
const SKELETON_ID: i32 = 9;
const ROBOT_BODY_ID: i32 = 2;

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
        let def = |name: &str, id, parent_id| RigidBodyDef { name: name.into(), id, parent_id, offset_m: [0.0; 3] };
        ModelDef {
            rigid_bodies: vec![def("robot", ROBOT_BODY_ID, -1)],
            skeletons: vec![SkeletonDef {
                name: "Skeleton".into(),
                id: SKELETON_ID,
                bones: BONES.iter().map(|(n, id, p)| def(&format!("Skeleton_{n}"), *id, *p)).collect(),
            }],
            ..ModelDef::default()
        }
    }

    fn frame(&mut self, n: i32, t_s: f32) -> Option<FrameOfData> {
        if t_s > self.stream_s {
            return None;
        }
        let h = keypoints(self.position, self.yaw, self.gesture, t_s, 1.0, &self.style);
        // Ours (x, y, z) is Motive's (x, z, -y).
        let motive = |p: [f32; 3]| [p[0], p[2], -p[1]];
        let body = |id, p: [f32; 3]| RigidBodyData {
            id,
            position_m: motive(p),
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
            mean_error_m: 0.0005,
            tracked: true,
        };
        let bones = [
            h.pelvis_m,
            h.left_shoulder_m,
            h.left_elbow_m,
            h.left_wrist_m,
            h.right_shoulder_m,
            h.right_elbow_m,
            h.right_wrist_m,
        ];
        Some(FrameOfData {
            frame_number: n,
            rigid_bodies: vec![body(ROBOT_BODY_ID, self.robot_at.to_array())],
            skeletons: vec![SkeletonData {
                id: SKELETON_ID,
                bones: BONES.iter().zip(bones).map(|((_, id, _), p)| body((SKELETON_ID << 16) | id, p)).collect(),
            }],
            timestamp_s: f64::from(t_s),
            ..FrameOfData::default()
        })
    }
}
