//! Domain randomisation: draw a robot's physical parameters and its pushes from the config's ranges.

use super::robot::PhysicalParams;
use crate::config::RandomizationConfig;
use crate::geom::Vec3;
use crate::rng::Rng;

/// Draws physical parameters around `nominal` (friction is replaced, the others offset or scaled).
pub fn sample_params(cfg: &RandomizationConfig, nominal: &PhysicalParams, rng: &mut Rng) -> PhysicalParams {
    PhysicalParams {
        added_mass_kg: nominal.added_mass_kg + rng.in_range(cfg.added_mass_kg),
        com_offset_m: nominal.com_offset_m
            + Vec3::new(rng.in_range(cfg.com_offset_m), rng.in_range(cfg.com_offset_m), rng.in_range(cfg.com_offset_m)),
        inertia_scale: nominal.inertia_scale * rng.in_range(cfg.inertia_scale),
        friction: rng.in_range(cfg.friction),
        motor_strength: nominal.motor_strength * rng.in_range(cfg.motor_strength),
    }
}

/// Random pushes at exponentially distributed intervals (mean `push_interval_s`), each a horizontal
/// base-velocity change of uniform direction and magnitude up to `push_max_mps`.
#[derive(Debug, Clone)]
pub struct PushSchedule {
    max_mps: f32,
    mean_interval_s: f32,
    next_s: f64,
}

impl PushSchedule {
    pub fn new(cfg: &RandomizationConfig, now_s: f64, rng: &mut Rng) -> Self {
        let mut s = Self { max_mps: cfg.push_max_mps, mean_interval_s: cfg.push_interval_s, next_s: now_s };
        s.next_s = now_s + s.interval(rng);
        s
    }

    fn interval(&self, rng: &mut Rng) -> f64 {
        f64::from(rng.exponential(self.mean_interval_s.max(1e-3)))
    }

    /// The push due at time `now_s`, if one is.
    pub fn poll(&mut self, now_s: f64, rng: &mut Rng) -> Option<Vec3> {
        if self.max_mps <= 0.0 || now_s < self.next_s {
            return None;
        }
        self.next_s = now_s + self.interval(rng);
        let dir = rng.uniform(0.0, std::f32::consts::TAU);
        let mag = rng.uniform(0.0, self.max_mps);
        Some(Vec3::new(dir.cos(), dir.sin(), 0.0) * mag)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_stay_in_range_and_pushes_arrive_at_the_mean_rate() {
        let cfg = RandomizationConfig::default();
        let nominal = PhysicalParams {
            added_mass_kg: 0.0,
            com_offset_m: Vec3::ZERO,
            inertia_scale: 1.0,
            friction: 1.0,
            motor_strength: 1.0,
        };
        let mut rng = Rng::seed(1);
        for _ in 0..100 {
            let p = sample_params(&cfg, &nominal, &mut rng);
            assert!((0.0..=3.0).contains(&p.added_mass_kg) && (0.6..=2.0).contains(&p.friction));
            assert!((0.8..=1.2).contains(&p.motor_strength) && p.com_offset_m.abs().max_element() <= 0.02);
        }
        let mut s = PushSchedule::new(&cfg, 0.0, &mut rng);
        let mut n = 0;
        for k in 0..60_000 {
            if let Some(v) = s.poll(k as f64 * 0.005, &mut rng) {
                assert!(v.length() <= 0.5 && v.z == 0.0);
                n += 1;
            }
        }
        // 300 s at one push per 3 s on average.
        assert!((70..=130).contains(&n), "{n} pushes");
    }
}
