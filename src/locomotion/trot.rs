//! A model-based trot controller behind [`VelocityTracker`]: a gait generator (diagonal pairs, 2 Hz),
//! Raibert foot placement with velocity feedback, attitude feedback on the legs' lengths, and leg inverse
//! kinematics from the robot model. It is the gait prior for the learned tracker and a walking controller
//! in its own right; every figure of it comes from `lure eval tracker --tracker trot`.

use super::integral::Integral;
use super::tracker::{TrackerInput, VelocityTracker};
use crate::geom::{Vec3, roll_pitch};
use crate::robot::RobotModel;
use crate::sim::{NUM_FEET, NUM_JOINTS, axis_sample, axis_spacing};

/// Leg phase offsets FL, FR, RL, RR, in periods: a trot.
const PHASE: [f32; NUM_FEET] = [0.0, 0.5, 0.5, 0.0];

/// Tuning of the trot controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrotParams {
    /// Gait period, s (stance half, swing half).
    pub period_s: f32,
    /// Foot height below the hip joint in stance, m.
    pub stance_depth_m: f32,
    /// Swing foot clearance, m.
    pub clearance_m: f32,
    /// Raibert gain on the velocity error, s.
    pub raibert_gain_s: f32,
    /// Leg-length change per rad of roll or pitch times the hip's lever arm (dimensionless).
    pub attitude_gain: f32,
    /// Integral gain on the velocity error, 1/s: the stride grows or shrinks until the trunk moves as asked.
    pub velocity_integral_per_s: f32,
    /// Control period, s.
    pub dt_s: f32,
    /// A swinging foot clears the highest terrain the heightmap shows along its path by this much, m
    /// (0: a fixed `clearance_m` over flat ground, blind to obstacles).
    pub terrain_margin_m: f32,
    /// Each foot's stance height follows the terrain under it (the heightmap): a foot on a box stands that
    /// much higher relative to the hips, less the mean over the four feet, so the trunk stays level and rises
    /// over a step by half of it instead of the front legs folding under it (false: every foot at
    /// `stance_depth_m` below its hip).
    pub follow_terrain: bool,
    /// In a gap (the heightmap shows obstacles on both sides of the path and none on it), each foot lands
    /// this much nearer the centre line, m (0: the stance is as wide everywhere).
    pub gap_narrowing_m: f32,
    /// The heightmap's grid (the simulator's `heightmap`): nearest and farthest sample along x, rightmost
    /// and leftmost along y, m, in the base's heading frame.
    pub scan_x_range_m: [f32; 2],
    pub scan_y_range_m: [f32; 2],
}

impl Default for TrotParams {
    fn default() -> Self {
        Self {
            period_s: 0.2,
            stance_depth_m: 0.28,
            clearance_m: 0.1,
            raibert_gain_s: 0.14,
            attitude_gain: 1.0,
            velocity_integral_per_s: 1.5,
            dt_s: 0.02,
            terrain_margin_m: 0.0,
            follow_terrain: false,
            gap_narrowing_m: 0.0,
            scan_x_range_m: crate::config::GridConfig::default().x_range_m,
            scan_y_range_m: crate::config::GridConfig::default().y_range_m,
        }
    }
}

impl TrotParams {
    /// The defaults, at the control period of `sim` (its dt times the control decimation) and with its
    /// heightmap grid.
    pub fn for_sim(sim: &crate::config::SimConfig) -> Self {
        Self {
            dt_s: sim.dt_s * super::rollout::DECIMATION as f32,
            scan_x_range_m: sim.heightmap.x_range_m,
            scan_y_range_m: sim.heightmap.y_range_m,
            ..Self::default()
        }
    }

    /// The gait prior's parameters as a tracker training config `cfg` sets them (its terrain options).
    pub fn prior(cfg: &crate::config::TrackerTrainConfig, sim: &crate::config::SimConfig) -> Self {
        Self {
            terrain_margin_m: cfg.prior_terrain_margin_m,
            follow_terrain: cfg.prior_follow_terrain,
            gap_narrowing_m: cfg.prior_gap_narrowing_m,
            ..Self::for_sim(sim)
        }
    }
}

