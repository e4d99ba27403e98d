//! Robots driven through a prepared episode ([`NavEpisode`]) in the simulator by a navigation goal source
//! (the local expert, the policy, or DAgger's mixture): what DAgger rolls out and labels (IV-C) and what
//! the evaluation measures (V-C). The loop itself is the closed loop's; this file sets the robots up, applies
//! training's pushes and advances each robot's cueing.

use super::cueing::Cueing;
use super::data::Dataset;
use super::episode::NavEpisode;
use super::obs::{GestureStyle, Modalities, NavLayout, Perception, Vocabulary};
use super::policy::NavPolicy;
use super::source::{DaggerMix, EpisodeRobots, Expert, NavSource, Policy};
use crate::config::{NavConfig, ObstacleConfig, PlannerConfig};
use crate::geom::Vec3;
use crate::locomotion::VelocityTracker;
use crate::locomotion::closed_loop::ClosedLoop;
use crate::rng::Rng;
use crate::sim::{PhysicalParams, Setup, SimWorld, sample_params};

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

/// A robots' tracker maker: each call gives one robot's tracker.
pub type TrackerMaker = dyn Fn() -> anyhow::Result<Box<dyn VelocityTracker>> + Sync;

/// What rollouts share.
pub struct RolloutSetup<'a> {
    pub setup: &'a Setup,
    pub planner: &'a PlannerConfig,
    pub cfg: &'a NavConfig,
    pub layout: &'a NavLayout,
    pub tracker: &'a TrackerMaker,
    /// Every text that can occur (commands and paraphrases), embedded.
    pub vocabulary: Vocabulary<'a>,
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
    /// The modalities every robot perceives (evaluation's ablation; training masks by its dropout instead).
    pub modalities: Modalities,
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
    let cueing: Vec<Cueing> = (0..n)
        .map(|_| {
            Cueing::new(opt.cue_probability, rs.cfg.reach_m)
                .passing(rs.cfg.reach_when_passed)
                .catching_up(rs.cfg.catch_up_s)
        })
        .collect();
    // Per robot and episode: which modalities are dropped.
    let perception: Vec<Perception> = rngs
        .iter_mut()
        .map(|r| {
            let p = if opt.augment { rs.cfg.modality_dropout } else { 0.0 };
            let (g, t) = opt.modalities.masked();
            let dropped = (r.unit() < p || g, r.unit() < p || t);
            let style = if opt.augment { GestureStyle::draw(rs.cfg, r) } else { GestureStyle::default() };
            Perception::new(opt.augment, rs.cfg.gesture_noise_m, dropped).with_style(style)
        })
        .collect();
    let mut next_push: Vec<f64> = rngs.iter_mut().map(|r| f64::from(r.exponential(rs.cfg.push_interval_s))).collect();
    let robots = EpisodeRobots::new(
        rs.layout,
        rs.vocabulary,
        rs.cfg,
        &ep.timeline,
        &ep.name,
        cueing,
        perception,
        rngs,
        opt.collect,
    );
    let mut source: Box<dyn NavSource + '_> = match driver {
        Driver::Expert => Box::new(Expert { robots }),
        Driver::Policy(policy) => Box::new(Policy { robots, policy }),
        Driver::Mixed { policy, beta } => Box::new(DaggerMix { robots, policy, beta }),
    };
    let limit = (ep.timeline.len() as f32 * rs.cfg.time_limit_factor).ceil() as usize + opt.extra_steps;
    let mut trajectories = vec![Vec::new(); n];
    let mut touched_obstacle = vec![false; n];
    let mut steps = 0u64;
    let has_tires = ep.obstacles.iter().any(|(o, _)| matches!(o, ObstacleConfig::Tire { .. }));
    let mut done_at: Vec<Option<usize>> = vec![None; n];
    // Per robot, several arrays at once (pushes, rngs, cueing, done_at): indexed loops.
    #[allow(clippy::needless_range_loop)]
    for step in 0..limit {
        for i in 0..n {
            trajectories[i].push(lp.world.state(i).world_from_base.translation);
            if has_tires && lp.world.touches_obstacle(i) {
                touched_obstacle[i] = true;
            }
        }
        lp.ask(source.as_mut())?;
        let robots = source.robots();
        if opt.augment {
            let t = lp.world.time_s();
            for i in 0..n {
                if t >= next_push[i] {
                    let r = &mut robots.rngs[i];
                    let a = r.uniform(-std::f32::consts::PI, std::f32::consts::PI);
                    let m = r.uniform(0.0, rs.cfg.push_max_mps);
                    lp.world.push(i, Vec3::new(m * a.cos(), m * a.sin(), 0.0));
                    next_push[i] = t + f64::from(r.exponential(rs.cfg.push_interval_s));
                }
            }
        }
        lp.nav_period();
        steps += n as u64;
        for i in 0..n {
            let pos = lp.world.state(i).world_from_base.translation;
            if robots.cueing[i].advance(&ep.timeline, pos, &mut robots.rngs[i]) && done_at[i].is_none() {
                done_at[i] = Some(step);
            }
        }
        if done_at.iter().all(|d| d.is_some_and(|s| step >= s + opt.extra_steps)) {
            break;
        }
    }
    let robots = source.into_robots();
    Ok(RolloutOut {
        data: robots.collected.unwrap_or_else(|| Dataset::new(rs.layout.input_dim())),
        trajectories,
        touched_obstacle,
        steps,
        held_steps: robots.cueing.iter().map(|c| c.held_steps).sum(),
        skipped_cues: robots.cueing.iter().map(|c| c.skipped_cues).sum(),
    })
}
