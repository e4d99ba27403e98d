//! The heightmap and obstacle map over known terrain give the right cells; contacts are seen.

use super::util::{defaults, world_with_robot};
use lure::config::{HeightfieldConfig, ObstacleConfig, SceneConfig};
use lure::geom::{Pose, Quat, Vec3};
use lure::sim::grid_points;
use std::f32::consts::FRAC_PI_2;

fn scene_with(obstacles: Vec<ObstacleConfig>) -> SceneConfig {
    SceneConfig { name: "test".into(), obstacles, ..SceneConfig::default() }
}

/// Heights on the default 12 x 11 grid over a 0.15 m box 1 m ahead, and the obstacle map from them.
#[test]
fn heightmap_and_obstacle_map_over_a_box() {
    let d = defaults(&[], &[]);
    let scene =
        scene_with(vec![ObstacleConfig::Box { position_m: [1.0, 0.0], size_m: [0.3, 2.0, 0.15], yaw_rad: 0.0 }]);
    let mut w = world_with_robot(&d, &scene);
    w.step();
    let hm = w.heightmap(0, None);
    assert_eq!((hm.nx, hm.ny), (12, 11));
    assert!(hm.ground_under_base_m.abs() < 1e-4);
    // Samples along x are -0.45 + 0.15 i: i = 9 (0.90 m) and 10 (1.05 m) are on the box.
    for ix in 0..12 {
        for iy in 0..11 {
            let expected = if ix == 9 || ix == 10 { 0.15 } else { 0.0 };
            assert!((hm.at(ix, iy) - expected).abs() < 1e-3, "cell ({ix}, {iy}): {} vs {expected}", hm.at(ix, iy));
        }
    }
    let map = hm.obstacle_map(0.05);
    assert_eq!(map.iter().map(|&c| c as usize).sum::<usize>(), 2 * 11);
    assert!(map[9 * 11..11 * 11].iter().all(|&c| c == 1));
    // The navigation grid (21 x 21 over 4 x 4 m) sees the box too.
    let om = w.obstacle_map(0);
    assert_eq!(om.len(), 21 * 21);
    assert!(om.contains(&1));
}

/// The grid turns with the robot's heading: facing +y, "ahead" is world +y.
#[test]
fn heightmap_follows_the_heading() {
    let d = defaults(&[], &[]);
    let scene = scene_with(vec![
        ObstacleConfig::Box { position_m: [0.0, 1.0], size_m: [2.0, 0.3, 0.15], yaw_rad: 0.0 },
        ObstacleConfig::Cylinder { position_m: [-1.5, -1.5], radius_m: 0.3, height_m: 0.4 },
    ]);
    let mut w = world_with_robot(&d, &scene);
    w.reset_robot(0, Pose::from_parts(Vec3::new(0.0, 0.0, 0.29), Quat::from_rotation_z(FRAC_PI_2)));
    w.step();
    let pose = w.state(0).world_from_base;
    let hm = w.heightmap(0, None);
    let grid = &w.config().heightmap;
    let mut on_box = 0;
    for (i, p) in grid_points(grid, &pose).enumerate() {
        let inside = p.y > 0.85 && p.y < 1.15 && p.x.abs() < 1.0;
        let near_edge = (p.y - 0.85).abs() < 0.01 || (p.y - 1.15).abs() < 0.01;
        if near_edge {
            continue;
        }
        let expected = if inside { 0.15 } else { 0.0 };
        on_box += usize::from(inside);
        assert!((hm.heights_m[i] - expected).abs() < 1e-3, "sample {i} at {p:?}: {}", hm.heights_m[i]);
    }
    assert_eq!(on_box, 2 * 11);
}

/// Tires are rings: the centre is free, the tread is an obstacle. The heightfield lies within its amplitude.
#[test]
fn tires_and_heightfield_sense_right() {
    let d = defaults(&[], &[]);
    let mut scene = scene_with(vec![ObstacleConfig::Tire {
        position_m: [1.0, 0.0],
        outer_radius_m: 0.3,
        width_m: 0.12,
        height_m: 0.2,
    }]);
    scene.heightfield =
        Some(HeightfieldConfig { center_m: [-3.0, 0.0], size_m: 2.0, samples: 21, amplitude_m: 0.04, seed: 1 });
    let mut w = world_with_robot(&d, &scene);
    w.step();
    let grid = lure::config::GridConfig {
        x_range_m: [0.7, 1.3],
        y_range_m: [0.0, 0.0],
        nx: 31,
        ny: 1,
        ..w.config().heightmap.clone()
    };
    let hm = w.heightmap(0, Some(&grid));
    let at = |x: f32| hm.heights_m[((x - 0.7) / 0.02).round() as usize];
    assert!(at(1.0).abs() < 1e-3, "tire centre is open: {}", at(1.0));
    assert!((at(0.76) - 0.2).abs() < 1e-3 && (at(1.24) - 0.2).abs() < 1e-3, "tread: {} {}", at(0.76), at(1.24));
    let rough =
        lure::config::GridConfig { x_range_m: [-3.8, -2.2], y_range_m: [-0.8, 0.8], nx: 9, ny: 9, ..grid.clone() };
    let hf = w.heightmap(0, Some(&rough));
    assert!(hf.heights_m.iter().all(|h| (-1e-4..=0.0401).contains(h)), "{:?}", hf.heights_m);
    assert!(hf.heights_m.iter().any(|h| *h > 0.005), "the patch is not flat");
}

/// Standing, all four feet touch the ground and nothing else does.
#[test]
fn foot_contacts_when_standing() {
    let d = defaults(&[], &[]);
    let mut w = world_with_robot(&d, &SceneConfig::default());
    for _ in 0..400 {
        w.step();
    }
    assert_eq!(w.foot_contacts(0), [true; 4]);
    assert_eq!(w.body_collisions(0), 0);
    let f: f32 = w.foot_forces_n(0).iter().sum();
    let weight = d.model.total_mass_kg() * 9.81;
    assert!((f - weight).abs() < 0.15 * weight, "feet carry {f} N of {weight} N");
}
