//! The runtime next to the robot (`lure deploy`): rates, the state estimator's noise model, the simulated
//! robot's sensors, safety limits and the watchdog.

use super::{ConfigFile, in_range};
use serde::{Deserialize, Serialize};

/// `configs/deploy.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeployConfig {
    /// Navigation rate, Hz (the paper: 10). Default 10.
    pub nav_hz: f32,
    /// Planner and tracker rate, Hz (the tracker was trained at 50). Default 50.
    pub control_hz: f32,
    /// Start: from the pose the robot is in, the joints ramp to standing over this long, s. Default 2.
    pub start_ramp_s: f32,
    /// ... then it stands this long before the policy drives, s. Default 1.
    pub start_stand_s: f32,
    /// The simulated robot's start (`--robot sim`): x, y in the world, m, and heading, rad. Default 0, 0, 0.
    pub sim_start_xy_m: [f32; 2],
    pub sim_start_yaw_rad: f32,
    pub watchdog: WatchdogConfig,
    pub limits: LimitsConfig,
    /// The state estimator.
    pub estimator: EstimatorConfig,
    /// What the simulated robot's sensors report (`--robot sim`), and how the mocap sees it.
    pub sim_sensors: SimSensorsConfig,
    /// The Unitree Go2 over DDS (`--robot go2[:IFACE]`).
    pub go2: Go2Config,
    /// Which command a verbal input means.
    pub grounding: GroundingConfig,
}

/// A verbal input (typed or heard) is taken as the command whose paraphrase it is nearest, by sound where
/// that is near enough and nearer than the meaning, else by meaning (the text encoder's space); below both
/// floors it is not understood (logged; the command in force stays). `interaction::grounding`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundingConfig {
    /// Cosine similarity to the nearest paraphrase below which an input is not understood. Default 0.5.
    /// 0: every input is understood as its nearest command.
    pub floor: f32,
    /// Phonetic similarity (1 - the edit distance of the phonetic keys over the longer's length) to the
    /// nearest paraphrase at or above which the sound decides, when it is also at least the cosine
    /// similarity. Default 0.75. Above 1: never by sound.
    pub phonetic_floor: f32,
}

impl Default for GroundingConfig {
    fn default() -> Self {
        Self { floor: 0.5, phonetic_floor: 0.75 }
    }
}

/// The Unitree Go2's low-level bridge: DDS, the command rate, the motors' gains, start-up timeouts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Go2Config {
    /// The DDS domain the robot is on. Default 0 (Unitree's).
    pub domain_id: u16,
    /// `rt/lowcmd` rate: the latest joint targets repeated at this rate, Hz. Default 500 (the robot's
    /// low-level loop).
    pub lowcmd_hz: f32,
    /// Motor stiffness per joint kind (hip, thigh, calf), N m/rad. Default 40 each (the simulator's PD
    /// gains, which the tracker was trained with).
    pub kp_nm_per_rad: [f32; 3],
    /// Motor damping per joint kind (hip, thigh, calf), N m s/rad. Default 1 each.
    pub kd_nm_s_per_rad: [f32; 3],
    /// Damping-only mode (a fault, the end of a run): zero stiffness, this damping, N m s/rad. Default 2.
    pub damping_kd_nm_s_per_rad: f32,
    /// A foot is in contact while its force sensor reads more than this (raw units). Default 20.
    pub contact_threshold: i16,
    /// No `rt/lowstate` within this after start: the run is refused, s. Default 3.
    pub first_state_timeout_s: f32,
    /// Sport mode (the robot's own controller) not released within this: the run is refused, s. Default 10.
    pub release_timeout_s: f32,
    /// Whether to release sport mode through the motion switcher before low-level control. Default true.
    pub release_sport_mode: bool,
}

impl Default for Go2Config {
    fn default() -> Self {
        Self {
            domain_id: 0,
            lowcmd_hz: 500.0,
            kp_nm_per_rad: [40.0; 3],
            kd_nm_s_per_rad: [1.0; 3],
            damping_kd_nm_s_per_rad: 2.0,
            contact_threshold: 20,
            first_state_timeout_s: 3.0,
            release_timeout_s: 10.0,
            release_sport_mode: true,
        }
    }
}

/// What stands or damps the robot (DESIGN "Deploy"): each input's age, the trunk's tilt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WatchdogConfig {
    /// The person, rod and obstacles older than this: the robot stands, s. Default 0.2.
    pub mocap_max_age_s: f32,
    /// The robot's state older than this: the robot is damped, s. Default 0.02 (one tick late at 50 Hz
    /// trips it; the real-time simulator reads it every tick).
    pub state_max_age_s: f32,
    /// The tracker's output older than this: the robot stands, s. Default 0.04.
    pub targets_max_age_s: f32,
    /// The trunk tilted past this: the robot is damped, rad. Default 1.
    pub max_tilt_rad: f32,
}

