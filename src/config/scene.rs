//! The scene config: ground, obstacles (boxes, cylinders, tires) and an optional heightfield.

use super::ConfigFile;
use serde::{Deserialize, Serialize};

/// A static scene for the simulator. Positions are in the world frame, z up, in m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneConfig {
    /// A name for messages and logs. Default `flat`.
    pub name: String,
    /// The ground plane.
    pub ground: GroundConfig,
    /// Obstacles standing on the ground. Default none.
    pub obstacles: Vec<ObstacleConfig>,
    /// Optional rough-terrain patch. Default none.
    pub heightfield: Option<HeightfieldConfig>,
}

/// The flat ground at z = 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundConfig {
    /// Friction coefficient. Default 1.0.
    pub friction: f32,
    /// Side of the square ground in m. Default 200.
    pub size_m: f32,
}

/// One obstacle. `kind` selects the shape; every shape rests on the ground at `position_m` (x, y).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ObstacleConfig {
    /// A box: `size_m` = [depth along its x, width along its y, height] in m, turned by `yaw_rad`.
    Box {
        position_m: [f32; 2],
        size_m: [f32; 3],
        #[serde(default)]
        yaw_rad: f32,
    },
    /// An upright cylinder.
    Cylinder { position_m: [f32; 2], radius_m: f32, height_m: f32 },
    /// A tire lying flat: a ring of `outer_radius_m`, its tread `width_m` wide and `height_m` high.
    Tire { position_m: [f32; 2], outer_radius_m: f32, width_m: f32, height_m: f32 },
}

impl ObstacleConfig {
    /// Where it rests on the ground (x, y), m.
    pub fn position(&self) -> [f32; 2] {
        match self {
            ObstacleConfig::Box { position_m, .. }
            | ObstacleConfig::Cylinder { position_m, .. }
            | ObstacleConfig::Tire { position_m, .. } => *position_m,
        }
    }
}

/// A heightfield patch centred at `center_m`, heights drawn from a seeded generator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeightfieldConfig {
    /// Centre of the patch (x, y) in m. Default [0, 0].
    pub center_m: [f32; 2],
    /// Side of the square patch in m. Default 8.
    pub size_m: f32,
    /// Samples per side. Default 81 (0.1 m spacing over 8 m).
    pub samples: usize,
    /// Heights are uniform in [0, amplitude] in m. Default 0.03.
    pub amplitude_m: f32,
    /// Seed of the heights. Default 0.
    pub seed: u64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self { name: "flat".into(), ground: GroundConfig::default(), obstacles: Vec::new(), heightfield: None }
    }
}

impl Default for GroundConfig {
    fn default() -> Self {
        Self { friction: 1.0, size_m: 200.0 }
    }
}

impl Default for HeightfieldConfig {
    fn default() -> Self {
        Self { center_m: [0.0, 0.0], size_m: 8.0, samples: 81, amplitude_m: 0.03, seed: 0 }
    }
}

impl ConfigFile for SceneConfig {
    const NAME: &'static str = "scene";
    const DEFAULT_PATH: &'static str = "configs/scenes/flat.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/scenes/flat.toml");

    fn validate(&self) -> Result<(), (String, String)> {
        for (i, o) in self.obstacles.iter().enumerate() {
            let positive = match o {
                ObstacleConfig::Box { size_m, .. } => size_m.iter().all(|s| *s > 0.0),
                ObstacleConfig::Cylinder { radius_m, height_m, .. } => *radius_m > 0.0 && *height_m > 0.0,
                ObstacleConfig::Tire { outer_radius_m, width_m, height_m, .. } => {
                    *outer_radius_m > 0.0 && *width_m > 0.0 && *height_m > 0.0 && width_m < outer_radius_m
                }
            };
            if !positive {
                return Err((format!("obstacles[{i}]"), "dimensions must be positive (tire: width < radius)".into()));
            }
        }
        if let Some(h) = &self.heightfield
            && (h.samples < 2 || !(h.size_m > 0.0))
        {
            return Err(("heightfield".into(), "expected samples >= 2 and a positive size_m".into()));
        }
        Ok(())
    }
}
