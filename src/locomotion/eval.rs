//! The velocity tracker's evaluation protocol (`lure eval tracker`), the same for every tracker:
//!
//! - a grid of commands, v in {0, 0.25, 0.5, 0.75, 1.0} m/s x yaw rate in {-pi/3, 0, +pi/3} rad/s, 10 s each,
//!   N robots (default 20), pushes up to 0.5 m/s about every 3 s: mean |v - v_cmd| (forward velocity in the
//!   base's heading frame) and |w - w_cmd| over the last 8 s, the error of each robot's mean velocity over
//!   them (the bias, once the stride's sway averages out), and the share of robots that fell;
//! - standing still 10 s, no pushes: the base's horizontal drift;
//! - a box 0.3 m deep across the path, 0.10 / 0.15 / 0.20 / 0.25 m high, 1.5 m ahead, commanded straight at
//!   0.8 m/s for 8 s: the share of robots that end 0.5 m past it, upright; the 0.15 m box approached at
//!   0.4, 0.6, 0.8 and 1.0 m/s, and the 0.20 and 0.25 m boxes at 0.4 and 0.6 m/s (the rod's pace); of the
//!   robots that fell, which way they went over (nose up and backwards, nose down, sideways, down on their
//!   legs), and how far off their line the upright ones crossed the box's centre;
//! - a row of tires across the path, centres 1 m apart, the robot aimed at the gap: the share that pass
//!   without a foot on a tire, upright.
//!
//! Robot 0 of every test is nominal; the others' mass, centre of mass, inertia, friction and motor
//! strength are drawn from configs/sim.toml [randomization] (per test, from its seed).
//!
//! A robot has fallen when its trunk tilts more than 60 deg or its base drops below 0.12 m; its tracking errors
//! count until then (a robot that fell before the 2 s settling time counts the command as its error).

use super::planner::VelocityCommand;
use super::rollout::{DECIMATION, act, step_physics};
use super::tracker::VelocityTracker;
use crate::config::{ObstacleConfig, RobotConfig, SceneConfig, SimConfig};
use crate::geom::{Pose, Quat, Vec3, tilt, yaw};
use crate::rng::Rng;
use crate::robot::RobotModel;
use crate::sim::{PhysicalParams, PushSchedule, RobotState, SimWorld, sample_params};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

pub const GRID_SPEEDS_MPS: [f32; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];
pub const GRID_YAW_RATES_RADPS: [f32; 3] = [-std::f32::consts::FRAC_PI_3, 0.0, std::f32::consts::FRAC_PI_3];
pub const BOX_HEIGHTS_M: [f32; 4] = [0.10, 0.15, 0.20, 0.25];
/// The 0.15 m box approached at these speeds too (a navigation policy brings the robot to a box at the pace
/// of the person who leads it, not at the protocol's 0.8 m/s).
pub const BOX_SPEEDS_MPS: [f32; 4] = [0.4, 0.6, 0.8, 1.0];
pub const BOX_SPEED_HEIGHT_M: f32 = BOX_HEIGHTS_M[1];
/// The higher boxes approached at the rod's walking pace too.
pub const BOX_WALKING_HEIGHTS_M: [f32; 2] = [BOX_HEIGHTS_M[2], BOX_HEIGHTS_M[3]];
pub const BOX_WALKING_MPS: [f32; 2] = [BOX_SPEEDS_MPS[0], BOX_SPEEDS_MPS[1]];
/// The protocol's approach speed for every box height, m/s.
pub const BOX_APPROACH_MPS: f32 = 0.8;
const GRID_S: f32 = 10.0;
const SETTLE_S: f32 = 2.0;

/// Everything the protocol needs.
pub struct EvalSetup<'a> {
    pub sim: &'a SimConfig,
    pub robot: &'a RobotConfig,
    pub model: Arc<RobotModel>,
    pub robots: usize,
    pub seed: u64,
}

/// One grid cell's result.
#[derive(Debug, Clone, Serialize)]
pub struct GridCell {
    pub speed_mps: f32,
    pub yaw_rate_radps: f32,
    pub lin_vel_error_mps: f32,
    pub yaw_rate_error_radps: f32,
    /// The error of each robot's mean velocity over the cell (what is left once the stride's sway
    /// averages out), averaged over the robots.
    pub lin_vel_bias_mps: f32,
    pub yaw_rate_bias_radps: f32,
    pub fall_rate: f32,
}

