//! Many robots stepped in parallel on all cores.
//!
//! Two layouts: `separate` (one rapier world per robot) and `shared` (the robots split into one world
//! per thread, so with one thread all robots share one world). Robots never collide with each other
//! (collision groups), so both simulate the same thing; `lure bench sim --layout` measures which is faster:
//! shared, because rapier solves the thigh and calf joints of 16 or more robots in one world four at a
//! time with SIMD (assets/benchmarks/README.md). Worlds are independent, so with `separate` results do not depend
//! on the thread count; with `shared` they depend on which robots share a world, i.e. on the thread count.

use super::robot::PhysicalParams;
use super::world::SimWorld;
use crate::config::{RobotConfig, SceneConfig, SimConfig};
use crate::robot::RobotModel;
use rayon::prelude::*;
use std::sync::Arc;

/// How robots are spread over rapier worlds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// One world per robot.
    Separate,
    /// One world per thread, holding its share of the robots.
    Shared,
}

/// Spacing of robots sharing a world, m: far enough apart that the broad phase never pairs them.
const SHARED_SPACING_M: f32 = 4.0;

/// A batch of robots in one or more worlds, with a thread pool to step them.
pub struct BatchSim {
    pub worlds: Vec<SimWorld>,
    /// For robot i: (world index, robot index in that world).
    pub index: Vec<(usize, usize)>,
    pool: rayon::ThreadPool,
}

impl BatchSim {
    /// Builds `robots` robots with parameters `params(i)`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        cfg: &SimConfig,
        robot_cfg: &RobotConfig,
        model: Arc<RobotModel>,
        scene: &SceneConfig,
        robots: usize,
        layout: Layout,
        threads: usize,
        params: impl Fn(usize) -> PhysicalParams,
    ) -> anyhow::Result<Self> {
        let threads = threads.max(1);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        let n_worlds = match layout {
            Layout::Separate => robots,
            Layout::Shared => threads.min(robots).max(1),
        };
        let mut worlds: Vec<SimWorld> =
            (0..n_worlds).map(|_| SimWorld::new(cfg, robot_cfg, model.clone(), scene)).collect();
        let mut index = Vec::with_capacity(robots);
        for i in 0..robots {
            let w = i % n_worlds;
            let slot = worlds[w].robots.len();
            let offset = match layout {
                Layout::Separate => [0.0, 0.0],
                Layout::Shared => {
                    let side = ((robots / n_worlds) as f32).sqrt().ceil().max(1.0) as usize;
                    [(slot / side) as f32 * SHARED_SPACING_M, (slot % side) as f32 * SHARED_SPACING_M]
                }
            };
            let pose = worlds[w].spawn_pose(offset);
            let r = worlds[w].add_robot(pose, params(i));
            index.push((w, r));
        }
        Ok(Self { worlds, index, pool })
    }

    pub fn robots(&self) -> usize {
        self.index.len()
    }

    /// Runs `f` on every world in parallel (set targets, step, read state).
    pub fn for_each_world(&mut self, f: impl Fn(usize, &mut SimWorld) + Sync + Send) {
        let worlds = &mut self.worlds;
        self.pool.install(|| worlds.par_iter_mut().enumerate().for_each(|(i, w)| f(i, w)));
    }

    /// Runs `f` on every world with its own slot of `data` (`data.len()` = number of worlds), in parallel.
    pub fn for_each_world_with<T: Send>(&mut self, data: &mut [T], f: impl Fn(&mut SimWorld, &mut T) + Sync + Send) {
        let worlds = &mut self.worlds;
        self.pool.install(|| worlds.par_iter_mut().zip(data.par_iter_mut()).for_each(|(w, d)| f(w, d)));
    }
}
