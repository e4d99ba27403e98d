//! URDF to [`RobotModel`], with urdf-rs doing the XML.

use super::{BodyModel, ColliderModel, Inertial, JointModel, RobotError, RobotModel, Shape};
use crate::config::RobotConfig;
use crate::geom::{Pose, Vec3, quat_from_rpy};
use rapier3d::math::Matrix as Mat3;
use std::collections::{BTreeMap, VecDeque};

fn pose_of(p: &urdf_rs::Pose) -> Pose {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Pose::from_parts(Vec3::new(x as f32, y as f32, z as f32), quat_from_rpy(r as f32, pi as f32, ya as f32))
}

/// Reads the URDF the robot config names and resolves its joints and feet. lure reads no visuals: they are
/// dropped before parsing, so a description as manufacturers ship it (several `<material>` elements in a
/// visual, which ROS's parser takes and urdf-rs refuses as a repeated field; mesh visuals) loads.
pub fn load(cfg: &RobotConfig) -> Result<RobotModel, RobotError> {
    let path = cfg.urdf.display().to_string();
    let read = |message: String| RobotError::Read { path: path.clone(), message };
    let text = std::fs::read_to_string(&cfg.urdf).map_err(|e| read(e.to_string()))?;
    let robot = urdf_rs::read_from_string(&without_visuals(&text)).map_err(|e| read(e.to_string()))?;
    from_urdf(&robot, cfg, &path)
}

/// `xml` without its comments and `<visual>` elements (which do not nest), everything else as it was.
pub fn without_visuals(xml: &str) -> String {
    let mut out = String::with_capacity(xml.len());
    let mut rest = xml;
    loop {
        let comment = rest.find("<!--");
        let visual = find_tag(rest, "visual");
        match (comment, visual) {
            (Some(c), v) if v.is_none_or(|v| c < v) => {
                out.push_str(&rest[..c]);
                // An unclosed comment runs to the end; the parser reports what is left.
                rest = rest[c..].find("-->").map_or("", |e| &rest[c + e + 3..]);
            }
            (_, Some(v)) => {
                out.push_str(&rest[..v]);
                let after = &rest[v..];
                let Some(open_end) = after.find('>') else {
                    // A cut-off tag: leave it for the parser to report.
                    out.push_str(after);
                    return out;
                };
                rest = if after[..open_end].ends_with('/') {
                    &after[open_end + 1..]
                } else {
                    match after.find("</visual>") {
                        Some(e) => &after[e + "</visual>".len()..],
                        None => {
                            out.push_str(after);
                            return out;
                        }
                    }
                };
            }
            _ => {
                out.push_str(rest);
                return out;
            }
        }
    }
}

/// Where the first `<name` start tag is (followed by whitespace, `>` or `/`).
fn find_tag(s: &str, name: &str) -> Option<usize> {
    let open = format!("<{name}");
    let mut from = 0;
    while let Some(i) = s[from..].find(&open) {
        let at = from + i;
        match s[at + open.len()..].chars().next() {
            Some(c) if c.is_whitespace() || c == '>' || c == '/' => return Some(at),
            None => return None,
            _ => from = at + open.len(),
        }
    }
    None
}

