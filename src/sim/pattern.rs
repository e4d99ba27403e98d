//! The scripted joint-target pattern of `lure sim` and `lure bench sim`: stand, then trot in place.
//!
//! Diagonal legs (FL+RR, FR+RL) swing together, the two pairs half a period apart. Each leg's thigh
//! swings by `thigh_amp_rad` sin(phase) and its calf flexes by up to `calf_amp_rad` during the half period
//! the foot is in the air, so the feet lift and the robot treads and drifts. The MuMoCo peer
//! (`tests/peers/mujoco_sim.py`) computes the same targets.

use super::robot::NUM_JOINTS;
use crate::config::PatternConfig;

/// Phase offsets of the legs FL, FR, RL, RR, in periods.
const LEG_PHASE: [f32; 4] = [0.0, 0.5, 0.5, 0.0];

/// Joint targets (rad, config order) at time `t_s` around the standing pose `default_q`.
pub fn targets(cfg: &PatternConfig, default_q: &[f32; NUM_JOINTS], t_s: f32) -> [f32; NUM_JOINTS] {
    let mut q = *default_q;
    if t_s < cfg.stand_s {
        return q;
    }
    // Ramp the amplitude in over one period so the trot starts smoothly.
    let t = t_s - cfg.stand_s;
    let ramp = (t * cfg.freq_hz).min(1.0);
    for (leg, phase) in LEG_PHASE.iter().enumerate() {
        let a = std::f32::consts::TAU * (cfg.freq_hz * t + phase);
        q[leg * 3 + 1] += ramp * cfg.thigh_amp_rad * a.sin();
        q[leg * 3 + 2] -= ramp * cfg.calf_amp_rad * a.cos().max(0.0);
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stands_then_moves_diagonal_pairs_together() {
        let cfg = PatternConfig::default();
        let d = [0.0, 0.9, -1.8].repeat(4);
        let d: [f32; 12] = d.try_into().unwrap();
        assert_eq!(targets(&cfg, &d, 0.5), d);
        let q = targets(&cfg, &d, cfg.stand_s + 1.3);
        assert_eq!(q[1], q[10]); // FL thigh = RR thigh
        assert_eq!(q[4], q[7]); // FR thigh = RL thigh
        assert_ne!(q[1], q[4]);
    }
}
