//! The navigation goal sources (DESIGN "The one loop"): the local expert, the policy, and DAgger's mixture
//! of the two, each a [`GoalSource`] for the closed loop. They share [`EpisodeRobots`]: each robot's view
//! of the episode (its cueing, its perception, its random stream), observed once per navigation step into
//! one batch of rows, with the expert's label for each (what DAgger aggregates). [`LivePolicy`] is the
//! policy driving one robot from live observations (`lure deploy`).

use super::cueing::{Cueing, Timeline};
use super::data::Dataset;
use super::obs::{NavLayout, NavObs, Perception, RobotView, Vocabulary, goal_in_world};
use super::policy::NavPolicy;
use crate::config::NavConfig;
use crate::geom::{Pose, Vec3};
use crate::locomotion::closed_loop::GoalSource;
use crate::rng::Rng;
use crate::sim::SimWorld;

/// The robots of one rollout as the navigation module sees them.
pub struct EpisodeRobots<'a> {
    pub layout: &'a NavLayout,
    pub vocabulary: Vocabulary<'a>,
    pub cfg: &'a NavConfig,
    pub timeline: &'a Timeline,
    pub name: &'a str,
    pub cueing: Vec<Cueing>,
    pub perception: Vec<Perception>,
    /// Each robot's random stream (wording, noise, the mixture's coin, pushes, cueing).
    pub rngs: Vec<Rng>,
    /// The goal each robot was sent last step (the policy's memory input).
    pub last_goal: Vec<Option<Vec3>>,
    /// This step's rows (one per robot, `layout.input_dim()` each), the expert's labels and the poses.
    pub rows: Vec<f32>,
    pub labels: Vec<[f32; 2]>,
    pub poses: Vec<Pose>,
    /// Every observed row with its label, when collecting.
    pub collected: Option<Dataset>,
    row: Vec<f32>,
}

impl<'a> EpisodeRobots<'a> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        layout: &'a NavLayout,
        vocabulary: Vocabulary<'a>,
        cfg: &'a NavConfig,
        timeline: &'a Timeline,
        name: &'a str,
        cueing: Vec<Cueing>,
        perception: Vec<Perception>,
        rngs: Vec<Rng>,
        collect: bool,
    ) -> Self {
        let n = rngs.len();
        Self {
            layout,
            vocabulary,
            cfg,
            timeline,
            name,
            cueing,
            perception,
            rngs,
            last_goal: vec![None; n],
            rows: Vec::with_capacity(n * layout.input_dim()),
            labels: Vec::with_capacity(n),
            poses: Vec::with_capacity(n),
            collected: collect.then(|| Dataset::new(layout.input_dim())),
            row: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.rngs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rngs.is_empty()
    }

    /// Observes every robot in `world`: this step's rows, the expert's labels and the poses.
    pub fn observe(&mut self, world: &SimWorld) -> anyhow::Result<()> {
        self.rows.clear();
        self.labels.clear();
        self.poses.clear();
        for i in 0..self.len() {
            let st = world.state(i);
            let pose = st.world_from_base;
            let Some(cue) = self.cueing[i].current(self.timeline) else {
                anyhow::bail!("episode {} has no goals", self.name)
            };
            let map = world.obstacle_map(i);
            let view = RobotView {
                world_from_base: pose,
                linvel_world: st.base_linvel_world,
                yaw_rate: st.base_angvel_world.z,
                obstacle_map: &map,
                previous_goal_world: self.last_goal[i],
            };
            let r = &mut self.rngs[i];
            self.perception[i].observe(self.layout, self.vocabulary, cue, view, r, &mut self.row);
            self.rows.extend_from_slice(&self.row);
            let label =
                self.timeline.expert_label(self.cueing[i].index, &pose, self.cfg.max_goal_m, self.cfg.expert_path_s);
            if let Some(d) = self.collected.as_mut() {
                d.push(&self.row, label);
            }
            self.labels.push(label);
            self.poses.push(pose);
        }
        Ok(())
    }

    /// Goals in each robot's gravity-aligned frame to world goals in `out` (a non-finite goal: stay put),
    /// remembered as the robots' last goals.
    fn send(&mut self, goals_in_base: &[[f32; 2]], out: &mut [Option<Vec3>]) {
        for ((o, pose), g) in out.iter_mut().zip(&self.poses).zip(goals_in_base) {
            *o = Some(goal_in_world(pose, *g));
        }
        self.last_goal.copy_from_slice(out);
    }
}

