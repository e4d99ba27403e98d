//! Safety: the start sequence (hold the pose the robot is in, ramp to standing, stand, then the policy),
//! the watchdog (stale inputs stand the robot; a lost state, a tilt past the limit or a value that is not
//! finite damps it), and the limits on what is sent (joint targets inside the URDF limits less a margin,
//! velocity commands within the paper's bounds).

use crate::config::{DeployConfig, LimitsConfig, WatchdogConfig};
use crate::locomotion::planner::VelocityCommand;
use crate::robot::RobotModel;
use crate::sim::NUM_JOINTS;

/// What drives the joints now.
#[derive(Debug, Clone, PartialEq)]
pub enum Mode {
    /// From the pose the robot was in to standing, started at this time, s.
    Ramp { from: [f32; NUM_JOINTS], since_s: f64 },
    /// Standing before the policy takes over, until this time.
    Settle { until_s: f64 },
    /// The policy drives (through the planner and the tracker).
    Drive,
    /// Standing because an input is stale; back to `Drive` when it is fresh again.
    Hold(String),
    /// Damped after a fault, for good.
    Damp(String),
}

impl Mode {
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Ramp { .. } => "ramp",
            Mode::Settle { .. } => "settle",
            Mode::Drive => "drive",
            Mode::Hold(_) => "hold",
            Mode::Damp(_) => "damp",
        }
    }
}

/// The ages and readings the watchdog judges, s and rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Health {
    pub person_age_s: f64,
    pub state_age_s: f64,
    pub targets_age_s: f64,
    pub tilt_rad: f32,
    pub finite: bool,
}

/// The start sequence, the watchdog and the limits.
#[derive(Debug, Clone)]
pub struct Safety {
    watchdog: WatchdogConfig,
    limits: LimitsConfig,
    ramp_s: f64,
    settle_s: f64,
    standing: [f32; NUM_JOINTS],
    lower: [f32; NUM_JOINTS],
    upper: [f32; NUM_JOINTS],
    pub mode: Mode,
}

impl Safety {
    /// The robot is at `joints` at time `t_s`; it will stand at `standing`.
    pub fn new(
        cfg: &DeployConfig,
        model: &RobotModel,
        standing: [f32; NUM_JOINTS],
        joints: [f32; NUM_JOINTS],
        t_s: f64,
    ) -> Self {
        let m = cfg.limits.joint_margin_rad;
        let (mut lower, mut upper) = ([f32::MIN; NUM_JOINTS], [f32::MAX; NUM_JOINTS]);
        for (i, j) in model.joints.iter().take(NUM_JOINTS).enumerate() {
            if j.lower_rad < j.upper_rad {
                lower[i] = j.lower_rad + m;
                upper[i] = (j.upper_rad - m).max(lower[i]);
            }
        }
        Self {
            watchdog: cfg.watchdog.clone(),
            limits: cfg.limits.clone(),
            ramp_s: f64::from(cfg.start_ramp_s),
            settle_s: f64::from(cfg.start_stand_s),
            standing,
            lower,
            upper,
            mode: Mode::Ramp { from: joints, since_s: t_s },
        }
    }

    /// Moves the start sequence on and applies the watchdog at `t_s`; a change of mode is returned with why.
    pub fn update(&mut self, t_s: f64, h: &Health) -> Option<String> {
        let before = self.mode.clone();
        let w = &self.watchdog;
        // Faults damp, for good.
        let fault = if !h.finite {
            Some("a value is not finite".to_string())
        } else if h.state_age_s > f64::from(w.state_max_age_s) {
            Some(format!("the robot's state is {:.0} ms old", h.state_age_s * 1e3))
        } else if h.tilt_rad > w.max_tilt_rad {
            Some(format!("the trunk tilts {:.2} rad", h.tilt_rad))
        } else {
            None
        };
        if let Some(why) = fault
            && !matches!(self.mode, Mode::Damp(_))
        {
            self.mode = Mode::Damp(why);
        }
        match &self.mode {
            Mode::Ramp { since_s, .. } if t_s - since_s >= self.ramp_s => {
                self.mode = Mode::Settle { until_s: t_s + self.settle_s }
            }
            Mode::Settle { until_s } if t_s >= *until_s => self.mode = Mode::Drive,
            _ => {}
        }
        // Stale inputs stand the robot while driving.
        let stale = if h.person_age_s > f64::from(w.mocap_max_age_s) {
            Some(format!("no fresh person for {:.0} ms", h.person_age_s.min(1e6) * 1e3))
        } else if h.targets_age_s > f64::from(w.targets_max_age_s) {
            Some(format!("the tracker's output is {:.0} ms old", h.targets_age_s * 1e3))
        } else {
            None
        };
        match (&self.mode, stale) {
            (Mode::Drive, Some(why)) => self.mode = Mode::Hold(why),
            (Mode::Hold(_), None) => self.mode = Mode::Drive,
            _ => {}
        }
        (self.mode != before).then(|| match &self.mode {
            Mode::Hold(why) | Mode::Damp(why) => format!("{}: {why}", self.mode.name()),
            m => m.name().to_string(),
        })
    }