/// The protocol's figures (JSON keys of `lure eval tracker --json`).
#[derive(Debug, Clone, Serialize)]
pub struct TrackerReport {
    pub tracker: String,
    pub robots: usize,
    pub lin_vel_error_mps: f32,
    pub yaw_rate_error_radps: f32,
    /// Means over the grid of the cells' biases (the error of the mean velocity).
    pub lin_vel_bias_mps: f32,
    pub yaw_rate_bias_radps: f32,
    pub fall_rate: f32,
    pub stand_drift_m: f32,
    /// Keyed by box height in m ("0.10", ...), approached at 0.8 m/s.
    pub box_clear_rate: BTreeMap<String, f32>,
    /// The 0.15 m box, keyed by approach speed in m/s ("0.4", ...).
    pub box_clear_rate_by_speed: BTreeMap<String, f32>,
    /// The 0.20 and 0.25 m boxes at walking pace (0.4 and 0.6 m/s), keyed "HEIGHT@SPEED" ("0.20@0.4", ...).
    pub box_outcomes_walking: BTreeMap<String, Passage>,
    /// How the robots at each box (0.8 m/s) ended: passed (the clear rate), fell, short of the box, on it.
    pub box_outcomes: BTreeMap<String, Passage>,
    pub tire_pass_rate: f32,
    /// How the robots at the tires ended (`failed`: a foot on a tire).
    pub tire_outcome: Passage,
    pub grid: Vec<GridCell>,
}

fn fallen(world: &SimWorld, i: usize) -> bool {
    fall(&world.state(i)).is_some()
}

/// Whether a robot in `state` has fallen (its trunk tilted more than 60 deg, or its base under 0.12 m), and if
/// so which way it went over.
fn fall(state: &RobotState) -> Option<FallKind> {
    let rotation = state.world_from_base.rotation;
    if tilt(rotation) > 60f32.to_radians() {
        Some(fall_direction(rotation))
    } else if state.world_from_base.translation.z < 0.12 {
        Some(FallKind::Collapsed)
    } else {
        None
    }
}

/// Runs `robots` robots of one world with `command`, for `seconds`, calling `each` every control period.
#[allow(clippy::too_many_arguments)]
fn run_world<T: VelocityTracker + Clone>(
    setup: &EvalSetup,
    scene: &SceneConfig,
    tracker: &T,
    start: Pose,
    command: VelocityCommand,
    seconds: f32,
    pushes: bool,
    seed: u64,
    mut each: impl FnMut(&SimWorld, usize, f32),
) -> SimWorld {
    let mut world = SimWorld::new(setup.sim, setup.robot, setup.model.clone(), scene);
    let nominal = PhysicalParams::nominal(setup.robot);
    let mut rngs: Vec<Rng> = (0..setup.robots).map(|i| Rng::fork(seed, i as u64)).collect();
    // Robot 0 is nominal; the others' mass, centre of mass, inertia, friction and motor strength are drawn
    // from the simulator's randomisation ranges, so that N robots are N different robots.
    for (i, r) in rngs.iter_mut().enumerate() {
        let params = if i == 0 { nominal } else { sample_params(&setup.sim.randomization, &nominal, r) };
        world.add_robot(start, params);
    }
    let mut trackers: Vec<T> = (0..setup.robots).map(|_| tracker.clone()).collect();
    for t in &mut trackers {
        t.reset();
    }
    let mut schedules: Vec<PushSchedule> =
        rngs.iter_mut().map(|r| PushSchedule::new(&setup.sim.randomization, 0.0, r)).collect();
    let periods = (seconds / (setup.sim.dt_s * DECIMATION as f32)).round() as usize;
    for k in 0..periods {
        for i in 0..setup.robots {
            if pushes && let Some(dv) = schedules[i].poll(world.time_s(), &mut rngs[i]) {
                world.push(i, dv);
            }
            act(&mut world, i, &mut trackers[i], command);
        }
        step_physics(&mut world);
        let t = (k + 1) as f32 * setup.sim.dt_s * DECIMATION as f32;
        for i in 0..setup.robots {
            each(&world, i, t);
        }
    }
    world
}

