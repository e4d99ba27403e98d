//! Robots driven through a reconstructed episode in the simulator, by the local expert, the policy, or
//! a mixture: what DAgger rolls out and labels (IV-C) and what the evaluation measures (V-C). The scene
//! can be scaled (terrain scaling, IV-C and V-C): obstacle positions and footprints, goals and the
//! recorded trajectory scale about the episode's start (uniformly, or tile by tile); the person moves with
//! the layout.

use super::cueing::{Cueing, Timeline};
use super::data::Dataset;
use super::policy::{NavLayout, NavPolicy, input_row};
use crate::cli::Setup;
use crate::config::{NavConfig, ObstacleConfig, PlannerConfig, SceneConfig};
use crate::geom::{Pose, Vec3, yaw_frame};
use crate::locomotion::VelocityTracker;
use crate::locomotion::closed_loop::{ClosedLoop, GoalSource};
use crate::rng::Rng;
use crate::scene::{Episode, Scene};
use crate::sim::{PhysicalParams, SimWorld, sample_params};
use std::collections::HashMap;

/// An episode ready to simulate, at one terrain scale.
#[derive(Debug, Clone)]
pub struct NavEpisode {
    pub name: String,
    pub scenario: String,
    pub scale: f32,
    pub terrain: SceneConfig,
    pub obstacles: Vec<(ObstacleConfig, bool)>,
    pub start: Pose,
    pub start_joints: Option<[f32; 12]>,
    pub timeline: Timeline,
    /// The recorded base trajectory, one point per cue.
    pub reference: Vec<Vec3>,
}

/// Terrain scaling (paper IV-C, V-C): the scene stretched about the episode's start, in its start frame
/// (u forward, v left). `Uniform(s)`: every distance times s (the evaluation's five instances). `Tiles`:
/// the episode's extent cut into bands along u and along v, each band stretched by its own factor, so
/// each of the n x n tiles is scaled by its bands' pair of factors and neighbouring tiles still meet
/// (training's randomised spacing between obstacles and goals).
#[derive(Debug, Clone, PartialEq)]
pub enum TerrainScaling {
    Uniform(f32),
    Tiles { u: Vec<f32>, v: Vec<f32> },
}

impl TerrainScaling {
    /// `n` x `n` tiles, each band's factor drawn uniformly from `range`; one tile: one factor for the scene.
    pub fn tiles(n: usize, range: [f32; 2], rng: &mut Rng) -> Self {
        if n <= 1 {
            return TerrainScaling::Uniform(rng.in_range(range));
        }
        let mut draw = || (0..n).map(|_| rng.in_range(range)).collect();
        let u = draw();
        let v = draw();
        TerrainScaling::Tiles { u, v }
    }

    /// A training episode's scaling: with probability `uniform_share` one factor for the whole scene (as the
    /// evaluation's instances), else [`TerrainScaling::tiles`]; each factor drawn uniformly from `range`.
    pub fn draw(n: usize, range: [f32; 2], uniform_share: f32, rng: &mut Rng) -> Self {
        // No draw at 0: the same random sequence as tiles alone.
        let uniform = uniform_share > 0.0 && rng.unit() < uniform_share;
        Self::tiles(if uniform { 1 } else { n }, range, rng)
    }

    /// The mean factor (what a uniform scaling of the same scene would be).
    pub fn mean(&self) -> f32 {
        match self {
            TerrainScaling::Uniform(s) => *s,
            TerrainScaling::Tiles { u, v } => {
                let g = |f: &[f32]| f.iter().sum::<f32>() / f.len().max(1) as f32;
                (g(u) * g(v)).sqrt()
            }
        }
    }
}

/// One axis of a warp: band `k` of `factors` covers [lo + k w, lo + (k + 1) w] (the outer bands reach on
/// to infinity); the position 0 (the start) stays put.
#[derive(Debug, Clone)]
struct Bands {
    lo: f32,
    width: f32,
    factors: Vec<f32>,
}

