//! The estimator measured against the simulator's true state: the robot walked by a tracker at a commanded
//! velocity, seen only through [`SimSensors`] (mocap at its rate, late, noisy, with a dropout), the
//! estimate compared with the truth every control period. `lure bench estimator` runs it; a test holds it.

use super::estimator::{Estimator, LegKinematics};
use super::sim_sensors::SimSensors;
use crate::config::DeployConfig;
use crate::locomotion::VelocityTracker;
use crate::locomotion::planner::VelocityCommand;
use crate::locomotion::rollout::DECIMATION;
use crate::locomotion::tracker::Sensed;
use crate::sim::{PhysicalParams, Setup, SimWorld};
use serde::Serialize;

/// What one trial asks for.
#[derive(Debug, Clone, Copy)]
pub struct TrialSpec {
    pub seconds: f32,
    pub forward_mps: f32,
    pub yaw_rate_radps: f32,
    /// The mocap loses the robot from `dropout_at_s` for `dropout_s`.
    pub dropout_at_s: f32,
    pub dropout_s: f32,
    pub seed: u64,
}

/// How the estimate compared with the truth.
#[derive(Debug, Clone, Serialize)]
pub struct TrialReport {
    pub seconds: f32,
    pub forward_mps: f32,
    /// RMS of the horizontal velocity error, m/s, over the control periods after the first second, outside
    /// the dropout.
    pub velocity_rms_error_mps: f32,
    /// ... and inside the dropout.
    pub velocity_rms_error_in_dropout_mps: f32,
    /// RMS of the position error, m, outside the dropout.
    pub position_rms_error_m: f32,
    /// The position error at the end of the dropout, and the largest during it, m.
    pub drift_at_dropout_end_m: f32,
    pub max_drift_in_dropout_m: f32,
    /// RMS error of the base velocity the stance legs imply from the true orientation and joint state, m/s
    /// (what the leg-kinematics measurement is worth).
    pub leg_velocity_rms_error_mps: f32,
    /// Mean horizontal speed of the contact point of the feet the sensors report on the ground (the
    /// simulator's truth), m/s: how much the stance feet slip.
    pub foot_slip_mps: f32,
    /// Share of the legs' velocity measurements (per axis) the estimator's gate refused.
    pub leg_refused_share: f32,
    /// The largest orientation error, deg.
    pub max_orientation_error_deg: f32,
    pub mocap_frames: usize,
    pub control_periods: usize,
}

/// Runs one trial with `tracker` walking the robot on its true state.
pub fn estimator_trial(
    setup: &Setup,
    cfg: &DeployConfig,
    tracker: &mut dyn VelocityTracker,
    spec: &TrialSpec,
) -> anyhow::Result<TrialReport> {
    let mut world = SimWorld::new(&setup.sim_cfg, &setup.robot_cfg, setup.model.clone(), &setup.scene);
    let start = world.spawn_pose([0.0, 0.0]);
    world.add_robot(start, PhysicalParams::nominal(&setup.robot_cfg));
    tracker.reset();
    let mut sensors = SimSensors::new(&cfg.sim_sensors, spec.seed);
    let drop = (f64::from(spec.dropout_at_s), f64::from(spec.dropout_at_s + spec.dropout_s));
    sensors.dropouts.push(drop);
    let legs = LegKinematics::new(setup.model.clone());
    let mut est = Estimator::new(&cfg.estimator, legs.clone(), start);
    let (mut l2, mut nl, mut slip, mut n_slip) = (0.0f64, 0usize, 0.0f64, 0usize);
    let dt_control = world.dt_s() * DECIMATION as f32;
    let periods = (spec.seconds / dt_control).round() as usize;
    let command = VelocityCommand { forward_mps: spec.forward_mps, yaw_rate_radps: spec.yaw_rate_radps, stand: false };
    let (mut v2, mut nv, mut vd2, mut nvd, mut p2, mut np) = (0.0f64, 0usize, 0.0f64, 0usize, 0.0f64, 0usize);
    let (mut drift_end, mut drift_max, mut rot_max, mut frames) = (0.0f32, 0.0f32, 0.0f32, 0usize);
    for _ in 0..periods {
        // The tracker walks the robot; the physics steps, the mocap capturing at its rate.
        let sensed = Sensed::read(&world, 0);
        let targets = tracker.act(&sensed.input(command));
        world.set_targets(0, &targets);
        for _ in 0..DECIMATION {
            world.step();
            sensors.after_physics_step(&world, 0);
        }
        // The estimator sees the sensors only.
        let now = world.time_s();
        let proprio = sensors.proprioception(&world, 0);
        est.step(dt_control, &proprio);
        {
            let truth = world.state(0);
            let exact = crate::deploy::Proprioception {
                gyro_radps: truth.world_from_base.rotation.inverse() * truth.base_angvel_world,
                joint_pos_rad: truth.joint_pos_rad,
                joint_vel_radps: truth.joint_vel_radps,
                ..proprio
            };
            let (v, n) = legs.base_velocity(truth.world_from_base.rotation, &exact);
            if n > 0 && now > 1.0 {
                let d = (v - truth.base_linvel_world).truncate().length();
                l2 += f64::from(d * d);
                nl += 1;
                for (s, on) in world.foot_slip_mps(0).iter().zip(proprio.foot_contacts) {
                    if on {
                        slip += f64::from(*s);
                        n_slip += 1;
                    }
                }
            }
        }
        for m in sensors.mocap_arrived(now) {
            est.mocap(&m.world_from_base, (now - m.captured_s) as f32);
            frames += 1;
        }
        anyhow::ensure!(est.is_finite(), "the estimate is not finite at {now:.2} s");
        let truth = world.state(0);
        let e = est.estimate();
        let dv = (e.linvel_world - truth.base_linvel_world).truncate().length();
        let dp = (e.world_from_base.translation - truth.world_from_base.translation).length();
        let rot = e.world_from_base.rotation.angle_between(truth.world_from_base.rotation).to_degrees();
        rot_max = rot_max.max(rot);
        let in_drop = (drop.0..drop.1).contains(&now);
        if in_drop {
            vd2 += f64::from(dv * dv);
            nvd += 1;
            drift_max = drift_max.max(dp);
            drift_end = dp;
        } else if now > 1.0 {
            v2 += f64::from(dv * dv);
            nv += 1;
            p2 += f64::from(dp * dp);
            np += 1;
        }
    }
    let rms = |s: f64, n: usize| (s / n.max(1) as f64).sqrt() as f32;
    Ok(TrialReport {
        seconds: spec.seconds,
        forward_mps: spec.forward_mps,
        velocity_rms_error_mps: rms(v2, nv),
        velocity_rms_error_in_dropout_mps: rms(vd2, nvd),
        position_rms_error_m: rms(p2, np),
        drift_at_dropout_end_m: drift_end,
        max_drift_in_dropout_m: drift_max,
        leg_velocity_rms_error_mps: rms(l2, nl),
        foot_slip_mps: (slip / n_slip.max(1) as f64) as f32,
        leg_refused_share: est.leg_refusals as f32 / (est.leg_updates + est.leg_refusals).max(1) as f32,
        max_orientation_error_deg: rot_max,
        mocap_frames: frames,
        control_periods: periods,
    })
}