/// How the robots of a passage test ended, as shares of the robots.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Passage {
    /// Past the line, upright, never failing the test's criterion.
    pub passed: f32,
    /// Fell at some control period.
    pub fell: f32,
    /// Failed the test's own criterion (a foot on a tire), upright.
    pub failed: f32,
    /// Upright and never failing, but ended short of the obstacle's near edge ...
    pub short_of_it: f32,
    /// ... or between its near edge and the line (on top of a box, or stuck on its far edge).
    pub on_it: f32,
    /// The robots that fell, by which way the trunk went over when it first counted as fallen (in the
    /// robot's heading frame then): nose up and backwards, nose down and forwards, onto a side, or down
    /// with the trunk still within 60 deg of level (its base under 0.12 m). They sum to `fell`.
    pub fell_backward: f32,
    pub fell_forward: f32,
    pub fell_sideways: f32,
    pub fell_collapsed: f32,
    /// Over the robots whose base reached the obstacle's centre line upright: the mean distance of the
    /// base from the line they started on, there, m (how far off its straight course the robot got; in the
    /// navigation stage's jump-over a run fails beyond 0.2 m from the box's centre point). 0 when none did.
    pub offset_at_centre_m: f32,
    /// Over the robots that passed: the mean time from the start until the base first got past the line, s
    /// (a robot that never slowed down at the protocol's box, at 0.8 m/s, is past its line, 2 m ahead, in
    /// 2.5 s), ...
    pub time_to_pass_s: f32,
    /// ... and the mean of each one's largest trunk tilt on the way, deg (under 60, or it would have fallen).
    /// Both 0 when none passed.
    pub max_tilt_passed_deg: f32,
}

/// Which way a trunk went over, by where its z axis points in its heading frame, or `Collapsed`: down with the
/// trunk within 60 deg of level.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FallKind {
    Backward,
    Forward,
    Sideways,
    Collapsed,
}

/// Which way a trunk tilted past 60 deg went over: backward, forward or sideways.
fn fall_direction(rotation: Quat) -> FallKind {
    let up = Quat::from_rotation_z(yaw(rotation)).inverse() * (rotation * Vec3::Z);
    if up.y.abs() > up.x.abs() {
        FallKind::Sideways
    } else if up.x < 0.0 {
        FallKind::Backward
    } else {
        FallKind::Forward
    }
}

/// Where an obstacle of a passage test lies along the path (x, m): its near edge, its centre line, and the
/// line a robot must end past.
#[derive(Debug, Clone, Copy)]
struct Stations {
    near_x_m: f32,
    centre_x_m: f32,
    pass_x_m: f32,
}

/// How robots commanded straight ahead at `speed_mps` for `seconds` through `scene` ended: past
/// `at.pass_x_m` without falling or failing `fails` at any control period, or not, and then where.
#[allow(clippy::too_many_arguments)]
fn passage<T: VelocityTracker + Clone>(
    setup: &EvalSetup,
    tracker: &T,
    scene: &SceneConfig,
    speed_mps: f32,
    seconds: f32,
    seed: u64,
    at: Stations,
    fails: impl Fn(&SimWorld, usize) -> bool,
) -> Passage {
    let n = setup.robots;
    let cmd = VelocityCommand { forward_mps: speed_mps, yaw_rate_radps: 0.0, stand: false };
    let start = standing_start(setup, 0.0, 0.0);
    let (mut fell, mut failed) = (vec![None::<FallKind>; n], vec![false; n]);
    let mut offset = vec![None::<f32>; n];
    let (mut past_at, mut max_tilt) = (vec![None::<f32>; n], vec![0f32; n]);
    let w = run_world(setup, scene, tracker, start, cmd, seconds, false, seed, |w, i, t| {
        let s = w.state(i);
        if fell[i].is_none() {
            fell[i] = fall(&s);
        }
        failed[i] |= fails(w, i);
        let p = s.world_from_base.translation;
        if offset[i].is_none() && fell[i].is_none() && p.x >= at.centre_x_m {
            offset[i] = Some((p.y - start.translation.y).abs());
        }
        if past_at[i].is_none() && p.x > at.pass_x_m {
            past_at[i] = Some(t);
        }
        max_tilt[i] = max_tilt[i].max(tilt(s.world_from_base.rotation).to_degrees());
    });
    // Counts per outcome: passed, fell, failed, short of it, on it.
    let mut count = [0usize; 5];
    let (mut pass_times, mut pass_tilts) = (Vec::new(), Vec::new());
    for i in 0..n {
        let x = w.state(i).world_from_base.translation.x;
        let slot = if fell[i].is_some() {
            1
        } else if failed[i] {
            2
        } else if x > at.pass_x_m {
            0
        } else if x < at.near_x_m {
            3
        } else {
            4
        };
        count[slot] += 1;
        if slot == 0 {
            pass_times.extend(past_at[i]);
            pass_tilts.push(max_tilt[i]);
        }
    }
    let mean = |v: &[f32]| if v.is_empty() { 0.0 } else { v.iter().sum::<f32>() / v.len() as f32 };
    let share = |k: usize| count[k] as f32 / n as f32;
    let fell_as = |kind: FallKind| fell.iter().filter(|f| **f == Some(kind)).count() as f32 / n as f32;
    let offsets: Vec<f32> = offset.iter().flatten().copied().collect();
    Passage {
        passed: share(0),
        fell: share(1),
        failed: share(2),
        short_of_it: share(3),
        on_it: share(4),
        fell_backward: fell_as(FallKind::Backward),
        fell_forward: fell_as(FallKind::Forward),
        fell_sideways: fell_as(FallKind::Sideways),
        fell_collapsed: fell_as(FallKind::Collapsed),
        offset_at_centre_m: mean(&offsets),
        time_to_pass_s: mean(&pass_times),
        max_tilt_passed_deg: mean(&pass_tilts),
    }
}