/// One leg's geometry, from the robot model.
#[derive(Debug, Clone, Copy)]
struct Leg {
    hip_in_base: Vec3,
    /// Lateral offset of the thigh from the hip axis (signed, + left).
    lateral_m: f32,
    thigh_m: f32,
    calf_m: f32,
}

/// The limit of each velocity-error integral (m/s forward and lateral, rad/s yaw).
const VELOCITY_INTEGRAL_LIMIT: f32 = 0.6;

/// The most a foot's stance height follows the terrain, m (the legs reach 0.16-0.42 m below the hips).
const MAX_TERRAIN_LIFT_M: f32 = 0.12;

/// A gap: obstacles (this much above the ground under the base, m) within `GAP_SIDE_M` of the centre line on
/// both sides, none within `GAP_FREE_M` of it, from `GAP_X_M` behind the base to as far ahead (m).
const GAP_OBSTACLE_M: f32 = 0.05;
const GAP_SIDE_M: f32 = 0.46;
const GAP_FREE_M: f32 = 0.08;
const GAP_X_M: [f32; 2] = [-0.45, 0.7];
/// How fast the stance narrows or widens, m per s (a gap's narrowing in about a stride).
const NARROWING_RATE_MPS: f32 = 0.2;

/// With `follow_terrain`, the gait period near a step is this many times the period (slower swings).
const STEP_PERIOD_FACTOR: f32 = 1.5;
/// ... a step this far ahead of a foot or behind it, m.
const STEP_LOOK_AHEAD_M: f32 = 0.3;
const STEP_LOOK_BEHIND_M: f32 = 0.1;

/// The trot controller.
#[derive(Debug, Clone)]
pub struct TrotController {
    p: TrotParams,
    legs: [Leg; NUM_FEET],
    time_s: f32,
    /// Time the gait was held back, s: with `follow_terrain` the period stretches near steps, so the gait's
    /// clock is `time_s` less this.
    held_back_s: f32,
    walking: bool,
    /// Per leg: where its foot is (stance: moving back with the ground) or lifted from (swing), hip frame.
    foot: [Vec3; NUM_FEET],
    lift_off: [Vec3; NUM_FEET],
    in_swing: [bool; NUM_FEET],
    /// Per leg, the terrain height (world z, m) its foot stands on, or will land on while it swings: the
    /// heightmap's highest sample within half a cell of the landing spot (with `follow_terrain`).
    ground_z: [f32; NUM_FEET],
    /// Integrated forward, lateral and yaw-rate error (m/s, m/s, rad/s) added to the stride's command.
    bias: [Integral; 3],
    /// How much nearer the centre line the feet land now, m (moves towards `gap_narrowing_m` in a gap, 0
    /// elsewhere).
    narrowing_m: f32,
}

impl TrotController {
    pub fn new(model: &RobotModel, p: TrotParams) -> Self {
        let legs = std::array::from_fn(|i| {
            let (hip, thigh, calf) = (&model.joints[3 * i], &model.joints[3 * i + 1], &model.joints[3 * i + 2]);
            let foot_offset = model.bodies[calf.child]
                .colliders
                .iter()
                .find(|c| c.link == model.feet[i].1)
                .map(|c| c.body_from_shape.translation)
                .unwrap_or(Vec3::new(0.0, 0.0, -0.213));
            Leg {
                hip_in_base: hip.parent_from_joint.translation,
                lateral_m: thigh.parent_from_joint.translation.y,
                thigh_m: calf.parent_from_joint.translation.length(),
                calf_m: foot_offset.length(),
            }
        });
        let mut c = Self {
            p,
            legs,
            time_s: 0.0,
            held_back_s: 0.0,
            walking: false,
            foot: [Vec3::ZERO; NUM_FEET],
            lift_off: [Vec3::ZERO; NUM_FEET],
            in_swing: [false; NUM_FEET],
            ground_z: [0.0; NUM_FEET],
            bias: [Integral::new(p.velocity_integral_per_s, VELOCITY_INTEGRAL_LIMIT, p.dt_s); 3],
            narrowing_m: 0.0,
        };
        c.reset();
        c
    }