/// Limits on what reaches the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsConfig {
    /// Joint targets stay this far inside the URDF limits, rad. Default 0.05.
    pub joint_margin_rad: f32,
    /// Forward speed command at most, m/s (the paper: 1). Default 1.
    pub max_forward_mps: f32,
    /// Yaw-rate command within +- this, rad/s (the paper: pi/3). Default pi/3 (1.0471976).
    pub max_yaw_rate_radps: f32,
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        Self { mocap_max_age_s: 0.2, state_max_age_s: 0.02, targets_max_age_s: 0.04, max_tilt_rad: 1.0 }
    }
}

impl Default for LimitsConfig {
    fn default() -> Self {
        Self { joint_margin_rad: 0.05, max_forward_mps: 1.0, max_yaw_rate_radps: std::f32::consts::FRAC_PI_3 }
    }
}

/// The Kalman filter's noise model and the mocap's latency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Standard deviation of the accelerometer's error as a white-noise acceleration, m/s^2. Default 0.5.
    pub accel_noise_mps2: f32,
    /// Standard deviation of a mocap position, m. Default 0.002.
    pub mocap_noise_m: f32,
    /// The mocap's latency, from capture to the estimator, s. Default 0.008.
    pub mocap_latency_s: f32,
    /// Standard deviation of the base velocity the stance legs measure, m/s. Default 0.2.
    pub leg_velocity_noise_mps: f32,
    /// A leg measurement more than this many standard deviations off the prediction is refused (a foot
    /// slipping). Default 2.
    pub leg_gate_sigmas: f32,
    /// Share of the way toward the mocap's orientation each mocap frame corrects the gyro-integrated one.
    /// Default 0.2.
    pub orientation_gain: f32,
}

/// The simulated robot's sensors: an IMU and joint encoders read at the control rate, foot contacts, and
/// the robot's rigid body as the mocap streams it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimSensorsConfig {
    /// Mocap frame rate, Hz. Default 120.
    pub mocap_hz: f32,
    /// Mocap latency, s: uniform in this range per frame. Default [0.005, 0.010].
    pub mocap_latency_s: [f32; 2],
    /// Mocap position noise (standard deviation per axis), m. Default 0.001.
    pub mocap_noise_m: f32,
    /// Gyro noise, rad/s. Default 0.01.
    pub gyro_noise_radps: f32,
    /// Accelerometer noise, m/s^2. Default 0.1.
    pub accel_noise_mps2: f32,
    /// Accelerometer bias in the base frame, m/s^2 (a real IMU's; the estimator does not model it). Default 0.
    pub accel_bias_mps2: [f32; 3],
    /// Joint encoder noise, rad. Default 0.001.
    pub encoder_noise_rad: f32,
}

impl Default for DeployConfig {
    fn default() -> Self {
        Self {
            nav_hz: 10.0,
            control_hz: 50.0,
            start_ramp_s: 2.0,
            start_stand_s: 1.0,
            sim_start_xy_m: [0.0, 0.0],
            sim_start_yaw_rad: 0.0,
            watchdog: WatchdogConfig::default(),
            limits: LimitsConfig::default(),
            estimator: EstimatorConfig::default(),
            sim_sensors: SimSensorsConfig::default(),
            go2: Go2Config::default(),
            grounding: GroundingConfig::default(),
        }
    }
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            accel_noise_mps2: 0.5,
            mocap_noise_m: 0.002,
            mocap_latency_s: 0.008,
            leg_velocity_noise_mps: 0.2,
            leg_gate_sigmas: 2.0,
            orientation_gain: 0.2,
        }
    }
}

impl Default for SimSensorsConfig {
    fn default() -> Self {
        Self {
            mocap_hz: 120.0,
            mocap_latency_s: [0.005, 0.010],
            mocap_noise_m: 0.001,
            gyro_noise_radps: 0.01,
            accel_noise_mps2: 0.1,
            accel_bias_mps2: [0.0; 3],
            encoder_noise_rad: 0.001,
        }
    }
}

impl DeployConfig {
    /// Control periods per navigation period (`control_hz / nav_hz`, rounded, at least 1).
    pub fn control_periods_per_nav(&self) -> u64 {
        ((self.control_hz / self.nav_hz).round() as u64).max(1)
    }
}

impl ConfigFile for DeployConfig {
    const NAME: &'static str = "deploy";
    const DEFAULT_PATH: &'static str = "configs/deploy.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/deploy.toml");

