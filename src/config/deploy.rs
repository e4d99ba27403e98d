//! The runtime next to the robot (`lure deploy`): rates, the state estimator's noise model, the simulated
//! robot's sensors, safety limits and the watchdog.

use super::{ConfigFile, in_range};
use serde::{Deserialize, Serialize};

/// `configs/deploy.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeployConfig {
    /// The state estimator.
    pub estimator: EstimatorConfig,
    /// What the simulated robot's sensors report (`--robot sim`), and how the mocap sees it.
    pub sim_sensors: SimSensorsConfig,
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
    /// Joint encoder noise, rad. Default 0.001.
    pub encoder_noise_rad: f32,
}

impl Default for DeployConfig {
    fn default() -> Self {
        Self { estimator: EstimatorConfig::default(), sim_sensors: SimSensorsConfig::default() }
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
            encoder_noise_rad: 0.001,
        }
    }
}

impl ConfigFile for DeployConfig {
    const NAME: &'static str = "deploy";
    const DEFAULT_PATH: &'static str = "configs/deploy.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/deploy.toml");

    fn validate(&self) -> Result<(), (String, String)> {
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
        Ok(())
    }
}
