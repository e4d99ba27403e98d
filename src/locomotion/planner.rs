//! The velocity planner (paper IV-A): from a navigation goal g and the robot's pose (p, R),
//!
//! v_com = clip(K |g_xy - p_xy|, 0, v_max),  phi_com = yaw(R^T (g - p)),
//! yaw rate = clip(K_yaw phi_com, -w_max, w_max),  stand = v_com < v_stand (then both commands are 0).
//!
//! yaw(R^T (g - p)) is the bearing of the goal in the robot's frame: atan2 of its y and x there.

use crate::config::PlannerConfig;
use crate::geom::{Pose, Vec3};

/// What the velocity tracker is asked to do.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    /// Forward speed along the base's heading, m/s.
    pub forward_mps: f32,
    /// Yaw rate about world z, rad/s (positive turns left).
    pub yaw_rate_radps: f32,
    /// Stand still.
    pub stand: bool,
}

/// The velocity command that drives a robot at `world_from_base` toward `goal_in_world`.
pub fn plan(cfg: &PlannerConfig, world_from_base: &Pose, goal_in_world: Vec3) -> VelocityCommand {
    let to_goal = goal_in_world - world_from_base.translation;
    let dist_xy = to_goal.truncate().length();
    let v = (cfg.speed_gain_per_s * dist_xy).clamp(0.0, cfg.max_speed_mps);
    let in_base = world_from_base.rotation.inverse() * to_goal;
    let bearing = if dist_xy > 1e-6 { in_base.y.atan2(in_base.x) } else { 0.0 };
    let w = (cfg.yaw_gain_per_s * bearing).clamp(-cfg.max_yaw_rate_radps, cfg.max_yaw_rate_radps);
    if v < cfg.stand_below_mps {
        return VelocityCommand { forward_mps: 0.0, yaw_rate_radps: 0.0, stand: true };
    }
    VelocityCommand { forward_mps: v, yaw_rate_radps: w, stand: false }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Quat;
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_3, PI};

    fn cfg() -> PlannerConfig {
        PlannerConfig::default()
    }

    fn at(x: f32, y: f32, yaw: f32) -> Pose {
        Pose::from_parts(Vec3::new(x, y, 0.3), Quat::from_rotation_z(yaw))
    }

    #[test]
    fn goal_straight_ahead() {
        // 0.6 m ahead: v = 1.0 * 0.6, no turn.
        let c = plan(&cfg(), &at(1.0, 2.0, 0.0), Vec3::new(1.6, 2.0, 0.0));
        assert!((c.forward_mps - 0.6).abs() < 1e-6 && c.yaw_rate_radps.abs() < 1e-6 && !c.stand);
    }

    #[test]
    fn far_goal_is_clipped_to_the_limits() {
        // 5 m to the robot's left: v clipped to 1, bearing pi/2 -> 1.5 * pi/2 clipped to pi/3.
        let c = plan(&cfg(), &at(0.0, 0.0, 0.0), Vec3::new(0.0, 5.0, 0.0));
        assert_eq!(c.forward_mps, 1.0);
        assert!((c.yaw_rate_radps - FRAC_PI_3).abs() < 1e-6);
        // Behind and to the right of a robot facing +y: bearing -3pi/4 -> clipped to -pi/3.
        let c = plan(&cfg(), &at(0.0, 0.0, FRAC_PI_2), Vec3::new(1.0, -1.0, 0.0));
        assert!((c.yaw_rate_radps + FRAC_PI_3).abs() < 1e-6);
    }

    #[test]
    fn small_bearing_is_proportional_and_height_is_ignored() {
        // Goal at bearing 0.2 rad, 0.5 m away, 0.3 m below the base: v uses xy only.
        let (d, b) = (0.5f32, 0.2f32);
        let c = plan(&cfg(), &at(0.0, 0.0, 0.0), Vec3::new(d * b.cos(), d * b.sin(), 0.0));
        assert!((c.forward_mps - 0.5).abs() < 1e-5);
        // The bearing is taken in the (level) base frame: the height difference tilts it slightly, so
        // compare with the exact yaw of R^T (g - p).
        assert!((c.yaw_rate_radps - 1.5 * b).abs() < 1e-4, "{}", c.yaw_rate_radps);
    }

    #[test]
    fn near_goal_stands() {
        let c = plan(&cfg(), &at(3.0, 3.0, PI), Vec3::new(3.05, 3.0, 0.0));
        assert_eq!(c, VelocityCommand { forward_mps: 0.0, yaw_rate_radps: 0.0, stand: true });
    }
}