    fn validate(&self) -> Result<(), (String, String)> {
        in_range("nav_hz", f64::from(self.nav_hz), 0.5, 100.0, "Hz")?;
        in_range("control_hz", f64::from(self.control_hz), 1.0, 1000.0, "Hz")?;
        in_range("start_ramp_s", f64::from(self.start_ramp_s), 0.0, 60.0, "seconds")?;
        in_range("start_stand_s", f64::from(self.start_stand_s), 0.0, 60.0, "seconds")?;
        for v in self.sim_start_xy_m {
            in_range("sim_start_xy_m", f64::from(v), -1e4, 1e4, "m")?;
        }
        in_range("sim_start_yaw_rad", f64::from(self.sim_start_yaw_rad), -10.0, 10.0, "rad")?;
        let w = &self.watchdog;
        for (k, v) in [
            ("watchdog.mocap_max_age_s", w.mocap_max_age_s),
            ("watchdog.state_max_age_s", w.state_max_age_s),
            ("watchdog.targets_max_age_s", w.targets_max_age_s),
        ] {
            in_range(k, f64::from(v), 1e-3, 10.0, "seconds")?;
        }
        in_range("watchdog.max_tilt_rad", f64::from(w.max_tilt_rad), 0.1, 3.2, "rad")?;
        let l = &self.limits;
        in_range("limits.joint_margin_rad", f64::from(l.joint_margin_rad), 0.0, 1.0, "rad")?;
        in_range("limits.max_forward_mps", f64::from(l.max_forward_mps), 0.0, 5.0, "m/s")?;
        in_range("limits.max_yaw_rate_radps", f64::from(l.max_yaw_rate_radps), 0.0, 10.0, "rad/s")?;
        let e = &self.estimator;
        in_range("estimator.accel_noise_mps2", f64::from(e.accel_noise_mps2), 1e-4, 100.0, "m/s^2")?;
        in_range("estimator.mocap_noise_m", f64::from(e.mocap_noise_m), 1e-5, 1.0, "m")?;
        in_range("estimator.mocap_latency_s", f64::from(e.mocap_latency_s), 0.0, 1.0, "seconds")?;
        in_range("estimator.leg_velocity_noise_mps", f64::from(e.leg_velocity_noise_mps), 1e-4, 10.0, "m/s")?;
        in_range("estimator.leg_gate_sigmas", f64::from(e.leg_gate_sigmas), 0.1, 1e3, "standard deviations")?;
        in_range("estimator.orientation_gain", f64::from(e.orientation_gain), 0.0, 1.0, "a share")?;
        let s = &self.sim_sensors;
        in_range("sim_sensors.mocap_hz", f64::from(s.mocap_hz), 1.0, 1000.0, "Hz")?;
        for v in s.mocap_latency_s {
            in_range("sim_sensors.mocap_latency_s", f64::from(v), 0.0, 1.0, "seconds")?;
        }
        if !(s.mocap_latency_s[0] <= s.mocap_latency_s[1]) {
            return Err(("sim_sensors.mocap_latency_s".into(), "expected [low, high]".into()));
        }
        in_range("sim_sensors.mocap_noise_m", f64::from(s.mocap_noise_m), 0.0, 1.0, "m")?;
        in_range("sim_sensors.gyro_noise_radps", f64::from(s.gyro_noise_radps), 0.0, 10.0, "rad/s")?;
        in_range("sim_sensors.accel_noise_mps2", f64::from(s.accel_noise_mps2), 0.0, 100.0, "m/s^2")?;
        in_range("sim_sensors.encoder_noise_rad", f64::from(s.encoder_noise_rad), 0.0, 1.0, "rad")?;
        for b in s.accel_bias_mps2 {
            in_range("sim_sensors.accel_bias_mps2", f64::from(b), -10.0, 10.0, "m/s^2")?;
        }
        let g = &self.go2;
        in_range("go2.domain_id", f64::from(g.domain_id), 0.0, 232.0, "a DDS domain")?;
        in_range("go2.lowcmd_hz", f64::from(g.lowcmd_hz), 10.0, 2000.0, "Hz")?;
        for v in g.kp_nm_per_rad {
            in_range("go2.kp_nm_per_rad", f64::from(v), 0.0, 200.0, "N m/rad")?;
        }
        for v in g.kd_nm_s_per_rad {
            in_range("go2.kd_nm_s_per_rad", f64::from(v), 0.0, 20.0, "N m s/rad")?;
        }
        in_range("go2.damping_kd_nm_s_per_rad", f64::from(g.damping_kd_nm_s_per_rad), 0.0, 20.0, "N m s/rad")?;
        in_range("go2.first_state_timeout_s", f64::from(g.first_state_timeout_s), 0.1, 60.0, "seconds")?;
        in_range("go2.release_timeout_s", f64::from(g.release_timeout_s), 0.1, 120.0, "seconds")?;
        in_range("grounding.floor", f64::from(self.grounding.floor), 0.0, 1.0, "a cosine similarity")?;
        Ok(())
    }
}
