//! The robot-frame heightmap and binary obstacle map computed from a log's obstacle list, without a
//! simulator: the same grid and threshold as the simulator's ray casts (`sim::grid_points`), the heights
//! from the obstacles' shapes on flat ground at z = 0.

use crate::config::{GridConfig, ObstacleConfig};
use crate::geom::{Pose, Vec3};
use crate::log::ObstacleMsg;
use crate::sim::{HeightMap, grid_points};

/// Height of the terrain at world point (x, y): the tallest obstacle covering it, else 0.
pub fn height_at(obstacles: &[ObstacleMsg], x: f32, y: f32) -> f32 {
    obstacles.iter().map(|o| shape_height(&o.shape, x, y)).fold(0.0, f32::max)
}

fn shape_height(shape: &ObstacleConfig, x: f32, y: f32) -> f32 {
    match *shape {
        ObstacleConfig::Box { position_m: [cx, cy], size_m: [dx, dy, dz], yaw_rad } => {
            let (s, c) = yaw_rad.sin_cos();
            let (px, py) = (x - cx, y - cy);
            let (lx, ly) = (c * px + s * py, -s * px + c * py);
            if lx.abs() <= dx * 0.5 && ly.abs() <= dy * 0.5 { dz } else { 0.0 }
        }
        ObstacleConfig::Cylinder { position_m: [cx, cy], radius_m, height_m } => {
            if (x - cx).hypot(y - cy) <= radius_m {
                height_m
            } else {
                0.0
            }
        }
        ObstacleConfig::Tire { position_m: [cx, cy], outer_radius_m, width_m, height_m } => {
            let r = (x - cx).hypot(y - cy);
            if r <= outer_radius_m && r >= outer_radius_m - width_m { height_m } else { 0.0 }
        }
    }
}

/// The heightmap on `grid` around `world_from_base`, in the layout of the simulator's.
pub fn heightmap(obstacles: &[ObstacleMsg], grid: &GridConfig, world_from_base: &Pose) -> HeightMap {
    let heights_m = grid_points(grid, world_from_base).map(|p: Vec3| height_at(obstacles, p.x, p.y)).collect();
    let b = world_from_base.translation;
    HeightMap { nx: grid.nx, ny: grid.ny, heights_m, ground_under_base_m: height_at(obstacles, b.x, b.y) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Quat;

    fn obstacle(shape: ObstacleConfig) -> ObstacleMsg {
        ObstacleMsg { id: 0, distractor: false, shape }
    }

    #[test]
    fn hand_computed_heights() {
        let obs = vec![
            obstacle(ObstacleConfig::Box { position_m: [1.0, 0.0], size_m: [0.3, 2.0, 0.15], yaw_rad: 0.0 }),
            obstacle(ObstacleConfig::Tire { position_m: [3.0, 0.0], outer_radius_m: 0.3, width_m: 0.1, height_m: 0.2 }),
            obstacle(ObstacleConfig::Box {
                position_m: [0.0, 3.0],
                size_m: [1.0, 0.2, 0.04],
                yaw_rad: std::f32::consts::FRAC_PI_2,
            }),
        ];
        assert_eq!(height_at(&obs, 1.1, 0.9), 0.15);
        assert_eq!(height_at(&obs, 1.2, 0.0), 0.0);
        assert_eq!(height_at(&obs, 3.0, 0.0), 0.0); // inside the ring
        assert_eq!(height_at(&obs, 3.25, 0.0), 0.2); // on the tread
        assert_eq!(height_at(&obs, 0.0, 3.45), 0.04); // the turned box runs along y
        assert_eq!(height_at(&obs, 0.3, 3.0), 0.0);
        // Grid: robot at the origin facing +x; the default 12 x 11 scan sees the box in rows 9 and 10.
        let grid = GridConfig::default();
        let hm = heightmap(&obs, &grid, &Pose::from_parts(Vec3::new(0.0, 0.0, 0.3), Quat::IDENTITY));
        let map = hm.obstacle_map(0.05);
        for ix in 0..12 {
            let want = u8::from(ix == 9 || ix == 10);
            assert!((0..11).all(|iy| map[ix * 11 + iy] == want), "row {ix}");
        }
        // The low turned box is under the threshold.
        let hm = heightmap(&obs, &grid, &Pose::from_parts(Vec3::new(0.0, 2.5, 0.3), Quat::IDENTITY));
        assert!(hm.heights_m.contains(&0.04) && hm.obstacle_map(0.05).iter().all(|c| *c == 0));
    }
}