    /// The learned tracker's gait prior as its training config `cfg` says (None: actions add to standing).
    pub fn prior_for(
        cfg: &crate::config::TrackerTrainConfig,
        sim: &crate::config::SimConfig,
        model: &RobotModel,
    ) -> Option<Self> {
        match cfg.gait_prior {
            crate::config::GaitPrior::None => None,
            crate::config::GaitPrior::Trot => Some(Self::new(model, TrotParams::prior(cfg, sim))),
        }
    }

    /// Whether the heightmap shows a step (more than half the swing clearance) under or just ahead of a foot.
    fn step_ahead(&self, map: &crate::sim::HeightMap) -> bool {
        let p = &self.p;
        let cy = axis_spacing(p.scan_y_range_m, map.ny);
        (0..NUM_FEET).any(|i| {
            let (leg, f) = (&self.legs[i], self.foot[i]);
            let x = leg.hip_in_base.x + f.x;
            terrain_span(p, map, [x - STEP_LOOK_BEHIND_M, x + STEP_LOOK_AHEAD_M], leg.hip_in_base.y + f.y, 0.5 * cy)
                .is_some_and(|(lo, hi)| hi - lo > 0.5 * p.clearance_m)
        })
    }

    /// Whether the heightmap shows a gap: obstacles on both sides of the path near the robot, none on it.
    fn in_gap(&self, map: &crate::sim::HeightMap) -> bool {
        let p = &self.p;
        let (mut left, mut right) = (false, false);
        for ix in
            (0..map.nx).filter(|&ix| (GAP_X_M[0]..=GAP_X_M[1]).contains(&axis_sample(p.scan_x_range_m, map.nx, ix)))
        {
            for iy in 0..map.ny {
                let y = axis_sample(p.scan_y_range_m, map.ny, iy);
                let h = map.heights_m.get(ix * map.ny + iy).copied().unwrap_or(f32::NAN);
                if !(h - map.ground_under_base_m > GAP_OBSTACLE_M) {
                    continue;
                }
                if y.abs() <= GAP_FREE_M {
                    return false;
                }
                if y.abs() <= GAP_SIDE_M {
                    left |= y > 0.0;
                    right |= y < 0.0;
                }
            }
        }
        left && right
    }

    /// Per foot, how much higher than the mean of the four the ground it stands on (or will land on) is, m,
    /// within +-`MAX_TERRAIN_LIFT_M`.
    fn terrain_lift(&self) -> [f32; NUM_FEET] {
        let mean = self.ground_z.iter().sum::<f32>() / NUM_FEET as f32;
        self.ground_z.map(|g| (g - mean).clamp(-MAX_TERRAIN_LIFT_M, MAX_TERRAIN_LIFT_M))
    }