impl Bands {
    /// The stretched position of `x`: the integral of the bands' factors from 0 to `x`.
    fn map(&self, x: f32) -> f32 {
        let n = self.factors.len();
        self.factors
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let a = if k == 0 { f32::NEG_INFINITY } else { self.lo + k as f32 * self.width };
                let b = if k + 1 == n { f32::INFINITY } else { self.lo + (k + 1) as f32 * self.width };
                f * (x.clamp(a, b) - 0.0f32.clamp(a, b))
            })
            .sum()
    }

    fn factor_at(&self, x: f32) -> f32 {
        let k = ((x - self.lo) / self.width.max(1e-6)).floor().clamp(0.0, (self.factors.len() - 1) as f32) as usize;
        self.factors[k]
    }
}

/// A terrain scaling laid over one episode.
#[derive(Debug, Clone)]
struct Warp {
    about: Pose,
    /// `about`'s inverse: world to the start frame.
    to_local: Pose,
    u: Bands,
    v: Bands,
}

impl Warp {
    fn new(scaling: &TerrainScaling, about: Pose, points: &[Vec3]) -> Self {
        let (fu, fv) = match scaling {
            TerrainScaling::Uniform(s) => (vec![*s], vec![*s]),
            TerrainScaling::Tiles { u, v } => (u.clone(), v.clone()),
        };
        let to_local = about.inverse();
        let local: Vec<Vec3> = points.iter().map(|p| to_local.transform_point(*p)).collect();
        let bands = |f: Vec<f32>, c: fn(&Vec3) -> f32| {
            let lo = local.iter().map(c).fold(0.0f32, f32::min);
            let hi = local.iter().map(c).fold(0.0f32, f32::max);
            let width = ((hi - lo) / f.len().max(1) as f32).max(1e-3);
            Bands { lo, width, factors: if f.is_empty() { vec![1.0] } else { f } }
        };
        Self { about, to_local, u: bands(fu, |p| p.x), v: bands(fv, |p| p.y) }
    }

    /// Where a ground point goes (its height kept).
    fn point(&self, p: Vec3) -> Vec3 {
        let l = self.to_local.transform_point(p);
        let w = self.about.transform_point(Vec3::new(self.u.map(l.x), self.v.map(l.y), l.z));
        Vec3::new(w.x, w.y, p.z)
    }

    /// The footprint scale at a point (the geometric mean of its bands' factors).
    fn size_at(&self, p: Vec3) -> f32 {
        let l = self.to_local.transform_point(p);
        (self.u.factor_at(l.x) * self.v.factor_at(l.y)).sqrt()
    }

    fn obstacle(&self, o: &ObstacleConfig) -> ObstacleConfig {
        let at = |p: [f32; 2]| {
            let q = self.point(Vec3::new(p[0], p[1], 0.0));
            ([q.x, q.y], self.size_at(Vec3::new(p[0], p[1], 0.0)))
        };
        match o {
            ObstacleConfig::Box { position_m, size_m, yaw_rad } => {
                let (p, s) = at(*position_m);
                ObstacleConfig::Box {
                    position_m: p,
                    size_m: [size_m[0] * s, size_m[1] * s, size_m[2]],
                    yaw_rad: *yaw_rad,
                }
            }
            ObstacleConfig::Cylinder { position_m, radius_m, height_m } => {
                let (p, s) = at(*position_m);
                ObstacleConfig::Cylinder { position_m: p, radius_m: radius_m * s, height_m: *height_m }
            }
            ObstacleConfig::Tire { position_m, outer_radius_m, width_m, height_m } => {
                let (p, s) = at(*position_m);
                ObstacleConfig::Tire {
                    position_m: p,
                    outer_radius_m: outer_radius_m * s,
                    width_m: width_m * s,
                    height_m: *height_m,
                }
            }
        }
    }
}

