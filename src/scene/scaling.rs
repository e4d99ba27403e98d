//! Terrain scaling and distractors (paper IV-C, V-C): a reconstructed scene stretched about an episode's
//! start (uniformly, or tile by tile), and obstacles added away from what the episode needs.

use crate::config::{NavConfig, ObstacleConfig};
use crate::geom::{Pose, Vec3};
use crate::rng::Rng;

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
pub struct Warp {
    about: Pose,
    /// `about`'s inverse: world to the start frame.
    to_local: Pose,
    u: Bands,
    v: Bands,
}

impl Warp {
    /// `scaling` about the pose `about` (the episode's start, yaw only), its bands over the extent of `points`.
    pub fn new(scaling: &TerrainScaling, about: Pose, points: &[Vec3]) -> Self {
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
    pub fn point(&self, p: Vec3) -> Vec3 {
        let l = self.to_local.transform_point(p);
        let w = self.about.transform_point(Vec3::new(self.u.map(l.x), self.v.map(l.y), l.z));
        Vec3::new(w.x, w.y, p.z)
    }

    /// The footprint scale at a point (the geometric mean of its bands' factors).
    pub fn size_at(&self, p: Vec3) -> f32 {
        let l = self.to_local.transform_point(p);
        (self.u.factor_at(l.x) * self.v.factor_at(l.y)).sqrt()
    }

    /// An obstacle moved with the ground and its footprint scaled (its height kept).
    pub fn obstacle(&self, o: &ObstacleConfig) -> ObstacleConfig {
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

/// Up to `cfg.distractors_max` square or circular distractors (training's domain randomisation), each at
/// least `cfg.distractor_clearance_m` beyond its footprint from every point of `keep_clear`, and clear of
/// `obstacles` and of each other.
pub fn distractors(
    cfg: &NavConfig,
    keep_clear: &[Vec3],
    obstacles: &[ObstacleConfig],
    rng: &mut Rng,
) -> Vec<ObstacleConfig> {
    let count = (rng.next_u64() % (cfg.distractors_max as u64 + 1)) as usize;
    let obstacle_at = |o: &ObstacleConfig| {
        let reach = match o {
            ObstacleConfig::Box { size_m, .. } => 0.5 * size_m[0].hypot(size_m[1]),
            ObstacleConfig::Cylinder { radius_m, .. } => *radius_m,
            ObstacleConfig::Tire { outer_radius_m, .. } => *outer_radius_m,
        };
        (o.position(), reach)
    };
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in keep_clear {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let margin = 2.0;
    let mut placed: Vec<ObstacleConfig> = obstacles.to_vec();
    let mut added = Vec::new();
    for _ in 0..count {
        for _try in 0..20 {
            let size = rng.in_range(cfg.distractor_size_m);
            let height = rng.in_range(cfg.distractor_height_m);
            let at = [rng.uniform(lo.x - margin, hi.x + margin), rng.uniform(lo.y - margin, hi.y + margin)];
            let p = Vec3::new(at[0], at[1], 0.0);
            let reach = cfg.distractor_clearance_m + 0.5 * size * std::f32::consts::SQRT_2;
            let near_path = keep_clear.iter().any(|q| (q.truncate() - p.truncate()).length() < reach);
            let near_obstacle = placed.iter().any(|o| {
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
            placed.push(o.clone());
            added.push(o);
            break;
        }
    }
    added
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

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
}