/// A navigation goal source: a [`GoalSource`] over the episode's robots.
pub trait NavSource<'a>: GoalSource {
    fn robots(&mut self) -> &mut EpisodeRobots<'a>;
    fn into_robots(self: Box<Self>) -> EpisodeRobots<'a>;
}

/// The local expert (IV-D): each robot's goal is its label, the demonstration's goal ahead of it.
pub struct Expert<'a> {
    pub robots: EpisodeRobots<'a>,
}

impl GoalSource for Expert<'_> {
    fn goals(&mut self, world: &SimWorld, out: &mut [Option<Vec3>]) -> anyhow::Result<()> {
        self.robots.observe(world)?;
        let labels = std::mem::take(&mut self.robots.labels);
        self.robots.send(&labels, out);
        self.robots.labels = labels;
        Ok(())
    }
}

/// The policy: one batched forward pass over every robot's row.
pub struct Policy<'a> {
    pub robots: EpisodeRobots<'a>,
    pub policy: &'a NavPolicy,
}

impl GoalSource for Policy<'_> {
    fn goals(&mut self, world: &SimWorld, out: &mut [Option<Vec3>]) -> anyhow::Result<()> {
        self.robots.observe(world)?;
        let g = self.policy.predict(&self.robots.rows, self.robots.len())?;
        self.robots.send(&g, out);
        Ok(())
    }
}

/// DAgger's mixture: each step, each robot follows the expert with probability `beta`, else the policy.
pub struct DaggerMix<'a> {
    pub robots: EpisodeRobots<'a>,
    pub policy: &'a NavPolicy,
    pub beta: f32,
}

impl GoalSource for DaggerMix<'_> {
    fn goals(&mut self, world: &SimWorld, out: &mut [Option<Vec3>]) -> anyhow::Result<()> {
        self.robots.observe(world)?;
        let mut g = self.policy.predict(&self.robots.rows, self.robots.len())?;
        for (i, gi) in g.iter_mut().enumerate() {
            if self.robots.rngs[i].unit() < self.beta {
                *gi = self.robots.labels[i];
            }
        }
        self.robots.send(&g, out);
        Ok(())
    }
}

macro_rules! nav_source {
    ($($t:ident),+) => {$(
        impl<'a> NavSource<'a> for $t<'a> {
            fn robots(&mut self) -> &mut EpisodeRobots<'a> {
                &mut self.robots
            }
            fn into_robots(self: Box<Self>) -> EpisodeRobots<'a> {
                self.robots
            }
        }
    )+};
}

nav_source!(Expert, Policy, DaggerMix);

/// The policy driving one robot from live observations (`lure deploy`): the same layout and forward pass as
/// the rollouts, the goal it sent remembered as the next observation's previous goal.
pub struct LivePolicy<'a> {
    policy: &'a NavPolicy,
    row: Vec<f32>,
    /// The goal sent last navigation period, world frame (none while standing).
    pub last_goal: Option<Vec3>,
}

impl<'a> LivePolicy<'a> {
    pub fn new(policy: &'a NavPolicy) -> Self {
        Self { policy, row: Vec::new(), last_goal: None }
    }

    /// The goal for `obs` (its previous goal is this source's), world frame.
    pub fn goal(&mut self, obs: NavObs) -> anyhow::Result<Vec3> {
        let obs = NavObs { previous_goal_world: self.last_goal, ..obs };
        self.policy.meta.layout.row(&obs, None, &mut self.row);
        let g = goal_in_world(&obs.world_from_base, self.policy.predict(&self.row, 1)?[0]);
        self.last_goal = Some(g);
        Ok(g)
    }

    /// No command, or "stop": the robot stands, and the next goal has no previous one.
    pub fn stand(&mut self) {
        self.last_goal = None;
    }
}