impl NavEpisode {
    /// What the success criterion judges a run against ([`crate::eval::success_reference`]): the recorded
    /// trajectory, or for stop the last target goal.
    pub fn success_reference(&self) -> std::borrow::Cow<'_, [Vec3]> {
        crate::eval::success_reference(&self.scenario, &self.reference, self.timeline.cues.last().map(|c| c.goal))
    }

    pub fn new(scene: &Scene, e: &Episode, scaling: &TerrainScaling, name: String) -> Self {
        let scale = scaling.mean();
        // The extent the tiles cover: the recorded path, the goals, the person and the obstacles.
        let mut extent: Vec<Vec3> = e.trajectory.iter().map(|(_, p)| *p).collect();
        extent.extend(e.goals.iter().map(|(_, g)| *g));
        extent.extend(e.gestures.iter().map(|(_, h)| Vec3::from_array(h.pelvis_m)));
        extent.extend(scene.obstacles.iter().map(|o| {
            let p = o.shape.position();
            Vec3::new(p[0], p[1], 0.0)
        }));
        let warp = Warp::new(scaling, yaw_frame(&e.start_pose), &extent);
        let sp = |p: Vec3| warp.point(p);
        let obstacles: Vec<(ObstacleConfig, bool)> =
            scene.obstacles.iter().map(|o| (warp.obstacle(&o.shape), o.distractor)).collect();
        let about = e.start_pose.translation;
        let terrain = SceneConfig {
            name: format!("{name} x{scale}"),
            obstacles: obstacles.iter().map(|(o, _)| o.clone()).collect(),
            ..scene.terrain.clone()
        };
        let mut timeline = Timeline::from_episode(e);
        // The person moves with the layout, keeping their posture; in go-there, with the spot they point at
        // (the last goal), so that their pointing still meets it in the scaled scene.
        let person_shift =
            (e.scenario == "go-there").then(|| timeline.cues.last().map(|c| sp(c.goal) - c.goal)).flatten();
        for c in &mut timeline.cues {
            c.goal = sp(c.goal);
            c.robot = c.robot.map(sp);
            if let Some(h) = c.human.as_mut() {
                let p = Vec3::from_array(h.pelvis_m);
                let d = person_shift.unwrap_or_else(|| sp(p) - p);
                for k in h.arm_keypoints_mut() {
                    k[0] += d.x;
                    k[1] += d.y;
                }
                h.pelvis_m[0] += d.x;
                h.pelvis_m[1] += d.y;
            }
        }
        // The recorded trajectory, sampled at the cues' times.
        let reference = timeline
            .cues
            .iter()
            .map(|c| {
                let i = e.trajectory.partition_point(|(t, _)| *t <= c.t_ns).saturating_sub(1);
                e.trajectory.get(i).map_or(about, |(_, p)| sp(*p))
            })
            .collect();
        Self {
            name,
            scenario: e.scenario.clone(),
            scale,
            terrain,
            obstacles,
            start: e.start_pose,
            start_joints: e.start_joints_rad,
            timeline,
            reference,
        }
    }

    /// Adds up to `cfg.distractors_max` square or circular distractors (training's domain randomisation),
    /// each at least `cfg.distractor_clearance_m` from the recorded path, the person and the obstacles.
    pub fn add_distractors(&mut self, cfg: &NavConfig, rng: &mut Rng) {
        let count = (rng.next_u64() % (cfg.distractors_max as u64 + 1)) as usize;
        let mut keep_clear: Vec<Vec3> = self.reference.clone();
        keep_clear.push(self.start.translation);
        keep_clear.extend(self.timeline.cues.iter().map(|c| c.goal));
        keep_clear
            .extend(self.timeline.cues.iter().filter_map(|c| c.human.as_ref()).map(|h| Vec3::from_array(h.pelvis_m)));
        let obstacle_at = |o: &ObstacleConfig| {
            let reach = match o {
                ObstacleConfig::Box { size_m, .. } => 0.5 * size_m[0].hypot(size_m[1]),
                ObstacleConfig::Cylinder { radius_m, .. } => *radius_m,
                ObstacleConfig::Tire { outer_radius_m, .. } => *outer_radius_m,
            };
            (o.position(), reach)
        };
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for p in &keep_clear {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let margin = 2.0;
        for _ in 0..count {
            for _try in 0..20 {
                let size = rng.in_range(cfg.distractor_size_m);
                let height = rng.in_range(cfg.distractor_height_m);
                let at = [rng.uniform(lo.x - margin, hi.x + margin), rng.uniform(lo.y - margin, hi.y + margin)];
                let p = Vec3::new(at[0], at[1], 0.0);
                let reach = cfg.distractor_clearance_m + 0.5 * size * std::f32::consts::SQRT_2;
                let near_path = keep_clear.iter().any(|q| (q.truncate() - p.truncate()).length() < reach);
                let near_obstacle = self.obstacles.iter().any(|(o, _)| {
                    let (c, r) = obstacle_at(o);
                    (Vec3::new(c[0], c[1], 0.0) - p).truncate().length() < reach + r
                });
                if near_path || near_obstacle {
                    continue;
                }
                let o = if rng.unit() < 0.5 {
                    let yaw_rad = rng.uniform(-std::f32::consts::PI, std::f32::consts::PI);
                    ObstacleConfig::Box { position_m: at, size_m: [size, size, height], yaw_rad }
                } else {
                    ObstacleConfig::Cylinder { position_m: at, radius_m: 0.5 * size, height_m: height }
                };
                self.terrain.obstacles.push(o.clone());
                self.obstacles.push((o, true));
                break;
            }
        }
    }
}