/// Builds the model from a parsed URDF; `path` only names it in errors.
pub fn from_urdf(robot: &urdf_rs::Robot, cfg: &RobotConfig, path: &str) -> Result<RobotModel, RobotError> {
    let links: BTreeMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let missing_link = |link: &str| RobotError::MissingLink { path: path.to_string(), link: link.to_string() };
    if !links.contains_key(cfg.base_link.as_str()) {
        return Err(missing_link(&cfg.base_link));
    }
    for name in &cfg.joint_names {
        let Some(j) = robot.joints.iter().find(|j| &j.name == name) else {
            let mut known: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
            known.sort();
            return Err(RobotError::MissingJoint {
                path: path.to_string(),
                joint: name.clone(),
                known: known.join(", "),
            });
        };
        let bad = |message: String| RobotError::BadJoint { path: path.to_string(), joint: name.clone(), message };
        if !matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous) {
            return Err(bad(format!("expected a revolute joint, found {:?}", j.joint_type)));
        }
        let a = j.axis.xyz.0;
        if (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt() < 1e-9 {
            return Err(bad("zero rotation axis".into()));
        }
        if !(j.limit.effort > 0.0) {
            return Err(bad("no positive effort limit: PD torques need one to clip to".into()));
        }
        if j.joint_type == urdf_rs::JointType::Revolute && !(j.limit.lower <= j.limit.upper) {
            return Err(bad(format!("lower limit {} above upper limit {}", j.limit.lower, j.limit.upper)));
        }
    }

    // Walk the tree from the base: a fixed joint merges its child into the parent's body, an actuated joint
    // starts a new body. `link_body[link] = (body index, body_from_link)`.
    let mut bodies: Vec<BodyModel> = Vec::new();
    let mut link_body: BTreeMap<String, (usize, Pose)> = BTreeMap::new();
    let mut joint_parent: BTreeMap<String, (usize, Pose, usize)> = BTreeMap::new(); // joint -> (parent, pose, child)
    let mut warnings = Vec::new();
    let new_body = |link: &str| BodyModel {
        link: link.to_string(),
        merged_links: Vec::new(),
        inertial: Inertial { mass_kg: 0.0, com_in_body: Vec3::ZERO, inertia: Mat3::ZERO },
        colliders: Vec::new(),
    };
    bodies.push(new_body(&cfg.base_link));
    link_body.insert(cfg.base_link.clone(), (0, Pose::IDENTITY));
    let mut queue = VecDeque::from([cfg.base_link.clone()]);
    while let Some(link) = queue.pop_front() {
        let (body, body_from_link) = link_body[&link];
        for j in robot.joints.iter().filter(|j| j.parent.link == link) {
            let child = j.child.link.as_str();
            let link_err = |message: &str| RobotError::BadLink {
                path: path.to_string(),
                link: child.to_string(),
                message: message.to_string(),
            };
            if !links.contains_key(child) {
                return Err(link_err(&format!("child of joint `{}` is not defined", j.name)));
            }
            if link_body.contains_key(child) {
                return Err(link_err("reached twice: the URDF is not a tree"));
            }
            let body_from_joint = body_from_link * pose_of(&j.origin);
            let actuated = cfg.joint_names.iter().any(|n| n == &j.name);
            match (&j.joint_type, actuated) {
                (urdf_rs::JointType::Fixed, _) => {
                    link_body.insert(child.to_string(), (body, body_from_joint));
                }
                (_, true) => {
                    bodies.push(new_body(child));
                    let idx = bodies.len() - 1;
                    link_body.insert(child.to_string(), (idx, Pose::IDENTITY));
                    joint_parent.insert(j.name.clone(), (body, body_from_joint, idx));
                }
                (t, false) => {
                    return Err(RobotError::BadJoint {
                        path: path.to_string(),
                        joint: j.name.clone(),
                        message: format!("a movable ({t:?}) joint that the robot config's joint_names does not list"),
                    });
                }
            }
            queue.push_back(child.to_string());
        }
    }

    // Masses, inertias and collision shapes of every reached link, into its body.
    for (link_name, (body, body_from_link)) in &link_body {
        let link = links[link_name.as_str()];
        let b = &mut bodies[*body];
        b.merged_links.push(link_name.clone());
        let m = link.inertial.mass.value as f32;
        if m > 0.0 {
            let frame = *body_from_link * pose_of(&link.inertial.origin);
            let i = &link.inertial.inertia;
            let local = Mat3::from_cols_array(&[
                i.ixx as f32,
                i.ixy as f32,
                i.ixz as f32,
                i.ixy as f32,
                i.iyy as f32,
                i.iyz as f32,
                i.ixz as f32,
                i.iyz as f32,
                i.izz as f32,
            ]);
            let r = Mat3::from_quat(frame.rotation);
            b.inertial = combine(
                b.inertial,
                Inertial { mass_kg: m, com_in_body: frame.translation, inertia: r * local * r.transpose() },
            );
        }
        for c in &link.collision {
            let body_from_shape = *body_from_link * pose_of(&c.origin);
            let shape = match &c.geometry {
                urdf_rs::Geometry::Box { size } => {
                    Shape::Box { half_extents: Vec3::new(size.0[0] as f32, size.0[1] as f32, size.0[2] as f32) * 0.5 }
                }
                urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius as f32 },
                urdf_rs::Geometry::Cylinder { radius, length } => {
                    Shape::Cylinder { radius: *radius as f32, half_length: *length as f32 * 0.5 }
                }
                urdf_rs::Geometry::Capsule { radius, length } => {
                    Shape::Capsule { radius: *radius as f32, half_length: *length as f32 * 0.5 }
                }
                urdf_rs::Geometry::Mesh { filename, .. } => {
                    warnings.push(format!("link `{link_name}`: mesh collision `{filename}` skipped (primitives only)"));
                    continue;
                }
            };
            b.colliders.push(ColliderModel { link: link_name.clone(), shape, body_from_shape });
        }
    }
    for b in &mut bodies {
        b.merged_links.sort_by_key(|l| l != &b.link);
        if !(b.inertial.mass_kg > 0.0) {
            return Err(RobotError::BadLink {
                path: path.to_string(),
                link: b.link.clone(),
                message: "this body (with its fixed children) has no mass".into(),
            });
        }
    }

    let mut joints = Vec::with_capacity(cfg.joint_names.len());
    for name in &cfg.joint_names {
        let Some(&(parent, parent_from_joint, child)) = joint_parent.get(name) else {
            return Err(RobotError::BadJoint {
                path: path.to_string(),
                joint: name.clone(),
                message: format!("not reachable from base link `{}`", cfg.base_link),
            });
        };
        let Some(j) = robot.joints.iter().find(|j| &j.name == name) else { unreachable!("checked above") };
        let a = j.axis.xyz.0;
        let continuous = j.joint_type == urdf_rs::JointType::Continuous;
        joints.push(JointModel {
            name: name.clone(),
            parent,
            child,
            parent_from_joint,
            axis: Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32).normalize(),
            lower_rad: if continuous { f32::NEG_INFINITY } else { j.limit.lower as f32 },
            upper_rad: if continuous { f32::INFINITY } else { j.limit.upper as f32 },
            effort_nm: j.limit.effort as f32,
            velocity_radps: j.limit.velocity as f32,
        });
    }

    let mut feet = Vec::with_capacity(cfg.foot_links.len());
    for foot in &cfg.foot_links {
        let Some(&(body, _)) = link_body.get(foot) else {
            return Err(missing_link(foot));
        };
        if !bodies[body].colliders.iter().any(|c| &c.link == foot) {
            return Err(RobotError::BadLink {
                path: path.to_string(),
                link: foot.clone(),
                message: "a foot needs a collision shape (a sphere)".into(),
            });
        }
        feet.push((body, foot.clone()));
    }
    Ok(RobotModel { name: robot.name.clone(), bodies, joints, feet, warnings })
}

