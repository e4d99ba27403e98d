//! The simulator config: time step, solver, joint formulation, sensing grids, randomisation, test pattern.

use super::ConfigFile;
use serde::{Deserialize, Serialize};

/// Which of rapier's joint formulations carries the robot's joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum JointModel {
    /// Impulse (maximal-coordinate) joints: every link a free body held by constraints. Fastest.
    Impulse,
    /// Reduced-coordinate multibody: exact joints, about 7x slower here (see assets/benchmarks/README.md).
    Multibody,
}

/// Physics world settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Physics time step in s. Default 0.005 (200 Hz).
    pub dt_s: f32,
    /// Gravity magnitude in m/s^2, along -z. Default 9.81.
    pub gravity_mps2: f32,
    /// Joint formulation. Default `impulse` (chosen by `lure bench sim`, see assets/benchmarks/README.md).
    pub joint_model: JointModel,
    /// Solver iterations (substeps) per step (rapier `num_solver_iterations`). Default 1.
    pub solver_iterations: usize,
    /// Internal PGS iterations per solver iteration. Default 4.
    pub internal_pgs_iterations: usize,
    /// Stabilisation (unbiased) iterations per solver iteration. Default 0.
    pub stabilization_iterations: usize,
    /// Warm-start joint impulses from the previous step (rapier `warmstart_joints`): joint chains converge
    /// in fewer iterations. Default true.
    pub warmstart_joints: bool,
    /// Continuous collision detection against fast motion. Default false: at dt 0.005 s and a robot's
    /// speeds nothing tunnels through 0.1 m obstacles.
    pub ccd: bool,
    /// Let bodies at rest fall asleep. Default false: a sleeping robot looks fast and senses nothing.
    pub allow_sleeping: bool,
    /// Robot-centric heightmap scanned by ray casts (the velocity tracker's input).
    pub heightmap: GridConfig,
    /// Robot-centric grid of the binary obstacle map (the navigation module's input).
    pub obstacle_map: GridConfig,
    /// A cell is an obstacle when its terrain rises more than this above the ground under the base, in m.
    /// Default 0.05 (paper appendix).
    pub obstacle_threshold_m: f32,
    /// Domain randomisation ranges.
    pub randomization: RandomizationConfig,
    /// The scripted joint-target pattern of `lure sim` and `lure bench sim`.
    pub pattern: PatternConfig,
}

/// A regular grid in the gravity-aligned robot frame (yaw only), x forward, y left.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridConfig {
    /// Nearest and farthest sample along x in m. Default [-0.45, 1.2].
    pub x_range_m: [f32; 2],
    /// Rightmost and leftmost sample along y in m. Default [-0.75, 0.75].
    pub y_range_m: [f32; 2],
    /// Samples along x. Default 12.
    pub nx: usize,
    /// Samples along y. Default 11.
    pub ny: usize,
    /// Rays start this far above the base in m and look straight down. Default 1.0.
    pub ray_start_above_base_m: f32,
    /// Length of each ray in m; a ray that hits nothing reports the base height minus this. Default 3.0.
    pub ray_length_m: f32,
}

/// Ranges the randomisation hooks draw from, uniformly, with the robot's seeded generator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizationConfig {
    /// Mass added to the trunk in kg. Default [0, 3] (Extreme Parkour).
    pub added_mass_kg: [f32; 2],
    /// Offset of the trunk's centre of mass along each axis in m. Default [-0.02, 0.02].
    pub com_offset_m: [f32; 2],
    /// Factor on every link's inertia tensor. Default [0.9, 1.1].
    pub inertia_scale: [f32; 2],
    /// Friction coefficient of the robot's colliders. Default [0.6, 2.0].
    pub friction: [f32; 2],
    /// Factor on the PD torques and their limits. Default [0.8, 1.2].
    pub motor_strength: [f32; 2],
    /// Largest push, as a horizontal base-velocity change in m/s. Default 0.5 (paper appendix).
    pub push_max_mps: f32,
    /// Mean time between pushes in s. Default 3 (paper appendix).
    pub push_interval_s: f32,
}

