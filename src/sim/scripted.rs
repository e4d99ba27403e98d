//! Runs the scripted stand-then-trot pattern on a [`BatchSim`], the workload of `lure sim` and
//! `lure bench sim`, optionally gathering per-robot statistics.

use super::SimWorld;
use super::batch::BatchSim;
use super::pattern;
use super::robot::NUM_FEET;
use crate::geom::{Vec3, tilt};
use serde::Serialize;

/// Physics steps per pattern update: targets change at 50 Hz (`locomotion::rollout::DECIMATION`, a
/// tracker's control period, is this).
pub const DECIMATION: u64 = 4;

/// What happened to one robot during a scripted run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RunStats {
    pub start_xy_m: [f32; 2],
    pub final_xy_m: [f32; 2],
    pub distance_moved_m: f32,
    pub final_base_height_m: f32,
    pub mean_base_height_m: f32,
    pub min_base_height_m: f32,
    pub max_tilt_deg: f32,
    pub final_tilt_deg: f32,
    /// Over the second half of the run: base height range (max - min), m, and largest tilt, deg.
    pub late_height_range_m: f32,
    pub late_max_tilt_deg: f32,
    #[serde(skip)]
    late_height_min_max: Option<(f32, f32)>,
    /// Share of samples each foot (FL, FR, RL, RR) touched the ground.
    pub foot_contact_share: [f32; NUM_FEET],
    /// Samples with a trunk, thigh or calf collider touching the terrain.
    pub body_contact_samples: u64,
    /// Largest joint position beyond its URDF limit, rad (0 when within).
    pub max_limit_excess_rad: f32,
    /// Largest distance between the two anchors of any joint, m.
    pub max_joint_separation_m: f32,
    /// Samples taken (one per pattern update).
    pub samples: u64,
    pub all_finite: bool,
}

/// Called at every pattern update (50 Hz) with a world, after its targets are set.
pub type Observer<'a> = &'a (dyn Fn(&super::SimWorld) + Sync);

/// Runs the pattern for `seconds` on every robot. With `record`, samples state at every pattern update;
/// `observe`, if given, sees every world at every pattern update (to log it).
pub fn run(batch: &mut BatchSim, seconds: f32, record: bool, observe: Option<Observer>) -> Vec<RunStats> {
    let mut stats: Vec<Vec<RunStats>> = vec![Vec::new(); batch.worlds.len()];
    batch.for_each_world_with(&mut stats, |w, st| {
        let pat = w.config().pattern.clone();
        let mut pattern = |w: &mut SimWorld, i: usize, t: f32| {
            let q = pattern::targets(&pat, w.robots[i].default_joint_pos(), t);
            w.set_targets(i, &q);
        };
        *st = run_world(w, seconds, record, observe, &mut pattern);
    });
    // Robot order: the batch's index.
    batch.index.iter().map(|&(w, r)| stats[w][r].clone()).collect()
}

/// Runs one world for `seconds`, `drive` setting each robot's joint targets at every 50 Hz update (it gets
/// the world, the robot and the time in s): the pattern, or a velocity tracker (`lure sim --tracker`). With
/// `record`, each robot's statistics (all default without); `observe` sees the world at every update.
pub fn run_world(
    w: &mut SimWorld,
    seconds: f32,
    record: bool,
    observe: Option<Observer>,
    drive: &mut dyn FnMut(&mut SimWorld, usize, f32),
) -> Vec<RunStats> {
    let steps = (seconds / w.dt_s()).round() as u64;
    let mut st = vec![RunStats::default(); w.robots.len()];
    if record {
        for (i, s) in st.iter_mut().enumerate() {
            let p = w.state(i).world_from_base.translation;
            s.start_xy_m = [p.x, p.y];
            s.min_base_height_m = f32::INFINITY;
            s.all_finite = true;
        }
    }
    for k in 0..steps {
        if k % DECIMATION == 0 {
            let t = w.time_s() as f32;
            for (i, stats) in st.iter_mut().enumerate() {
                drive(w, i, t);
                if record {
                    sample(w, i, stats, k >= steps / 2);
                }
            }
            if let Some(f) = observe {
                f(w);
            }
        }
        w.step();
    }
    if record {
        for (i, s) in st.iter_mut().enumerate() {
            let p = w.state(i).world_from_base.translation;
            s.final_xy_m = [p.x, p.y];
            s.final_base_height_m = p.z;
            s.final_tilt_deg = tilt(w.state(i).world_from_base.rotation).to_degrees();
            s.distance_moved_m = (Vec3::new(p.x, p.y, 0.0) - Vec3::new(s.start_xy_m[0], s.start_xy_m[1], 0.0)).length();
            let n = s.samples.max(1) as f32;
            s.mean_base_height_m /= n;
            for c in &mut s.foot_contact_share {
                *c /= n;
            }
        }
    }
    st
}

fn sample(w: &super::SimWorld, i: usize, s: &mut RunStats, late: bool) {
    let st = w.state(i);
    let z = st.world_from_base.translation.z;
    if late {
        let (lo, hi) = s.late_height_min_max.map_or((z, z), |(lo, hi)| (lo.min(z), hi.max(z)));
        s.late_height_min_max = Some((lo, hi));
        s.late_height_range_m = hi - lo;
        s.late_max_tilt_deg = s.late_max_tilt_deg.max(tilt(st.world_from_base.rotation).to_degrees());
    }
    s.samples += 1;
    s.mean_base_height_m += z;
    s.min_base_height_m = s.min_base_height_m.min(z);
    s.max_tilt_deg = s.max_tilt_deg.max(tilt(st.world_from_base.rotation).to_degrees());
    for (c, on) in s.foot_contact_share.iter_mut().zip(w.foot_contacts(i)) {
        *c += f32::from(u8::from(on));
    }
    if w.body_collisions(i) > 0 {
        s.body_contact_samples += 1;
    }
    let model = w.robots[i].model();
    for (j, q) in model.joints.iter().zip(st.joint_pos_rad) {
        let excess = (j.lower_rad - q).max(q - j.upper_rad).max(0.0);
        s.max_limit_excess_rad = s.max_limit_excess_rad.max(excess);
    }
    s.max_joint_separation_m = s.max_joint_separation_m.max(w.robots[i].max_joint_separation_m(&w.physics));
    let finite = st.world_from_base.translation.is_finite()
        && st.joint_pos_rad.iter().chain(&st.joint_vel_radps).all(|x| x.is_finite());
    s.all_finite &= finite;
}
