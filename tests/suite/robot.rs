//! URDF loading: the shipped robot, another URDF with the same structure, and broken files.

use super::util::repo;
use lure::config::{self, RobotConfig};
use lure::robot;

fn cfg_with(urdf: &std::path::Path, sets: &[String]) -> RobotConfig {
    let mut c = config::load::<RobotConfig>(Some(&repo().join("configs/robot.toml")), sets).unwrap().value;
    c.urdf = urdf.to_path_buf();
    c
}

fn shipped_urdf() -> String {
    std::fs::read_to_string(repo().join("assets/robots/go2/go2.urdf")).unwrap()
}

#[test]
fn missing_joint_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.urdf");
    std::fs::write(&path, shipped_urdf().replace("RL_calf_joint", "RL_knee")).unwrap();
    let err = robot::load(&cfg_with(&path, &[])).unwrap_err().to_string();
    assert!(err.contains("RL_calf_joint") && err.contains("broken.urdf"), "{err}");
}

#[test]
fn malformed_and_missing_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.urdf");
    std::fs::write(&path, "<robot name=\"x\"><link name=\"base\"></robot").unwrap();
    let err = robot::load(&cfg_with(&path, &[])).unwrap_err().to_string();
    assert!(err.contains("bad.urdf"), "{err}");
    let err = robot::load(&cfg_with(&dir.path().join("none.urdf"), &[])).unwrap_err().to_string();
    assert!(err.contains("none.urdf"), "{err}");
    // A fixed joint where an actuated one is expected.
    std::fs::write(
        &path,
        shipped_urdf().replacen("name=\"FL_hip_joint\" type=\"revolute\"", "name=\"FL_hip_joint\" type=\"fixed\"", 1),
    )
    .unwrap();
    let err = robot::load(&cfg_with(&path, &[])).unwrap_err().to_string();
    assert!(err.contains("FL_hip_joint") && err.contains("revolute"), "{err}");
}

/// A description with other joint names and extra fixed links (an IMU, a separate trunk link, feet on
/// fixed joints, as in Unitree's Go1/Go2 descriptions) loads by naming its joints in the robot config.
#[test]
fn another_urdf_with_the_same_structure_loads() {
    let mut text = shipped_urdf();
    for leg in ["FL", "FR", "RL", "RR"] {
        text = text.replace(&format!("{leg}_hip_joint"), &format!("{leg}_abad"));
    }
    text = text.replace("name=\"base\"", "name=\"trunk\"").replace("link=\"base\"", "link=\"trunk\"");
    let extra = r#"  <link name="base"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.001"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="floating_base" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="base"/><child link="trunk"/></joint>
  <link name="imu"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="imu_joint" type="fixed"><origin xyz="-0.02 0 0.005" rpy="0 0 0"/><parent link="trunk"/><child link="imu"/></joint>
</robot>"#;
    text = text.replace("</robot>", extra);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("other.urdf");
    std::fs::write(&path, text).unwrap();
    let names: Vec<String> = ["FL", "FR", "RL", "RR"]
        .iter()
        .flat_map(|l| [format!("\"{l}_abad\""), format!("\"{l}_thigh_joint\""), format!("\"{l}_calf_joint\"")])
        .collect();
    let sets = vec![format!("joint_names=[{}]", names.join(", "))];
    let model = robot::load(&cfg_with(&path, &sets)).unwrap();
    assert_eq!(model.bodies.len(), 13);
    assert!(model.bodies[0].merged_links.contains(&"imu".to_string()));
    assert!(model.bodies[0].merged_links.contains(&"trunk".to_string()));
    assert!((model.total_mass_kg() - 15.028).abs() < 1e-3, "{}", model.total_mass_kg());
    assert_eq!(model.joints[0].name, "FL_abad");
}

/// A description as manufacturers ship it (tests/fixtures/go2_manufacturer_style.urdf: visuals with several
/// materials each, mesh visuals, a mesh collision, extra fixed links, transmissions, gazebo tags) loads,
/// keeping only what lure reads, and stands like the shipped robot.
#[test]
fn a_description_as_manufacturers_ship_it_loads_and_stands() {
    let path = repo().join("tests/fixtures/go2_manufacturer_style.urdf");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("<material name=\"dark\">"), "the fixture repeats materials in its visuals");
    // urdf-rs alone refuses it, as it refuses Unitree's go2_description.urdf.
    assert!(lure_urdf_rs_refuses(&text));
    let model = robot::load(&cfg_with(&path, &[])).unwrap();
    let shipped = robot::load(&cfg_with(&repo().join("assets/robots/go2/go2.urdf"), &[])).unwrap();
    assert_eq!(model.joints.len(), 12);
    assert_eq!(model.bodies.len(), shipped.bodies.len());
    for link in ["imu", "radar", "head"] {
        assert!(model.bodies[0].merged_links.contains(&link.to_string()), "{link} merges into the trunk");
    }
    assert!(model.warnings.iter().any(|w| w.contains("radar") && w.contains("mesh")), "{:?}", model.warnings);
    assert!((model.total_mass_kg() - shipped.total_mass_kg() - 0.001).abs() < 1e-4, "{}", model.total_mass_kg());
    // It stands as the shipped robot does.
    let stand = |urdf: &std::path::Path| {
        let mut d = super::util::defaults(&[], &[]);
        d.robot.urdf = urdf.to_path_buf();
        d.model = std::sync::Arc::new(robot::load(&d.robot).unwrap());
        let mut w = super::util::world_with_robot(&d, &super::util::flat());
        super::util::run(&mut w, 2.0, |_| {});
        w.state(0).world_from_base.translation.z
    };
    let (a, b) = (stand(&path), stand(&repo().join("assets/robots/go2/go2.urdf")));
    assert!((a - b).abs() < 0.01, "base height {a} against {b}");
}

fn lure_urdf_rs_refuses(text: &str) -> bool {
    urdf_rs::read_from_string(text).is_err()
}