/// Stand, then a trot-like oscillation: diagonal legs in phase, the two pairs in anti-phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PatternConfig {
    /// Time holding the standing pose before the trot starts, in s. Default 1.0.
    pub stand_s: f32,
    /// Trot frequency in Hz. Default 2.0.
    pub freq_hz: f32,
    /// Thigh swing amplitude in rad. Default 0.25.
    pub thigh_amp_rad: f32,
    /// Extra calf flexion at the top of the swing in rad. Default 0.4.
    pub calf_amp_rad: f32,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt_s: 0.005,
            gravity_mps2: 9.81,
            joint_model: JointModel::Impulse,
            solver_iterations: 1,
            internal_pgs_iterations: 4,
            stabilization_iterations: 0,
            warmstart_joints: true,
            ccd: false,
            allow_sleeping: false,
            heightmap: GridConfig::default(),
            obstacle_map: GridConfig {
                x_range_m: [-1.0, 3.0],
                y_range_m: [-2.0, 2.0],
                nx: 21,
                ny: 21,
                ..GridConfig::default()
            },
            obstacle_threshold_m: 0.05,
            randomization: RandomizationConfig::default(),
            pattern: PatternConfig::default(),
        }
    }
}

impl Default for GridConfig {
    fn default() -> Self {
        Self {
            x_range_m: [-0.45, 1.2],
            y_range_m: [-0.75, 0.75],
            nx: 12,
            ny: 11,
            ray_start_above_base_m: 1.0,
            ray_length_m: 3.0,
        }
    }
}

impl Default for RandomizationConfig {
    fn default() -> Self {
        Self {
            added_mass_kg: [0.0, 3.0],
            com_offset_m: [-0.02, 0.02],
            inertia_scale: [0.9, 1.1],
            friction: [0.6, 2.0],
            motor_strength: [0.8, 1.2],
            push_max_mps: 0.5,
            push_interval_s: 3.0,
        }
    }
}

impl Default for PatternConfig {
    fn default() -> Self {
        Self { stand_s: 1.0, freq_hz: 2.0, thigh_amp_rad: 0.25, calf_amp_rad: 0.4 }
    }
}

impl ConfigFile for SimConfig {
    const NAME: &'static str = "sim";
    const DEFAULT_PATH: &'static str = "configs/sim.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/sim.toml");

    fn validate(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, m: &str| Err((k.to_string(), m.to_string()));
        if !(self.dt_s > 0.0 && self.dt_s <= 0.05) {
            return bad("dt_s", "expected a time step in (0, 0.05] s");
        }
        if self.solver_iterations == 0 {
            return bad("solver_iterations", "expected at least 1");
        }
        for (key, g) in [("heightmap", &self.heightmap), ("obstacle_map", &self.obstacle_map)] {
            if g.nx == 0 || g.ny == 0 {
                return Err((format!("{key}.nx"), "grid needs at least one sample per axis".into()));
            }
            if !(g.ray_length_m > 0.0) {
                return Err((format!("{key}.ray_length_m"), "expected a positive length in m".into()));
            }
        }
        let r = &self.randomization;
        for (key, [lo, hi], min, max) in [
            ("added_mass_kg", r.added_mass_kg, -100.0, 100.0),
            ("com_offset_m", r.com_offset_m, -1.0, 1.0),
            ("inertia_scale", r.inertia_scale, 0.01, 100.0),
            ("friction", r.friction, 0.0, 100.0),
            ("motor_strength", r.motor_strength, 0.0, 100.0),
        ] {
            let key = format!("randomization.{key}");
            super::in_range(&key, f64::from(lo), min, max, "a value")?;
            super::in_range(&key, f64::from(hi), min, max, "a value")?;
            if !(lo <= hi) {
                return Err((key, format!("expected [low, high], got [{lo}, {hi}]")));
            }
        }
        super::in_range("randomization.push_max_mps", f64::from(r.push_max_mps), 0.0, 100.0, "a speed in m/s")?;
        super::in_range("randomization.push_interval_s", f64::from(r.push_interval_s), 1e-3, 1e6, "seconds")?;
        super::in_range("gravity_mps2", f64::from(self.gravity_mps2), 0.0, 100.0, "an acceleration in m/s^2")?;
        super::in_range("obstacle_threshold_m", f64::from(self.obstacle_threshold_m), 0.0, 10.0, "a height in m")?;
        super::in_range("pattern.stand_s", f64::from(self.pattern.stand_s), 0.0, 1e6, "seconds")?;
        super::in_range("pattern.freq_hz", f64::from(self.pattern.freq_hz), 0.0, 100.0, "Hz")?;
        Ok(())
    }
}