    /// Joint angles (hip, thigh, calf) putting the foot at `foot` relative to the hip joint, base axes.
    fn ik(leg: &Leg, foot: Vec3) -> [f32; 3] {
        let (d, l1, l2) = (leg.lateral_m, leg.thigh_m, leg.calf_m);
        let r2 = foot.y * foot.y + foot.z * foot.z;
        let l = (r2 - d * d).max(1e-6).sqrt();
        let q1 = foot.z.atan2(foot.y) - (-l).atan2(d);
        // In the leg plane: x forward, z' = -l down.
        let (x, z) = (foot.x, -l);
        let reach = (x * x + z * z).sqrt().clamp((l1 - l2).abs() + 1e-3, l1 + l2 - 1e-3);
        let c3 = ((reach * reach - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
        let q3 = -c3.acos();
        let a = (-x).atan2(-z);
        let beta = (l2 * q3.sin()).atan2(l1 + l2 * q3.cos());
        [crate::geom::wrap_angle(q1), a - beta, q3]
    }
}

/// The lowest and highest terrain (world z, m) the heightmap shows within `x` (a range along the heading,
/// m) and `y +- half_width_m` of the base, or None where no sample lies there.
fn terrain_span(
    p: &TrotParams,
    map: &crate::sim::HeightMap,
    x: [f32; 2],
    y: f32,
    half_width_m: f32,
) -> Option<(f32, f32)> {
    let mut span: Option<(f32, f32)> = None;
    for ix in (0..map.nx).filter(|&ix| (x[0]..=x[1]).contains(&axis_sample(p.scan_x_range_m, map.nx, ix))) {
        for iy in (0..map.ny).filter(|&iy| (axis_sample(p.scan_y_range_m, map.ny, iy) - y).abs() <= half_width_m) {
            let h = map.heights_m.get(ix * map.ny + iy).copied().unwrap_or(f32::NAN);
            if h.is_finite() {
                span = Some(span.map_or((h, h), |(lo, hi)| (lo.min(h), hi.max(h))));
            }
        }
    }
    span
}

fn smooth(s: f32) -> f32 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

impl VelocityTracker for TrotController {
    fn name(&self) -> String {
        "trot (model-based)".into()
    }

    fn reset(&mut self) {
        self.time_s = 0.0;
        self.held_back_s = 0.0;
        self.walking = false;
        self.bias.iter_mut().for_each(Integral::reset);
        for (i, leg) in self.legs.iter().enumerate() {
            self.foot[i] = Vec3::new(0.0, leg.lateral_m, -self.p.stance_depth_m);
            self.lift_off[i] = self.foot[i];
            self.in_swing[i] = false;
        }
        self.ground_z = [0.0; NUM_FEET];
        self.narrowing_m = 0.0;
    }

    fn act(&mut self, input: &TrackerInput) -> [f32; NUM_JOINTS] {
        let p = self.p;
        let cmd = input.command;
        let s = input.state;
        if cmd.stand && !self.walking {
            return *input.default_joint_pos_rad;
        }
        self.walking = !cmd.stand || (self.time_s - self.held_back_s) % p.period_s > p.dt_s;
        self.time_s += p.dt_s;
        let near_step = p.follow_terrain && self.step_ahead(input.heightmap);
        if near_step {
            // Near a step, slower swings: the feet have the time to rise over it.
            self.held_back_s += p.dt_s * (1.0 - 1.0 / STEP_PERIOD_FACTOR);
        }
        let (roll, pitch) = roll_pitch(s.world_from_base.rotation);
        let v_meas = s.base_linvel_in_base();
        let (v_cmd, w_cmd) = if cmd.stand { (0.0, 0.0) } else { (cmd.forward_mps, cmd.yaw_rate_radps) };
        let err = Vec3::new(v_cmd - v_meas.x, -v_meas.y, w_cmd - s.base_angvel_in_base().z);
        // The velocity integrals hold near a step (a robot slowed by climbing would overshoot past it).
        let [bx, by, bz]: [f32; 3] =
            std::array::from_fn(|k| if near_step { self.bias[k].value() } else { self.bias[k].add(err[k]) });
        let (v_cmd, w_cmd, v_lat) = (v_cmd + bx, w_cmd + bz, by);
        let t_stance = 0.5 * p.period_s;
        let lift = if p.follow_terrain { self.terrain_lift() } else { [0.0; NUM_FEET] };
        if p.gap_narrowing_m > 0.0 {
            let want = if self.in_gap(input.heightmap) { p.gap_narrowing_m } else { 0.0 };
            let most = NARROWING_RATE_MPS * p.dt_s;
            self.narrowing_m += (want - self.narrowing_m).clamp(-most, most);
        }
        let mut q = [0.0; NUM_JOINTS];
        for (i, leg) in self.legs.iter().enumerate() {
            let y = leg.lateral_m - self.narrowing_m * leg.lateral_m.signum();
            let nominal = Vec3::new(0.0, y, -p.stance_depth_m + lift[i]);
            // Velocity of the ground under this foot, in the base frame, for the commanded motion.
            let r = leg.hip_in_base + nominal;
            let v_des = Vec3::new(v_cmd - w_cmd * r.y, v_lat + w_cmd * r.x, 0.0);
            let step = v_des * t_stance;
            let phase = ((self.time_s - self.held_back_s) / p.period_s + PHASE[i]).fract();
            let mut foot;
            if phase < 0.5 {
                // Stance: the foot stays on the ground, i.e. moves back in the base frame with the commanded
                // motion, starting from where the swing put it down.
                self.in_swing[i] = false;
                self.foot[i] -= v_des * p.dt_s;
                self.foot[i].z = nominal.z;
                foot = self.foot[i];
            } else {
                if !self.in_swing[i] {
                    self.in_swing[i] = true;
                    self.lift_off[i] = self.foot[i];
                }
                let u = (phase - 0.5) / 0.5;
                // Raibert: land half a stride ahead of the neutral point, corrected by the velocity error.
                let err = Vec3::new(v_meas.x - v_des.x, v_meas.y - v_des.y, 0.0);
                let land = nominal + step * 0.5 + err * p.raibert_gain_s;
                let lift = self.lift_off[i];
                foot = lift + (land - lift) * smooth(u);
                if p.follow_terrain {
                    let cx = axis_spacing(p.scan_x_range_m, input.heightmap.nx);
                    let cy = axis_spacing(p.scan_y_range_m, input.heightmap.ny);
                    let (x, y) = (leg.hip_in_base.x + land.x, leg.hip_in_base.y + land.y);
                    if let Some((_, hi)) = terrain_span(&p, input.heightmap, [x - 0.5 * cx, x + 0.5 * cx], y, 0.5 * cy)
                    {
                        self.ground_z[i] = hi;
                    }
                }
                let arc = (std::f32::consts::PI * u).sin();
                foot.z = nominal.z + p.clearance_m * arc;
                if p.terrain_margin_m > 0.0 {
                    // A step along the swing's path, widened by a cell both ways (the grid is coarse: so the
                    // window holds the ground the foot stands on, and an edge just past the landing spot):
                    // rise early to clear the highest terrain by the margin, then come down onto it.
                    let cx = axis_spacing(p.scan_x_range_m, input.heightmap.nx);
                    let cy = axis_spacing(p.scan_y_range_m, input.heightmap.ny);
                    let x0 = leg.hip_in_base.x + lift.x.min(land.x) - cx;
                    let x1 = leg.hip_in_base.x + lift.x.max(land.x) + cx;
                    let span = terrain_span(&p, input.heightmap, [x0, x1], leg.hip_in_base.y + foot.y, 0.5 * cy);
                    if let Some((_, hi)) = span.filter(|(lo, hi)| hi - lo > 0.5 * p.clearance_m) {
                        let hip_z = s.world_from_base.transform_point(leg.hip_in_base).z;
                        let needed = hi + p.terrain_margin_m - hip_z;
                        if needed > nominal.z + p.clearance_m {
                            // Up first, then forward: the foot keeps its lift-off spot for the first 30 %.
                            let fwd = lift + (land - lift) * smooth((u - 0.3) / 0.7);
                            foot = Vec3::new(fwd.x, fwd.y, nominal.z + (needed - nominal.z) * (2.5 * arc).min(1.0));
                        }
                    }
                }
                self.foot[i] = Vec3::new(foot.x, foot.y, nominal.z);
            }
            // Level the trunk: lengthen the legs on the low side.
            foot.z += p.attitude_gain * (roll * leg.hip_in_base.y - pitch * leg.hip_in_base.x);
            let angles = Self::ik(leg, foot);
            q[3 * i..3 * i + 3].copy_from_slice(&angles);
        }
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{self, RobotConfig};
    use crate::geom::Pose;

    #[test]
    fn ik_inverts_forward_kinematics() {
        let cfg = config::load::<RobotConfig>(None, &[]).unwrap().value;
        let model = crate::robot::load(&cfg).unwrap();
        let c = TrotController::new(&model, TrotParams::default());
        for q in [[0.0, 0.9, -1.8], [0.2, 0.6, -1.4], [-0.3, 1.2, -2.2]] {
            let mut all = [0.0; 12];
            for leg in 0..4 {
                all[3 * leg..3 * leg + 3].copy_from_slice(&q);
            }
            let poses = model.forward_kinematics(Pose::IDENTITY, &all);
            for leg in 0..4 {
                let (body, _) = &model.feet[leg];
                let foot = poses[*body].transform_point(Vec3::new(0.0, 0.0, -0.213));
                let rel = foot - c.legs[leg].hip_in_base;
                let got = TrotController::ik(&c.legs[leg], rel);
                for k in 0..3 {
                    assert!((got[k] - q[k]).abs() < 1e-3, "leg {leg} {q:?}: {got:?}");
                }
            }
        }
    }

    /// Each foot's target (world, m) every control period of `steps` periods of trotting at 0.5 m/s over
    /// `heights` (a 12 x 11 scan of the default grid), the base standing level at 0.3 m.
    fn feet_over(p: TrotParams, heights: impl Fn(f32) -> f32, steps: usize) -> Vec<[Vec3; NUM_FEET]> {
        feet_over_map(p, |x, _| heights(x), steps)
    }

    /// `feet_over` with the terrain's height a function of x and y (the base's frame, m).
    fn feet_over_map(p: TrotParams, heights: impl Fn(f32, f32) -> f32, steps: usize) -> Vec<[Vec3; NUM_FEET]> {
        use crate::locomotion::VelocityCommand;
        use crate::sim::{HeightMap, RobotState};
        let cfg = config::load::<RobotConfig>(None, &[]).unwrap().value;
        let model = crate::robot::load(&cfg).unwrap();
        let mut c = TrotController::new(&model, p);
        let (nx, ny) = (12, 11);
        let map = HeightMap {
            nx,
            ny,
            heights_m: (0..nx)
                .flat_map(|ix| {
                    let x = axis_sample(p.scan_x_range_m, nx, ix);
                    (0..ny).map(|iy| heights(x, axis_sample(p.scan_y_range_m, ny, iy))).collect::<Vec<_>>()
                })
                .collect(),
            ground_under_base_m: 0.0,
        };
        let base = Pose::from_parts(Vec3::new(0.0, 0.0, 0.3), crate::geom::Quat::IDENTITY);
        let default = [0.0, 0.9, -1.8].repeat(4).try_into().unwrap();
        let state = RobotState {
            world_from_base: base,
            base_linvel_world: Vec3::new(0.5, 0.0, 0.0),
            base_angvel_world: Vec3::ZERO,
            joint_pos_rad: default,
            joint_vel_radps: [0.0; 12],
        };
        let command = VelocityCommand { forward_mps: 0.5, yaw_rate_radps: 0.0, stand: false };
        let input = TrackerInput {
            state: &state,
            command,
            heightmap: &map,
            foot_contacts: [true; 4],
            default_joint_pos_rad: &default,
        };
        (0..steps)
            .map(|_| {
                let q = c.act(&input);
                let poses = model.forward_kinematics(base, &q);
                std::array::from_fn(|i| poses[model.feet[i].0].transform_point(Vec3::new(0.0, 0.0, -0.213)))
            })
            .collect()
    }

    /// The highest the front-left foot's target gets (world z, m) in 0.6 s of trotting (see `feet_over`).
    fn highest_front_left_foot(p: TrotParams, heights: impl Fn(f32) -> f32) -> f32 {
        feet_over(p, heights, 30).iter().map(|f| f[0].z).fold(f32::MIN, f32::max)
    }

    #[test]
    fn following_the_terrain_raises_the_feet_on_a_step_and_slows_the_swings() {
        let follow = TrotParams { follow_terrain: true, ..TrotParams::default() };
        // Flat ground: the same targets as without.
        let (a, b) = (feet_over(TrotParams::default(), |_| 0.0, 50), feet_over(follow, |_| 0.0, 50));
        for (fa, fb) in a.iter().zip(&b) {
            for i in 0..NUM_FEET {
                assert!((fa[i] - fb[i]).length() < 1e-4, "{fa:?} {fb:?}");
            }
        }
        // A 0.15 m step under the front feet (x > 0.05 m of the base), not the hind ones: once each foot has
        // swung, the front feet stand 0.075 m higher relative to the hips than the mean, the hind ones as
        // much lower (the lowest target of each over the last 0.4 s: a stance).
        let step = |x: f32| if x > 0.05 { 0.15 } else { 0.0 };
        let lowest =
            |f: &[[Vec3; NUM_FEET]], i: usize| f[f.len() - 20..].iter().map(|p| p[i].z).fold(f32::MAX, f32::min);
        let (plain, followed) = (feet_over(TrotParams::default(), step, 60), feet_over(follow, step, 60));
        for (i, want) in [(0, 0.075), (1, 0.075), (2, -0.075), (3, -0.075)] {
            let got = lowest(&followed, i) - lowest(&plain, i);
            assert!((got - want).abs() < 0.01, "foot {i}: {got:+.3} m, want {want:+.3}");
        }
        // ... and the gait slows near the step: fewer swings of the front-left foot in 1.2 s (a swing: its target
        // leaves the lowest height it stands at).
        let swings = |f: &[[Vec3; NUM_FEET]]| {
            let low = f.iter().map(|p| p[0].z).fold(f32::MAX, f32::min);
            f.windows(2).filter(|w| w[0][0].z < low + 1e-3 && w[1][0].z > low + 1e-3).count()
        };
        let (n_plain, n_follow) = (swings(&plain), swings(&followed));
        assert!(n_follow < n_plain, "{n_follow} swings following the terrain, {n_plain} without");
    }

    #[test]
    fn in_a_gap_the_feet_land_nearer_the_centre_line_and_elsewhere_as_wide_as_ever() {
        let p = TrotParams { gap_narrowing_m: 0.04, ..TrotParams::default() };
        // The widest any foot lands (|y| of its lowest targets, a stance) over the last 0.4 s of 1.2 s.
        let widest = |f: &[[Vec3; NUM_FEET]]| {
            f[f.len() - 20..].iter().flat_map(|feet| feet.iter().map(|v| v.y.abs())).fold(0.0, f32::max)
        };
        let flat = widest(&feet_over(TrotParams::default(), |_| 0.0, 60));
        // Two tires' rims 0.2-0.32 m either side of the path, 0.2 m high.
        let gap = |_: f32, y: f32| if (0.2..=0.32).contains(&y.abs()) { 0.2 } else { 0.0 };
        let narrowed = widest(&feet_over_map(p, gap, 60));
        assert!((flat - narrowed - 0.04).abs() < 0.01, "flat {flat:.3} m, in the gap {narrowed:.3} m");
        // Off: the same stance in the gap; a box across the path, or a tire on one side only: no gap.
        assert!((widest(&feet_over_map(TrotParams::default(), gap, 60)) - flat).abs() < 1e-3);
        let across = |x: f32, _: f32| if x > 0.3 { 0.15 } else { 0.0 };
        let one_side = |_: f32, y: f32| if (0.2..=0.32).contains(&y) { 0.2 } else { 0.0 };
        for (name, widest_there) in
            [("box", widest(&feet_over_map(p, across, 60))), ("one tire", widest(&feet_over_map(p, one_side, 60)))]
        {
            assert!((widest_there - flat).abs() < 1e-3, "{name}: {widest_there:.3} m, flat {flat:.3} m");
        }
    }

    #[test]
    fn swing_clears_a_step_the_scan_shows() {
        // A 0.15 m box from 0.2 m ahead of the base, under the front feet's landing spots: their swings
        // reach over it by the margin.
        let p = TrotParams { terrain_margin_m: 0.05, ..TrotParams::default() };
        let boxed = |x: f32| if x > 0.2 { 0.15 } else { 0.0 };
        let flat = highest_front_left_foot(p, |_| 0.0);
        let step = highest_front_left_foot(p, boxed);
        assert!(flat < 0.15, "flat ground: the swing stays at its clearance, apex {flat:.3} m");
        let want = 0.15 + p.terrain_margin_m - 0.01;
        assert!(step >= want, "a box ahead: apex {step:.3} m, expected >= {want:.3}");
        // Blind (no margin): the same swing as on flat ground.
        let blind = highest_front_left_foot(TrotParams { terrain_margin_m: 0.0, ..p }, boxed);
        assert!((blind - flat).abs() < 1e-4, "blind over the box {blind:.3} m, flat {flat:.3} m");
    }
}