    /// The joint targets of the start sequence and of standing at `t_s` (`None` while the policy drives or
    /// the robot is damped).
    pub fn scripted_targets(&self, t_s: f64) -> Option<[f32; NUM_JOINTS]> {
        match &self.mode {
            Mode::Ramp { from, since_s } => {
                let a = ((t_s - since_s) / self.ramp_s.max(1e-6)).clamp(0.0, 1.0) as f32;
                let mut out = [0.0; NUM_JOINTS];
                for (o, (f, s)) in out.iter_mut().zip(from.iter().zip(&self.standing)) {
                    *o = f + (s - f) * a;
                }
                Some(out)
            }
            Mode::Settle { .. } => Some(self.standing),
            _ => None,
        }
    }

    /// Targets inside the joints' limits less the margin.
    pub fn clamp_targets(&self, t: &[f32; NUM_JOINTS]) -> [f32; NUM_JOINTS] {
        let mut out = *t;
        for (i, o) in out.iter_mut().enumerate() {
            *o = o.clamp(self.lower[i], self.upper[i]);
        }
        out
    }

    /// A velocity command within the bounds.
    pub fn clamp_command(&self, c: VelocityCommand) -> VelocityCommand {
        let l = &self.limits;
        VelocityCommand {
            forward_mps: c.forward_mps.clamp(0.0, l.max_forward_mps),
            yaw_rate_radps: c.yaw_rate_radps.clamp(-l.max_yaw_rate_radps, l.max_yaw_rate_radps),
            stand: c.stand,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn safety() -> Safety {
        let cfg = DeployConfig::default();
        let robot_cfg = crate::config::RobotConfig::default();
        let robot_cfg = crate::config::RobotConfig {
            urdf: crate::config::in_source_tree("assets/robots/go2/go2.urdf"),
            ..robot_cfg
        };
        let model = crate::robot::load(&robot_cfg).unwrap();
        Safety::new(
            &cfg,
            &model,
            [0.0, 0.9, -1.8].repeat(4).try_into().unwrap(),
            [0.0, 1.4, -2.6].repeat(4).try_into().unwrap(),
            0.0,
        )
    }

    fn ok() -> Health {
        Health { person_age_s: 0.01, state_age_s: 0.0, targets_age_s: 0.0, tilt_rad: 0.0, finite: true }
    }

    #[test]
    fn the_start_ramps_stands_then_drives_and_stale_inputs_hold() {
        let mut s = safety();
        let mid = s.scripted_targets(1.0).unwrap();
        assert!((mid[1] - 1.15).abs() < 1e-5 && (mid[2] + 2.2).abs() < 1e-5, "{mid:?}");
        assert_eq!(s.update(1.0, &ok()), None);
        assert_eq!(s.update(2.0, &ok()).as_deref(), Some("settle"));
        assert_eq!(s.scripted_targets(2.5).unwrap()[1], 0.9);
        assert_eq!(s.update(3.0, &ok()).as_deref(), Some("drive"));
        assert!(s.scripted_targets(3.0).is_none());
        // The person lost for 250 ms: stand; back when fresh.
        let stale = Health { person_age_s: 0.25, ..ok() };
        assert!(s.update(3.5, &stale).unwrap().starts_with("hold: no fresh person"));
        assert_eq!(s.update(3.6, &ok()).as_deref(), Some("drive"));
        // A tilt past 1 rad damps, for good.
        let tilted = Health { tilt_rad: 1.2, ..ok() };
        assert!(s.update(4.0, &tilted).unwrap().starts_with("damp: the trunk tilts"));
        assert_eq!(s.update(4.1, &ok()), None);
        assert!(matches!(s.mode, Mode::Damp(_)));
        // Limits.
        let t = s.clamp_targets(&[10.0; NUM_JOINTS]);
        assert!(t.iter().all(|v| *v < 10.0));
        let c = s.clamp_command(VelocityCommand { forward_mps: 3.0, yaw_rate_radps: -5.0, stand: false });
        assert_eq!((c.forward_mps, c.yaw_rate_radps), (1.0, -std::f32::consts::FRAC_PI_3));
    }

    #[test]
    fn a_stale_state_or_a_nan_damps() {
        let mut s = safety();
        assert!(s.update(0.1, &Health { state_age_s: 0.05, ..ok() }).unwrap().starts_with("damp"));
        let mut s = safety();
        assert!(s.update(0.1, &Health { finite: false, ..ok() }).unwrap().contains("not finite"));
    }
}
