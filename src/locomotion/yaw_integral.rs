//! Integral action on the yaw-rate command: the command a tracker is given is the one asked for plus the
//! integral of its error against the measured (gyro) yaw rate, times a gain, within a limit. A tracker
//! biased on some turns (the shipped learned one turns right too slowly at speed) then turns as asked.

use super::planner::VelocityCommand;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YawRateIntegral {
    /// Integral gain, 1/s (0: off).
    pub gain_per_s: f32,
    /// The integral term's limit, rad/s.
    pub limit_radps: f32,
    /// Control period, s.
    pub dt_s: f32,
    value_radps: f32,
}

impl YawRateIntegral {
    pub fn new(gain_per_s: f32, limit_radps: f32, dt_s: f32) -> Self {
        Self { gain_per_s, limit_radps, dt_s, value_radps: 0.0 }
    }

    /// The integral term now, rad/s.
    pub fn value(&self) -> f32 {
        self.value_radps
    }

    pub fn reset(&mut self) {
        self.value_radps = 0.0;
    }

    /// The command to hand the tracker for `cmd`, the robot turning at `measured_radps`. Standing (or
    /// the gain off, or a non-finite reading) clears the integral and passes the command through.
    pub fn command(&mut self, cmd: VelocityCommand, measured_radps: f32) -> VelocityCommand {
        let next = self.value_radps + self.gain_per_s * (cmd.yaw_rate_radps - measured_radps) * self.dt_s;
        if cmd.stand || self.gain_per_s == 0.0 || !next.is_finite() {
            self.reset();
            return cmd;
        }
        self.value_radps = next.clamp(-self.limit_radps, self.limit_radps);
        VelocityCommand { yaw_rate_radps: cmd.yaw_rate_radps + self.value_radps, ..cmd }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TURN: VelocityCommand = VelocityCommand { forward_mps: 1.0, yaw_rate_radps: -1.0, stand: false };

    #[test]
    fn integrates_the_error_within_its_limit() {
        let mut i = YawRateIntegral::new(1.0, 0.6, 0.02);
        // Turning at -0.5 rad/s when -1.0 is asked: the error, -0.5 rad/s, integrates for 1 s.
        for _ in 0..50 {
            i.command(TURN, -0.5);
        }
        assert!((i.value() + 0.5).abs() < 1e-4, "{}", i.value());
        let c = i.command(TURN, -0.5);
        assert!((c.yaw_rate_radps + 1.51).abs() < 1e-3 && c.forward_mps == 1.0);
        for _ in 0..500 {
            i.command(TURN, -0.5);
        }
        assert!((i.value() + 0.6).abs() < 1e-6, "clipped to the limit: {}", i.value());
    }

    #[test]
    fn standing_off_or_garbage_clears_it() {
        let mut i = YawRateIntegral::new(1.0, 0.6, 0.02);
        i.command(TURN, 0.0);
        assert!(i.value() != 0.0);
        let stand = VelocityCommand { stand: true, ..TURN };
        assert_eq!(i.command(stand, 0.0), stand);
        assert_eq!(i.value(), 0.0);
        i.command(TURN, 0.0);
        assert_eq!(i.command(TURN, f32::NAN), TURN);
        assert_eq!(i.value(), 0.0);
        let mut off = YawRateIntegral::new(0.0, 0.6, 0.02);
        assert_eq!(off.command(TURN, 3.0), TURN);
    }
}
