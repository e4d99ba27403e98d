//! Integral action. [`Integral`] is one clipped integrator of an error; the trot controller keeps three (forward,
//! lateral and yaw-rate velocity error, growing or shrinking its stride), and [`YawRateIntegral`] wraps one
//! around any tracker: the command it is given is the one asked for plus the integral of its error against the
//! measured (gyro) yaw rate, times a gain, within a limit. A tracker biased on some turns (the shipped learned
//! one turns right too slowly at speed) then turns as asked.

use super::planner::VelocityCommand;

/// `value += error x gain x dt`, clipped to +-`limit`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Integral {
    /// Integral gain, 1/s (0: off).
    pub gain_per_s: f32,
    /// The limit of the value (the error's unit).
    pub limit: f32,
    /// Control period, s.
    pub dt_s: f32,
    value: f32,
}

impl Integral {
    pub fn new(gain_per_s: f32, limit: f32, dt_s: f32) -> Self {
        Self { gain_per_s, limit, dt_s, value: 0.0 }
    }

    pub fn value(&self) -> f32 {
        self.value
    }

    pub fn reset(&mut self) {
        self.value = 0.0;
    }

    /// Integrates `error` over one control period and returns the value; a non-finite error or value clears
    /// it instead.
    pub fn add(&mut self, error: f32) -> f32 {
        let next = self.value + error * (self.gain_per_s * self.dt_s);
        self.value = if next.is_finite() { next.clamp(-self.limit, self.limit) } else { 0.0 };
        self.value
    }
}

/// Integral action on the yaw-rate command around a tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YawRateIntegral(Integral);

impl YawRateIntegral {
    pub fn new(gain_per_s: f32, limit_radps: f32, dt_s: f32) -> Self {
        Self(Integral::new(gain_per_s, limit_radps, dt_s))
    }

    /// The integral term now, rad/s.
    pub fn value(&self) -> f32 {
        self.0.value()
    }

    pub fn reset(&mut self) {
        self.0.reset();
    }

    /// The command to hand the tracker for `cmd`, the robot turning at `measured_radps`. Standing (or
    /// the gain off, or a non-finite reading) clears the integral and passes the command through.
    pub fn command(&mut self, cmd: VelocityCommand, measured_radps: f32) -> VelocityCommand {
        let error = cmd.yaw_rate_radps - measured_radps;
        if cmd.stand || self.0.gain_per_s == 0.0 || !error.is_finite() {
            self.reset();
            return cmd;
        }
        VelocityCommand { yaw_rate_radps: cmd.yaw_rate_radps + self.0.add(error), ..cmd }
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
    fn integral_clips_and_clears_on_garbage() {
        let mut i = Integral::new(2.0, 0.3, 0.1);
        assert!((i.add(1.0) - 0.2).abs() < 1e-6);
        assert_eq!(i.add(1.0), 0.3);
        assert!((i.add(-1.0) - 0.1).abs() < 1e-6);
        assert_eq!(i.add(f32::INFINITY), 0.0);
        assert_eq!(i.add(-100.0), -0.3);
        i.reset();
        assert_eq!(i.value(), 0.0);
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