/// Who drives the robots.
#[derive(Clone, Copy)]
pub enum Driver<'a> {
    Expert,
    Policy(&'a NavPolicy),
    /// DAgger's mixture: each step, each robot follows the expert with probability `beta`, else the policy.
    Mixed {
        policy: &'a NavPolicy,
        beta: f32,
    },
}

/// What rollouts share.
pub struct RolloutSetup<'a> {
    pub setup: &'a Setup,
    pub planner: &'a PlannerConfig,
    pub cfg: &'a NavConfig,
    pub layout: &'a NavLayout,
    pub tracker: &'a (dyn Fn() -> anyhow::Result<Box<dyn VelocityTracker>> + Sync),
    /// Embeddings of every text that can occur (commands and paraphrases).
    pub embeddings: &'a HashMap<String, Vec<f32>>,
    pub paraphrases: &'a crate::interaction::paraphrase::Paraphrases,
}

/// What a rollout returns.
pub struct RolloutOut {
    /// Visited states with the expert's labels (when collecting).
    pub data: Dataset,
    /// Per robot, its base position once per navigation step.
    pub trajectories: Vec<Vec<Vec3>>,
    /// Per robot, whether it touched an obstacle that must not be touched (a tire).
    pub touched_obstacle: Vec<bool>,
    /// Robot-steps in all, and those in which progressive goal cueing held the timeline.
    pub steps: u64,
    pub held_steps: u64,
    /// Cues skipped catching up with robots ahead of the demonstration ([`Cueing::catch_up_s`]).
    pub skipped_cues: u64,
}

struct Goals(Vec<Option<Vec3>>);

impl GoalSource for Goals {
    fn goal(&mut self, _world: &SimWorld, robot: usize) -> Option<Vec3> {
        self.0.get(robot).copied().flatten()
    }
}

/// Options of one rollout.
pub struct RolloutOptions {
    pub robots: usize,
    pub cue_probability: f32,
    /// Augment (keypoint noise, paraphrases, modality dropout, pushes, physical parameters): training.
    pub augment: bool,
    /// Evaluation: every robot after the first gets its physics drawn from the simulator's randomisation
    /// ranges (robot 0 stays nominal, so one robot gives the nominal figure).
    pub vary_robots: bool,
    pub collect: bool,
    /// Steps to keep going once the timeline has ended (holding its last cue).
    pub extra_steps: usize,
    pub seed: u64,
}

