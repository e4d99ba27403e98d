//! Terrain: the ground, obstacles (boxes, cylinders, tires) and an optional heightfield, as fixed colliders.

use crate::config::{ObstacleConfig, SceneConfig};
use crate::geom::{Pose, Quat, Vec3};
use crate::rng::Rng;
use rapier3d::parry::utils::Array2;
use rapier3d::prelude::*;
use std::f32::consts::FRAC_PI_2;

/// Collision group of terrain colliders; robots are [`ROBOT_GROUP`].
pub const TERRAIN_GROUP: Group = Group::GROUP_2;
/// Collision group of robot colliders.
pub const ROBOT_GROUP: Group = Group::GROUP_1;

/// Segments of the ring of boxes that models a tire.
const TIRE_SEGMENTS: usize = 12;

/// The terrain's colliders, to tell obstacles from the ground in contacts.
#[derive(Debug, Clone, Default)]
pub struct Terrain {
    pub ground: Option<ColliderHandle>,
    /// Every collider of obstacle `i` (a tire has several).
    pub obstacles: Vec<Vec<ColliderHandle>>,
    pub heightfield: Option<ColliderHandle>,
}

impl Terrain {
    /// Index of the obstacle a collider belongs to, if any.
    pub fn obstacle_of(&self, c: ColliderHandle) -> Option<usize> {
        self.obstacles.iter().position(|cs| cs.contains(&c))
    }
}

fn terrain_collider(shape: ColliderBuilder, pose: Pose, friction: f32) -> ColliderBuilder {
    shape.position(pose).friction(friction).collision_groups(InteractionGroups::new(
        TERRAIN_GROUP,
        ROBOT_GROUP,
        InteractionTestMode::And,
    ))
}

/// Adds the scene's terrain to `world` as colliders on one fixed body.
pub fn build(world: &mut PhysicsWorld, scene: &SceneConfig) -> Terrain {
    let body = world.insert_body(RigidBodyBuilder::fixed());
    let mu = scene.ground.friction;
    let mut terrain = Terrain::default();
    let half = scene.ground.size_m * 0.5;
    let ground = terrain_collider(
        ColliderBuilder::cuboid(half, half, 0.5),
        Pose::from_translation(Vec3::new(0.0, 0.0, -0.5)),
        mu,
    );
    terrain.ground = Some(world.insert_collider(ground, Some(body)));

    for o in &scene.obstacles {
        let handles = match *o {
            ObstacleConfig::Box { position_m: [x, y], size_m: [dx, dy, dz], yaw_rad } => {
                let pose = Pose::from_parts(Vec3::new(x, y, dz * 0.5), Quat::from_rotation_z(yaw_rad));
                vec![world.insert_collider(
                    terrain_collider(ColliderBuilder::cuboid(dx * 0.5, dy * 0.5, dz * 0.5), pose, mu),
                    Some(body),
                )]
            }
            ObstacleConfig::Cylinder { position_m: [x, y], radius_m, height_m } => {
                // rapier cylinders stand along their local y: turn them upright.
                let pose = Pose::from_parts(Vec3::new(x, y, height_m * 0.5), Quat::from_rotation_x(FRAC_PI_2));
                vec![world.insert_collider(
                    terrain_collider(ColliderBuilder::cylinder(height_m * 0.5, radius_m), pose, mu),
                    Some(body),
                )]
            }
            ObstacleConfig::Tire { position_m: [x, y], outer_radius_m, width_m, height_m } => {
                let ring_r = outer_radius_m - width_m * 0.5;
                // Segments slightly longer than their share of the ring so the ring is closed.
                let seg_half_len = std::f32::consts::PI * ring_r / TIRE_SEGMENTS as f32 * 1.08;
                (0..TIRE_SEGMENTS)
                    .map(|k| {
                        let a = k as f32 / TIRE_SEGMENTS as f32 * std::f32::consts::TAU;
                        let c = Vec3::new(x + ring_r * a.cos(), y + ring_r * a.sin(), height_m * 0.5);
                        // Segment long axis (local y) tangent to the ring.
                        let pose = Pose::from_parts(c, Quat::from_rotation_z(a));
                        let shape = ColliderBuilder::cuboid(width_m * 0.5, seg_half_len, height_m * 0.5);
                        world.insert_collider(terrain_collider(shape, pose, mu), Some(body))
                    })
                    .collect()
            }
        };
        terrain.obstacles.push(handles);
    }

    if let Some(h) = &scene.heightfield {
        let mut rng = Rng::seed(h.seed);
        let n = h.samples;
        let heights: Vec<f32> = (0..n * n).map(|_| rng.uniform(0.0, h.amplitude_m)).collect();
        // parry heightfields span x and z with heights along y; turn y to our z.
        let shape = ColliderBuilder::heightfield(Array2::new(n, n, heights), Vec3::new(h.size_m, 1.0, h.size_m));
        let pose = Pose::from_parts(Vec3::new(h.center_m[0], h.center_m[1], 0.0), Quat::from_rotation_x(FRAC_PI_2));
        terrain.heightfield = Some(world.insert_collider(terrain_collider(shape, pose, mu), Some(body)));
    }
    terrain
}
