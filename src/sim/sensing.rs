//! Exteroception and contacts: the robot-centric heightmap (ray casts on a grid in the gravity-aligned
//! robot frame), the binary obstacle map thresholded from it, and which feet touch the terrain.

use crate::config::GridConfig;
use crate::geom::{Pose, Quat, Vec3, yaw};
use rapier3d::prelude::*;

/// Terrain heights on a grid, row-major with x (forward) as the slow index: `heights[ix * ny + iy]`.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightMap {
    pub nx: usize,
    pub ny: usize,
    /// Terrain height in the world frame at each sample, m.
    pub heights_m: Vec<f32>,
    /// Height of the ground under the base (a ray at the base's xy), m.
    pub ground_under_base_m: f32,
}

impl HeightMap {
    pub fn at(&self, ix: usize, iy: usize) -> f32 {
        self.heights_m[ix * self.ny + iy]
    }

    /// The binary obstacle map: 1 where the terrain rises more than `threshold_m` above the ground under
    /// the base, else 0. Same layout as the heights.
    pub fn obstacle_map(&self, threshold_m: f32) -> Vec<u8> {
        self.heights_m.iter().map(|h| u8::from(h - self.ground_under_base_m > threshold_m)).collect()
    }
}

/// Where sample `i` of `n` lies on a grid axis spanning `range` (m; one sample: the middle).
pub fn axis_sample([a, b]: [f32; 2], n: usize, i: usize) -> f32 {
    if n <= 1 { 0.5 * (a + b) } else { a + (b - a) * i as f32 / (n - 1) as f32 }
}

/// The distance between neighbouring samples of `n` on a grid axis spanning `range`, m (one sample: the span).
pub fn axis_spacing([a, b]: [f32; 2], n: usize) -> f32 {
    (b - a).abs() / (n.max(2) - 1) as f32
}

/// Sample points of `grid` in the gravity-aligned frame of `world_from_base` (x slow, y fast), world frame.
pub fn grid_points<'a>(grid: &'a GridConfig, world_from_base: &Pose) -> impl Iterator<Item = Vec3> + 'a {
    let heading = Quat::from_rotation_z(yaw(world_from_base.rotation));
    let origin = world_from_base.translation;
    (0..grid.nx).flat_map(move |ix| {
        (0..grid.ny).map(move |iy| {
            let local =
                Vec3::new(axis_sample(grid.x_range_m, grid.nx, ix), axis_sample(grid.y_range_m, grid.ny, iy), 0.0);
            let p = origin + heading * local;
            Vec3::new(p.x, p.y, 0.0)
        })
    })
}

/// Casts rays straight down onto the terrain (fixed colliders only) on `grid` around `world_from_base`.
///
/// The rays are cast at each fixed collider directly (the terrain is a handful of them), not through the
/// broad phase's tree, which holds every robot's links too: with many robots in a world most of a ray's walk
/// down that tree was through robots the filter then refuses. The hits are the same: the nearest of the
/// fixed colliders' own ray casts.
pub fn heightmap(world: &PhysicsWorld, grid: &GridConfig, world_from_base: &Pose) -> HeightMap {
    let filter = QueryFilter::only_fixed();
    let fixed: Vec<(&Collider, Aabb)> = world
        .colliders
        .iter()
        .filter(|(h, c)| filter.test(&world.bodies, *h, c))
        .map(|(_, c)| (c, c.compute_aabb()))
        .collect();
    let start_z = world_from_base.translation.z + grid.ray_start_above_base_m;
    let floor = world_from_base.translation.z - grid.ray_length_m;
    let cast = |p: Vec3| {
        let ray = Ray::new(Vec3::new(p.x, p.y, start_z), Vec3::NEG_Z);
        let max_toi = start_z - floor;
        let inside = |b: &Aabb| p.x >= b.mins.x && p.x <= b.maxs.x && p.y >= b.mins.y && p.y <= b.maxs.y;
        let nearest = fixed
            .iter()
            .filter(|(_, b)| inside(b))
            .filter_map(|(c, _)| c.shape().cast_ray(c.position(), &ray, max_toi, true))
            .fold(None, |best: Option<f32>, toi| Some(best.map_or(toi, |b| b.min(toi))));
        match nearest {
            Some(toi) => start_z - toi,
            None => floor,
        }
    };
    let heights_m: Vec<f32> = grid_points(grid, world_from_base).map(cast).collect();
    let b = world_from_base.translation;
    HeightMap { nx: grid.nx, ny: grid.ny, heights_m, ground_under_base_m: cast(Vec3::new(b.x, b.y, 0.0)) }
}

/// Whether `collider` is touching any other collider (an active contact).
pub fn in_contact(world: &PhysicsWorld, collider: ColliderHandle) -> bool {
    world.narrow_phase.contact_pairs_with(collider).any(|p| p.has_any_active_contact())
}

/// The magnitude of the contact force on `collider` during the last step, N.
pub fn contact_force_n(world: &PhysicsWorld, collider: ColliderHandle, dt_s: f32) -> f32 {
    world
        .narrow_phase
        .contact_pairs_with(collider)
        .filter(|p| p.has_any_active_contact())
        .map(|p| p.total_impulse_magnitude())
        .sum::<f32>()
        / dt_s
}