/// Drives `opt.robots` robots through `ep`.
pub fn rollout(rs: &RolloutSetup, ep: &NavEpisode, driver: Driver, opt: &RolloutOptions) -> anyhow::Result<RolloutOut> {
    let s = rs.setup;
    let n = opt.robots.max(1);
    let mut rngs: Vec<Rng> = (0..n).map(|i| Rng::fork(opt.seed, i as u64)).collect();
    let mut world = SimWorld::new(&s.sim_cfg, &s.robot_cfg, s.model.clone(), &ep.terrain);
    let nominal = PhysicalParams::nominal(&s.robot_cfg);
    for (k, r) in rngs.iter_mut().enumerate() {
        // Training (and the evaluation's robots after the first): each robot's mass, centre of mass, inertia,
        // friction and motor strength drawn from the simulator's randomisation ranges (configs/sim.toml
        // [randomization]).
        let vary = opt.augment || (opt.vary_robots && k > 0);
        let params = if vary { sample_params(&s.sim_cfg.randomization, &nominal, r) } else { nominal };
        let i = world.add_robot(ep.start, params);
        world.reset_robot_with_joints(i, ep.start, ep.start_joints.as_ref());
    }
    let trackers = (0..n).map(|_| (rs.tracker)()).collect::<anyhow::Result<Vec<_>>>()?;
    let mut lp = ClosedLoop::new(world, trackers, rs.planner.clone());
    let mut cueing: Vec<Cueing> = (0..n)
        .map(|_| {
            Cueing::new(opt.cue_probability, rs.cfg.reach_m)
                .passing(rs.cfg.reach_when_passed)
                .catching_up(rs.cfg.catch_up_s)
        })
        .collect();
    // Per robot and episode: the wording of each command, and which modalities are dropped.
    let mut wording: Vec<HashMap<String, String>> = vec![HashMap::new(); n];
    let drop: Vec<(bool, bool)> = rngs
        .iter_mut()
        .map(|r| {
            let p = if opt.augment { rs.cfg.modality_dropout } else { 0.0 };
            (r.unit() < p, r.unit() < p)
        })
        .collect();
    let mut next_push: Vec<f64> = rngs.iter_mut().map(|r| f64::from(r.exponential(rs.cfg.push_interval_s))).collect();
    let limit = (ep.timeline.len() as f32 * rs.cfg.time_limit_factor).ceil() as usize + opt.extra_steps;
    let mut out = RolloutOut {
        data: Dataset::new(rs.layout.input_dim()),
        trajectories: vec![Vec::new(); n],
        touched_obstacle: vec![false; n],
        steps: 0,
        held_steps: 0,
        skipped_cues: 0,
    };
    let has_tires = ep.obstacles.iter().any(|(o, _)| matches!(o, ObstacleConfig::Tire { .. }));
    let zeros = vec![0.0f32; rs.layout.text_dim];
    let mut done_at: Vec<Option<usize>> = vec![None; n];
    // The goal each robot was sent last step (the policy's memory input).
    let mut last_goal: Vec<Option<Vec3>> = vec![None; n];
    let mut row = Vec::new();
    let mut rows = Vec::with_capacity(n * rs.layout.input_dim());
    for step in 0..limit {
        rows.clear();
        let mut labels = Vec::with_capacity(n);
        let mut poses = Vec::with_capacity(n);
        for i in 0..n {
            let st = lp.world.state(i);
            let pose = st.world_from_base;
            out.trajectories[i].push(pose.translation);
            if has_tires && lp.world.touches_obstacle(i) {
                out.touched_obstacle[i] = true;
            }
            let Some(cue) = cueing[i].current(&ep.timeline) else { anyhow::bail!("episode {} has no goals", ep.name) };
            let text = cue.command.as_deref().map(|c| {
                if opt.augment {
                    let r = &mut rngs[i];
                    wording[i].entry(c.to_string()).or_insert_with(|| rs.paraphrases.draw(c, r).to_string()).clone()
                } else {
                    c.to_string()
                }
            });
            let emb = match (&text, drop[i].1) {
                (Some(t), false) => rs.embeddings.get(t).map_or(zeros.as_slice(), |v| v.as_slice()),
                _ => zeros.as_slice(),
            };
            let human = if drop[i].0 { None } else { cue.human.as_ref() };
            let sigma = if opt.augment { rs.cfg.gesture_noise_m } else { 0.0 };
            let r = &mut rngs[i];
            let mut noise = || sigma * r.normal();
            let map = lp.world.obstacle_map(i);
            input_row(
                rs.layout,
                human,
                Some(&mut noise),
                emb,
                &map,
                &pose,
                st.base_linvel_world,
                st.base_angvel_world.z,
                cue.command_age_s,
                last_goal[i],
                &mut row,
            );
            rows.extend_from_slice(&row);
            let label = ep.timeline.expert_label(cueing[i].index, &pose, rs.cfg.max_goal_m, rs.cfg.expert_path_s);
            if opt.collect {
                out.data.push(&row, label);
            }
            labels.push(label);
            poses.push(pose);
        }
        let goals_in_base: Vec<[f32; 2]> = match driver {
            Driver::Expert => labels.clone(),
            Driver::Policy(p) => p.predict(&rows, n)?,
            Driver::Mixed { policy, beta } => {
                let mut g = policy.predict(&rows, n)?;
                for (i, gi) in g.iter_mut().enumerate() {
                    if rngs[i].unit() < beta {
                        *gi = labels[i];
                    }
                }
                g
            }
        };
        let goals: Vec<Option<Vec3>> = poses
            .iter()
            .zip(&goals_in_base)
            .map(|(pose, g)| {
                let g = if g[0].is_finite() && g[1].is_finite() { *g } else { [0.0, 0.0] };
                Some(yaw_frame(pose).transform_point(Vec3::new(g[0], g[1], 0.0)))
            })
            .collect();
        last_goal.clone_from(&goals);
        if opt.augment {
            let t = lp.world.time_s();
            for i in 0..n {
                if t >= next_push[i] {
                    let r = &mut rngs[i];
                    let a = r.uniform(-std::f32::consts::PI, std::f32::consts::PI);
                    let m = r.uniform(0.0, rs.cfg.push_max_mps);
                    lp.world.push(i, Vec3::new(m * a.cos(), m * a.sin(), 0.0));
                    next_push[i] = t + f64::from(r.exponential(rs.cfg.push_interval_s));
                }
            }
        }
        lp.nav_step(&mut Goals(goals));
        out.steps += n as u64;
        for i in 0..n {
            let pos = lp.world.state(i).world_from_base.translation;
            if cueing[i].advance(&ep.timeline, pos, &mut rngs[i]) && done_at[i].is_none() {
                done_at[i] = Some(step);
            }
        }
        if done_at.iter().all(|d| d.is_some_and(|s| step >= s + opt.extra_steps)) {
            break;
        }
    }
    out.held_steps = cueing.iter().map(|c| c.held_steps).sum();
    out.skipped_cues = cueing.iter().map(|c| c.skipped_cues).sum();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::cueing::Cue;
    use std::f32::consts::FRAC_PI_2;

    /// Where the right arm's ray (shoulder through wrist) meets the ground.
    fn pointed_at(h: &crate::log::HumanMsg) -> Vec3 {
        let (a, b) = (Vec3::from_array(h.right_shoulder_m), Vec3::from_array(h.right_wrist_m));
        a + (b - a) * (a.z / (a.z - b.z))
    }

    #[test]
    fn a_scaled_go_there_scene_keeps_the_person_pointing_at_the_goal() {
        let target = Vec3::new(3.0, 0.0, 0.0);
        let shoulder = Vec3::new(1.0, -1.5, 1.4);
        let along = |k: f32| (shoulder + (target - shoulder) * k).to_array();
        let human = crate::log::HumanMsg {
            left_shoulder_m: [1.0, -1.9, 1.4],
            left_elbow_m: [1.0, -1.9, 1.1],
            left_wrist_m: [1.0, -1.9, 0.85],
            right_shoulder_m: shoulder.to_array(),
            right_elbow_m: along(0.1),
            right_wrist_m: along(0.2),
            pelvis_m: [1.0, -1.7, 0.9],
            yaw_rad: 0.0,
            tracked: true,
        };
        assert!((pointed_at(&human) - target).length() < 1e-4);
        let e = Episode {
            index: 0,
            scenario: "go-there".into(),
            start_ns: 0,
            end_ns: 2_000_000_000,
            start_pose: Pose::IDENTITY,
            start_joints_rad: None,
            commands: vec![(0, "go there".into())],
            gestures: vec![(0, human)],
            goals: vec![(0, Vec3::new(0.5, 0.0, 0.0)), (1_000_000_000, target)],
            trajectory: vec![(0, Vec3::ZERO), (1_000_000_000, target)],
            states: Vec::new(),
        };
        let scene = Scene {
            subject: "1".into(),
            terrain: SceneConfig::default(),
            obstacles: Vec::new(),
            episodes: vec![e.clone()],
        };
        for s in [0.8f32, 1.0, 1.25] {
            let ep = NavEpisode::new(&scene, &e, &TerrainScaling::Uniform(s), "t".into());
            let last = ep.timeline.cues.last().unwrap();
            assert!((last.goal - target * s).length() < 1e-4);
            let h = ep.timeline.cues[0].human.as_ref().unwrap();
            assert!((pointed_at(h) - last.goal).length() < 1e-3, "scale {s}: points at {:?}", pointed_at(h));
        }
    }

    #[test]
    fn tile_scaling_stretches_each_band_by_its_factor_and_keeps_the_start() {
        // A start at (1, 2) facing +y: u runs along world +y, v along world -x.
        let about = Pose::from_parts(Vec3::new(1.0, 2.0, 0.3), crate::geom::Quat::from_rotation_z(FRAC_PI_2));
        let extent =
            [Vec3::new(1.0, 2.0, 0.0), Vec3::new(1.0, 8.0, 0.0), Vec3::new(-2.0, 2.0, 0.0), Vec3::new(1.0, 2.0, 0.0)];
        // Uniform: every distance times s about the start.
        let w = Warp::new(&TerrainScaling::Uniform(0.8), about, &extent);
        let p = Vec3::new(3.0, 5.0, 0.4);
        let q = w.point(p);
        assert!((q - Vec3::new(1.0 + 0.8 * 2.0, 2.0 + 0.8 * 3.0, 0.4)).length() < 1e-5, "{q:?}");
        // Tiles: u spans 0..6 m (bands of 2 m), v spans 0..3 m (bands of 1 m).
        let tiles = TerrainScaling::Tiles { u: vec![0.8, 1.2, 1.0], v: vec![1.25, 0.75, 1.0] };
        let w = Warp::new(&tiles, about, &extent);
        assert!((w.point(about.translation) - about.translation).length() < 1e-5, "the start stays");
        let along = |u: f32| w.point(Vec3::new(1.0, 2.0 + u, 0.0)).y - 2.0;
        assert!((along(2.0) - 1.6).abs() < 1e-5 && (along(4.0) - 4.0).abs() < 1e-5 && (along(7.0) - 7.0).abs() < 1e-5);
        // Behind the start: the first band's factor reaches on.
        assert!((along(-1.0) + 0.8).abs() < 1e-5);
        // Across (v = left of the heading = world -x): band 1 (1..2 m) is squeezed by 0.75.
        let across = |v: f32| 1.0 - w.point(Vec3::new(1.0 - v, 2.0, 0.0)).x;
        assert!((across(1.0) - 1.25).abs() < 1e-5 && (across(2.0) - 2.0).abs() < 1e-5);
        // Continuous and increasing across band edges; footprints follow the local pair of factors.
        let mut last = f32::MIN;
        for k in 0..200 {
            let a = along(-2.0 + 0.05 * k as f32);
            assert!(a > last);
            last = a;
        }
        assert!((w.size_at(Vec3::new(1.0, 3.0, 0.0)) - (0.8f32 * 1.25).sqrt()).abs() < 1e-5);
        // One tile: one factor for the whole scene.
        assert!(matches!(TerrainScaling::tiles(1, [0.75, 1.25], &mut Rng::seed(4)), TerrainScaling::Uniform(_)));
        // Drawn tiles take their factors from the range.
        match TerrainScaling::tiles(3, [0.75, 1.25], &mut Rng::seed(4)) {
            TerrainScaling::Tiles { u, v } => {
                assert!(u.len() == 3 && v.len() == 3);
                assert!(u.iter().chain(&v).all(|f| (0.75..=1.25).contains(f)));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_share_of_training_scenes_is_scaled_by_one_factor() {
        let mut rng = Rng::seed(9);
        let drawn: Vec<TerrainScaling> =
            (0..2000).map(|_| TerrainScaling::draw(3, [0.75, 1.25], 0.5, &mut rng)).collect();
        let uniform: Vec<f32> = drawn
            .iter()
            .filter_map(|s| match s {
                TerrainScaling::Uniform(f) => Some(*f),
                _ => None,
            })
            .collect();
        let share = uniform.len() as f32 / drawn.len() as f32;
        assert!((share - 0.5).abs() < 0.05, "share {share}");
        assert!(uniform.iter().all(|f| (0.75..=1.25).contains(f)));
        // The whole range is drawn: a tenth of the uniform scenes at or below the evaluation's 0.8.
        let low = uniform.iter().filter(|f| **f <= 0.8).count() as f32 / uniform.len() as f32;
        assert!((low - 0.1).abs() < 0.04, "{low}");
        // The extremes: 0 and 1 give only tiles, only single factors.
        assert!(
            (0..50)
                .all(|_| !matches!(TerrainScaling::draw(3, [0.75, 1.25], 0.0, &mut rng), TerrainScaling::Uniform(_)))
        );
        assert!(
            (0..50).all(|_| matches!(TerrainScaling::draw(3, [0.75, 1.25], 1.0, &mut rng), TerrainScaling::Uniform(_)))
        );
    }

    #[test]
    fn distractors_keep_clear_of_the_path_and_the_obstacles() {
        let cue = |x: f32| Cue {
            t_ns: 0,
            goal: Vec3::new(x, 0.0, 0.0),
            human: None,
            command: None,
            command_age_s: 0.0,
            robot: None,
        };
        let obstacle = ObstacleConfig::Box { position_m: [2.0, 1.5], size_m: [0.4, 0.4, 0.2], yaw_rad: 0.0 };
        let base = NavEpisode {
            name: "t".into(),
            scenario: "go-there".into(),
            scale: 1.0,
            terrain: SceneConfig { obstacles: vec![obstacle.clone()], ..SceneConfig::default() },
            obstacles: vec![(obstacle, false)],
            start: Pose::IDENTITY,
            start_joints: None,
            timeline: Timeline { cues: (0..5).map(|k| cue(k as f32)).collect() },
            reference: (0..5).map(|k| Vec3::new(k as f32, 0.0, 0.0)).collect(),
        };
        let cfg = NavConfig { distractors_max: 3, ..NavConfig::default() };
        let mut added = 0;
        for seed in 0..50 {
            let mut ep = base.clone();
            ep.add_distractors(&cfg, &mut Rng::seed(seed));
            let new = &ep.obstacles[1..];
            assert!(new.len() <= 3 && new.iter().all(|(_, d)| *d));
            assert_eq!(ep.terrain.obstacles.len(), ep.obstacles.len());
            for (o, _) in new {
                let (at, half) = match o {
                    ObstacleConfig::Box { position_m, size_m, .. } => (*position_m, 0.5 * size_m[0]),
                    ObstacleConfig::Cylinder { position_m, radius_m, .. } => (*position_m, *radius_m),
                    ObstacleConfig::Tire { .. } => panic!("distractors are squares and circles"),
                };
                // Clear of the recorded path's points by the clearance beyond its footprint.
                let to_path = (0..5).map(|k| (at[0] - k as f32).hypot(at[1])).fold(f32::MAX, f32::min);
                assert!(to_path >= cfg.distractor_clearance_m + half - 1e-4, "{o:?} {to_path}");
                assert!((at[0] - 2.0).hypot(at[1] - 1.5) > cfg.distractor_clearance_m, "{o:?} on the box");
            }
            added += new.len();
        }
        assert!(added > 50, "{added} distractors in 50 episodes");
    }
}
