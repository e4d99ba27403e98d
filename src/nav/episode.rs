//! An episode made ready to simulate: a reconstructed episode at one terrain scaling (the scene, the
//! person and the recorded trajectory stretched together), with its timeline of cues and, in training,
//! distractors.

use super::cueing::Timeline;
use crate::config::{NavConfig, ObstacleConfig, SceneConfig};
use crate::geom::{Pose, Vec3, yaw_frame};
use crate::rng::Rng;
use crate::scenario::Scenario;
use crate::scene::scaling::{TerrainScaling, Warp, distractors};
use crate::scene::{Episode, Scene};

/// An episode ready to simulate, at one terrain scale.
#[derive(Debug, Clone)]
pub struct NavEpisode {
    pub name: String,
    pub scenario: Scenario,
    pub scale: f32,
    pub terrain: SceneConfig,
    pub obstacles: Vec<(ObstacleConfig, bool)>,
    pub start: Pose,
    pub start_joints: Option<[f32; 12]>,
    pub timeline: Timeline,
    /// The recorded base trajectory, one point per cue.
    pub reference: Vec<Vec3>,
}

impl NavEpisode {
    /// What the success criterion judges a run against ([`crate::scenario::success_reference`]): the recorded
    /// trajectory, or for stop the last target goal.
    pub fn success_reference(&self) -> std::borrow::Cow<'_, [Vec3]> {
        crate::scenario::success_reference(self.scenario, &self.reference, self.timeline.cues.last().map(|c| c.goal))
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
            (e.scenario == Scenario::GoThere).then(|| timeline.cues.last().map(|c| sp(c.goal) - c.goal)).flatten();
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
            scenario: e.scenario,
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
        let mut keep_clear: Vec<Vec3> = self.reference.clone();
        keep_clear.push(self.start.translation);
        keep_clear.extend(self.timeline.cues.iter().map(|c| c.goal));
        keep_clear
            .extend(self.timeline.cues.iter().filter_map(|c| c.human.as_ref()).map(|h| Vec3::from_array(h.pelvis_m)));
        let existing: Vec<ObstacleConfig> = self.obstacles.iter().map(|(o, _)| o.clone()).collect();
        for o in distractors(cfg, &keep_clear, &existing, rng) {
            self.terrain.obstacles.push(o.clone());
            self.obstacles.push((o, true));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::cueing::Cue;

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
            scenario: Scenario::GoThere,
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
            scenario: Scenario::GoThere,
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
