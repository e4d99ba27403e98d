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