/// Where the protocol's box's centre line lies ahead of the robot's start, m.
pub const BOX_X_M: f32 = 1.5;

/// The protocol's box test: a box 0.3 m deep and 3 m wide across the path, `height_m` high, centred
/// `BOX_X_M` ahead (`configs/scenes/box.toml` is the 0.15 m one, for `lure sim`).
pub fn box_scene(height_m: f32) -> SceneConfig {
    SceneConfig {
        name: format!("box {height_m}"),
        obstacles: vec![ObstacleConfig::Box { position_m: [BOX_X_M, 0.0], size_m: [0.3, 3.0, height_m], yaw_rad: 0.0 }],
        ..SceneConfig::default()
    }
}

fn standing_start(setup: &EvalSetup, x: f32, y: f32) -> Pose {
    Pose::from_parts(Vec3::new(x, y, setup.robot.spawn.base_height_m), Quat::IDENTITY)
}

/// Runs the whole protocol.
pub fn evaluate<T: VelocityTracker + Clone + Sync>(setup: &EvalSetup, tracker: &T) -> TrackerReport {
    let n = setup.robots;
    let flat = SceneConfig::default();
    let cells: Vec<(f32, f32)> =
        GRID_SPEEDS_MPS.iter().flat_map(|v| GRID_YAW_RATES_RADPS.iter().map(move |w| (*v, *w))).collect();
    let grid: Vec<GridCell> = cells
        .par_iter()
        .enumerate()
        .map(|(c, &(v, w))| {
            let cmd = VelocityCommand { forward_mps: v, yaw_rate_radps: w, stand: false };
            let (mut ev, mut ew, mut samples) = (vec![0.0f64; n], vec![0.0f64; n], vec![0u32; n]);
            let (mut sv, mut sw) = (vec![0.0f64; n], vec![0.0f64; n]);
            let mut fell = vec![false; n];
            run_world(
                setup,
                &flat,
                tracker,
                standing_start(setup, 0.0, 0.0),
                cmd,
                GRID_S,
                true,
                setup.seed + c as u64,
                |w_, i, t| {
                    if fallen(w_, i) {
                        fell[i] = true;
                    }
                    if t >= SETTLE_S && !fell[i] {
                        let s = w_.state(i);
                        let heading = Quat::from_rotation_z(yaw(s.world_from_base.rotation));
                        let v_h = heading.inverse() * s.base_linvel_world;
                        ev[i] += f64::from((v_h.x - v).abs());
                        ew[i] += f64::from((s.base_angvel_world.z - w).abs());
                        sv[i] += f64::from(v_h.x);
                        sw[i] += f64::from(s.base_angvel_world.z);
                        samples[i] += 1;
                    }
                },
            );
            // Over the robots, `f` of each one's per-sample mean of `sums`; a robot that fell before the
            // settling time tracked nothing: its error is the command itself.
            let over_robots = |sums: &[f64], cmd: f32, f: fn(f64, f32) -> f64| {
                let per = sums
                    .iter()
                    .zip(&samples)
                    .map(|(x, s)| if *s > 0 { f(x / f64::from(*s), cmd) } else { f64::from(cmd.abs()) });
                (per.sum::<f64>() / n as f64) as f32
            };
            let mean = |e: &[f64], cmd: f32| over_robots(e, cmd, |e, _| e);
            // The error of each robot's mean velocity.
            let bias = |sum: &[f64], cmd: f32| over_robots(sum, cmd, |m, c| (m - f64::from(c)).abs());
            GridCell {
                speed_mps: v,
                yaw_rate_radps: w,
                lin_vel_error_mps: mean(&ev, v),
                yaw_rate_error_radps: mean(&ew, w),
                lin_vel_bias_mps: bias(&sv, v),
                yaw_rate_bias_radps: bias(&sw, w),
                fall_rate: fell.iter().filter(|f| **f).count() as f32 / n as f32,
            }
        })
        .collect();
    let avg = |f: fn(&GridCell) -> f32| grid.iter().map(f).sum::<f32>() / grid.len() as f32;

    // Standing still.
    let stand = VelocityCommand { forward_mps: 0.0, yaw_rate_radps: 0.0, stand: true };
    let start = standing_start(setup, 0.0, 0.0);
    let w = run_world(setup, &flat, tracker, start, stand, 10.0, false, setup.seed + 100, |_, _, _| {});
    let stand_drift_m =
        (0..n).map(|i| (w.state(i).world_from_base.translation - start.translation).truncate().length()).sum::<f32>()
            / n as f32;

    // Boxes across the path.
    let box_rate = |h: f32, speed: f32| {
        let scene = box_scene(h);
        // 8 s, or long enough to get past the box at a slow speed.
        let seconds = ((BOX_X_M + 2.0) / speed + 2.0).max(8.0);
        let at = Stations { near_x_m: BOX_X_M - 0.15, centre_x_m: BOX_X_M, pass_x_m: BOX_X_M + 0.5 };
        passage(setup, tracker, &scene, speed, seconds, setup.seed + 200, at, |_, _| false)
    };
    let box_outcomes: BTreeMap<String, Passage> =
        BOX_HEIGHTS_M.par_iter().map(|&h| (format!("{h:.2}"), box_rate(h, BOX_APPROACH_MPS))).collect();
    let box_clear_rate = box_outcomes.iter().map(|(k, p)| (k.clone(), p.passed)).collect();
    // The protocol's own speed was run above.
    let at_approach = box_outcomes.get(&format!("{BOX_SPEED_HEIGHT_M:.2}")).map(|p| p.passed);
    let box_clear_rate_by_speed: BTreeMap<String, f32> = BOX_SPEEDS_MPS
        .par_iter()
        .map(|&v| {
            let rate = match at_approach {
                Some(r) if v == BOX_APPROACH_MPS => r,
                _ => box_rate(BOX_SPEED_HEIGHT_M, v).passed,
            };
            (v.to_string(), rate)
        })
        .collect();
    let walking: Vec<(f32, f32)> =
        BOX_WALKING_HEIGHTS_M.iter().flat_map(|&h| BOX_WALKING_MPS.iter().map(move |&v| (h, v))).collect();
    let box_outcomes_walking =
        walking.par_iter().map(|&(h, v)| (format!("{h:.2}@{v}"), box_rate(h, v))).collect::<BTreeMap<_, _>>();

    // Between two tires of a row across the path, without a foot on a tire.
    let tires_x = 1.5;
    let scene = SceneConfig {
        name: "tires".into(),
        obstacles: [-1.5f32, -0.5, 0.5, 1.5]
            .iter()
            .map(|y| ObstacleConfig::Tire {
                position_m: [tires_x, *y],
                outer_radius_m: 0.3,
                width_m: 0.12,
                height_m: 0.2,
            })
            .collect(),
        ..SceneConfig::default()
    };
    let at = Stations { near_x_m: tires_x - 0.3, centre_x_m: tires_x, pass_x_m: tires_x + 0.6 };
    let tire = passage(setup, tracker, &scene, 0.6, 7.0, setup.seed + 300, at, |w, i| w.touches_obstacle(i));

    TrackerReport {
        tracker: tracker.name(),
        robots: n,
        lin_vel_error_mps: avg(|c| c.lin_vel_error_mps),
        yaw_rate_error_radps: avg(|c| c.yaw_rate_error_radps),
        lin_vel_bias_mps: avg(|c| c.lin_vel_bias_mps),
        yaw_rate_bias_radps: avg(|c| c.yaw_rate_bias_radps),
        fall_rate: avg(|c| c.fall_rate),
        stand_drift_m,
        box_clear_rate,
        box_clear_rate_by_speed,
        box_outcomes_walking,
        box_outcomes,
        tire_pass_rate: tire.passed,
        tire_outcome: tire,
        grid,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fall_is_named_by_the_way_the_trunk_went_over() {
        let deg = |d: f32| d.to_radians();
        let heading = Quat::from_rotation_z(deg(130.0));
        let state = |rotation: Quat, z: f32| RobotState {
            world_from_base: Pose::from_parts(Vec3::new(0.0, 0.0, z), rotation),
            base_linvel_world: Vec3::ZERO,
            base_angvel_world: Vec3::ZERO,
            joint_pos_rad: [0.0; 12],
            joint_vel_radps: [0.0; 12],
        };
        let fall_kind = |rotation: Quat| fall(&state(rotation, 0.05));
        // R = Rz Ry Rx: positive pitch puts the nose down.
        assert_eq!(fall_kind(heading * Quat::from_rotation_y(deg(-70.0))), Some(FallKind::Backward));
        assert_eq!(fall_kind(heading * Quat::from_rotation_y(deg(75.0))), Some(FallKind::Forward));
        assert_eq!(fall_kind(heading * Quat::from_rotation_x(deg(80.0))), Some(FallKind::Sideways));
        assert_eq!(fall_kind(heading * Quat::from_rotation_x(deg(-65.0))), Some(FallKind::Sideways));
        // Past 60 deg, the larger of the two wins.
        assert_eq!(
            fall_kind(heading * Quat::from_rotation_y(deg(-70.0)) * Quat::from_rotation_x(deg(20.0))),
            Some(FallKind::Backward)
        );
        // Within 60 deg of level: the base came down on its legs; at standing height it has not fallen.
        assert_eq!(fall_kind(heading * Quat::from_rotation_y(deg(30.0))), Some(FallKind::Collapsed));
        assert_eq!(fall(&state(heading * Quat::from_rotation_y(deg(30.0)), 0.3)), None);
    }

    #[test]
    fn a_passage_times_the_robots_that_get_past_the_line() {
        use crate::config::{self, RobotConfig};
        use crate::locomotion::trot::{TrotController, TrotParams};
        let robot = config::load::<RobotConfig>(None, &[]).unwrap().value;
        let sim = config::load::<SimConfig>(None, &[]).unwrap().value;
        let model = std::sync::Arc::new(crate::robot::load(&robot).unwrap());
        let setup = EvalSetup { sim: &sim, robot: &robot, model: model.clone(), robots: 1, seed: 0 };
        let trot = TrotController::new(&model, TrotParams::for_sim(&sim));
        let line = |pass_x_m: f32| Stations { near_x_m: pass_x_m - 0.5, centre_x_m: pass_x_m - 0.3, pass_x_m };
        // Flat ground, 0.8 m/s: the line 1 m ahead is passed after about 1 / 0.8 s, level all the way.
        let flat = SceneConfig::default();
        let p = passage(&setup, &trot, &flat, 0.8, 3.0, 0, line(1.0), |_, _| false);
        assert_eq!(p.passed, 1.0, "{p:?}");
        assert!((1.0..2.5).contains(&p.time_to_pass_s), "{p:?}");
        assert!(p.max_tilt_passed_deg < 15.0, "{p:?}");
        // A line it does not reach: nobody passed, so neither figure has robots to average.
        let p = passage(&setup, &trot, &flat, 0.8, 3.0, 0, line(20.0), |_, _| false);
        assert_eq!((p.passed, p.short_of_it, p.time_to_pass_s, p.max_tilt_passed_deg), (0.0, 1.0, 0.0, 0.0), "{p:?}");
    }
}
