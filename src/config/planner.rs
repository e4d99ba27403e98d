//! The velocity planner's config (paper IV-A, IV-F).

use super::ConfigFile;
use serde::{Deserialize, Serialize};

/// Turns a navigation goal into a velocity command: v = K |g_xy - p_xy|, yaw rate from the goal's bearing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// K: forward speed per metre of distance to the goal, 1/s. Default 1.0.
    pub speed_gain_per_s: f32,
    /// Forward speed limit, m/s. Default 1.0 (paper: v_com in [0, 1]).
    pub max_speed_mps: f32,
    /// Yaw rate per radian of bearing to the goal, 1/s. Default 1.5.
    pub yaw_gain_per_s: f32,
    /// Yaw-rate limit, rad/s. Default pi/3 (paper: w_com in [-pi/3, pi/3]).
    pub max_yaw_rate_radps: f32,
    /// The stand flag is set, and both commands zeroed, when v_com falls below this, m/s. Default 0.1.
    pub stand_below_mps: f32,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            speed_gain_per_s: 1.0,
            max_speed_mps: 1.0,
            yaw_gain_per_s: 1.5,
            max_yaw_rate_radps: std::f32::consts::FRAC_PI_3,
            stand_below_mps: 0.1,
        }
    }
}

impl ConfigFile for PlannerConfig {
    const NAME: &'static str = "planner";
    const DEFAULT_PATH: &'static str = "configs/planner.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/planner.toml");

    fn validate(&self) -> Result<(), (String, String)> {
        for (k, v) in [
            ("speed_gain_per_s", self.speed_gain_per_s),
            ("max_speed_mps", self.max_speed_mps),
            ("yaw_gain_per_s", self.yaw_gain_per_s),
            ("max_yaw_rate_radps", self.max_yaw_rate_radps),
            ("stand_below_mps", self.stand_below_mps),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err((k.to_string(), format!("expected a non-negative number, got {v}")));
            }
        }
        Ok(())
    }
}