/// Combines two sets of mass properties given in the same frame (parallel-axis theorem).
fn combine(a: Inertial, b: Inertial) -> Inertial {
    let m = a.mass_kg + b.mass_kg;
    if m <= 0.0 {
        return a;
    }
    let com = (a.com_in_body * a.mass_kg + b.com_in_body * b.mass_kg) / m;
    let shift = |i: &Inertial| {
        let d = i.com_in_body - com;
        let outer = Mat3::from_cols(d * d.x, d * d.y, d * d.z);
        i.inertia + (Mat3::IDENTITY * d.length_squared() - outer) * i.mass_kg
    };
    Inertial { mass_kg: m, com_in_body: com, inertia: shift(&a) + shift(&b) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn visuals_and_comments_are_dropped_and_nothing_else() {
        let xml = "<robot><!-- <visual> --><link name=\"a\"><visual><material name=\"x\"/><material name=\"y\"/></visual><visual/><visuals/><collision/></link></robot>";
        assert_eq!(without_visuals(xml), "<robot><link name=\"a\"><visuals/><collision/></link></robot>");
        // Cut-off input is passed on for the parser to report.
        assert_eq!(without_visuals("<robot><visual"), "<robot><visual");
        assert_eq!(without_visuals("<robot><!-- open"), "<robot>");
    }
    use crate::config::RobotConfig;

    fn go2() -> RobotModel {
        let cfg = crate::config::load::<RobotConfig>(None, &[]).unwrap().value;
        load(&cfg).unwrap()
    }

    #[test]
    fn go2_has_13_bodies_12_joints_and_the_published_figures() {
        let m = go2();
        assert_eq!(m.bodies.len(), 13);
        assert_eq!(m.joints.len(), 12);
        assert!((m.total_mass_kg() - 15.017).abs() < 0.01, "{}", m.total_mass_kg());
        let calf = &m.joints[2];
        assert_eq!(calf.name, "FL_calf_joint");
        assert_eq!(calf.effort_nm, 45.43);
        assert!((calf.parent_from_joint.translation.z + 0.213).abs() < 1e-6);
        // The foot link is merged into the calf body.
        assert!(m.bodies[m.feet[0].0].merged_links.contains(&"FL_foot".to_string()));
    }

    #[test]
    fn standing_pose_puts_feet_under_hips() {
        let m = go2();
        let q = [0.0, 0.9, -1.8].repeat(4);
        let poses = m.forward_kinematics(Pose::IDENTITY, &q);
        let (body, _) = &m.feet[0];
        let foot = poses[*body].transform_point(Vec3::new(0.0, 0.0, -0.213));
        assert!((foot.x - 0.1934).abs() < 1e-3, "{foot:?}");
        assert!((foot.z + 2.0 * 0.213 * 0.9f32.cos()).abs() < 1e-3, "{foot:?}");
    }

    #[test]
    fn combine_uses_parallel_axis() {
        let p = |x: f32| Inertial { mass_kg: 1.0, com_in_body: Vec3::new(x, 0.0, 0.0), inertia: Mat3::ZERO };
        let c = combine(p(1.0), p(-1.0));
        assert_eq!(c.com_in_body, Vec3::ZERO);
        assert!((c.inertia.y_axis.y - 2.0).abs() < 1e-6 && c.inertia.x_axis.x.abs() < 1e-6);
    }
}
