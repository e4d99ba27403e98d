//! Replaying an episode's interaction to a robot in training (paper IV-C, IV-D): the timeline of the
//! recorded target goals g*(t) with the gestures and commands in force at each, the local expert that
//! labels a visited state with the goal toward g*(t) in the robot frame, and progressive goal cueing,
//! which holds the timeline while the robot is still on its way to the current goal.

use crate::geom::{Pose, Vec3, point_in_yaw_frame};
use crate::log::HumanMsg;
use crate::rng::Rng;
use crate::scene::Episode;

/// One 10 Hz sample of an episode's interaction.
#[derive(Debug, Clone)]
pub struct Cue {
    pub t_ns: u64,
    /// The target goal g* (world frame, on the ground).
    pub goal: Vec3,
    /// The person's keypoints at this time (the latest sample at or before it).
    pub human: Option<HumanMsg>,
    /// The verbal command in force (the latest at or before this time), if any.
    pub command: Option<String>,
    /// Seconds since that command was given (0 with none): the command's clock.
    pub command_age_s: f32,
    /// Where the demonstration's robot was at this time: the progress a robot must make to move on.
    pub robot: Option<Vec3>,
}

/// An episode as a sequence of cues.
#[derive(Debug, Clone)]
pub struct Timeline {
    pub cues: Vec<Cue>,
}

/// The latest sample at or before `t`, with its time.
fn latest_at<T>(v: &[(u64, T)], t: u64) -> Option<(u64, &T)> {
    let i = v.partition_point(|(ti, _)| *ti <= t);
    i.checked_sub(1).map(|i| (v[i].0, &v[i].1))
}

fn latest<T: Clone>(v: &[(u64, T)], t: u64) -> Option<T> {
    latest_at(v, t).map(|(_, x)| x.clone())
}

impl Timeline {
    /// One cue per recorded goal of `episode`.
    pub fn from_episode(episode: &Episode) -> Self {
        let cues = episode
            .goals
            .iter()
            .map(|(t, g)| {
                let said = latest_at(&episode.commands, *t);
                Cue {
                    t_ns: *t,
                    goal: Vec3::new(g.x, g.y, 0.0),
                    human: latest(&episode.gestures, *t),
                    command: said.map(|(_, c)| c.clone()),
                    command_age_s: said.map_or(0.0, |(tc, _)| (*t - tc) as f32 * 1e-9),
                    robot: latest(&episode.trajectory, *t).map(|p| Vec3::new(p.x, p.y, 0.0)),
                }
            })
            .collect();
        Self { cues }
    }

    pub fn len(&self) -> usize {
        self.cues.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cues.is_empty()
    }
}

/// The local expert's label: the goal toward g* in the gravity-aligned robot frame, at most `max_m` away
/// (same direction).
pub fn expert_goal(world_from_base: &Pose, goal_world: Vec3, max_m: f32) -> [f32; 2] {
    let g = Vec3::new(goal_world.x, goal_world.y, world_from_base.translation.z);
    let d = point_in_yaw_frame(world_from_base, g);
    let (x, y) = (d.x, d.y);
    let n = (x * x + y * y).sqrt();
    if n > max_m && n > 0.0 { [x * max_m / n, y * max_m / n] } else { [x, y] }
}

/// The local expert's label along a path: `path` ends at g*(t). The label points at the spot `max_m` ahead,
/// along the path, of the path's point nearest the robot (g*(t) itself when that is nearer along the path): a
/// robot that lags or drifts is led back onto the way the demonstration went (around a box, between tires)
/// instead of straight at g*(t) across whatever lies between. Clipped to `max_m` like [`expert_goal`], which
/// it equals with a one-point path.
pub fn expert_goal_on_path(world_from_base: &Pose, path: &[Vec3], max_m: f32) -> [f32; 2] {
    let Some(last) = path.last() else { return [0.0, 0.0] };
    let xy = |v: Vec3| Vec3::new(v.x, v.y, 0.0);
    let p = xy(world_from_base.translation);
    // The path's point nearest the robot (the later one of equals: the most progress).
    let (mut best, mut from, mut at) = (f32::INFINITY, 0, xy(path[0]));
    for (j, w) in path.windows(2).enumerate() {
        let (a, b) = (xy(w[0]), xy(w[1]));
        let d = b - a;
        let t = if d.length_squared() > 1e-12 { ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
        let q = a + d * t;
        if q.distance(p) <= best {
            (best, from, at) = (q.distance(p), j, q);
        }
    }
    // Walk `max_m` on along the path.
    let mut left = max_m;
    for b in path[from + 1..].iter().map(|b| xy(*b)) {
        let seg = at.distance(b);
        if seg >= left {
            return expert_goal(world_from_base, at + (b - at) * (left / seg), max_m);
        }
        left -= seg;
        at = b;
    }
    expert_goal(world_from_base, *last, max_m)
}

impl Timeline {
    /// The local expert's label at cue `index` for a robot at `world_from_base`: with `path_s` > 0, along the
    /// path the demonstration's robot took in the last `path_s` seconds, then on to g*(t)
    /// ([`expert_goal_on_path`]); with `path_s` 0, straight toward g*(t) ([`expert_goal`]).
    pub fn expert_label(&self, index: usize, world_from_base: &Pose, max_m: f32, path_s: f32) -> [f32; 2] {
        let Some(cue) = self.cues.get(index.min(self.cues.len().saturating_sub(1))) else { return [0.0, 0.0] };
        if !(path_s > 0.0) {
            return expert_goal(world_from_base, cue.goal, max_m);
        }
        let end = index.min(self.cues.len() - 1);
        let since = cue.t_ns.saturating_sub((f64::from(path_s) * 1e9) as u64);
        let start = self.cues[..=end].partition_point(|c| c.t_ns < since);
        let mut path: Vec<Vec3> = self.cues[start..=end].iter().filter_map(|c| c.robot).collect();
        path.push(cue.goal);
        expert_goal_on_path(world_from_base, &path, max_m)
    }
}

/// Where a robot is in its timeline, and how it advances.
#[derive(Debug, Clone)]
pub struct Cueing {
    /// The current cue.
    pub index: usize,
    /// Probability per step of holding the cue while the goal is not reached (paper: 0.5; 0: the clock).
    pub probability: f32,
    /// The goal counts as reached within this distance, m.
    pub reach_m: f32,
    /// The goal also counts as reached once the robot is past where the demonstration's robot was, along
    /// the way that robot went on (a robot ahead of the demonstration is not held back).
    pub reach_when_passed: bool,
    /// A robot ahead of the demonstration is caught up with: when cueing applies, the timeline jumps to the
    /// cue, among the next this many seconds', where the demonstration's robot was nearest it (0: never).
    pub catch_up_s: f32,
    /// Steps the cue was held.
    pub held_steps: u64,
    /// Cues skipped catching up.
    pub skipped_cues: u64,
}

/// How far the demonstration's robot must have gone on from a cue for its direction of travel to count, m.
const HEADING_MIN_M: f32 = 0.05;

/// Catching up, a later cue is taken only when the demonstration's robot was nearer the robot there than at
/// every earlier cue by more than this, m: along a stretch where it stood, the first cue it stood there.
const CATCH_UP_TOLERANCE_M: f32 = 0.05;

impl Cueing {
    pub fn new(probability: f32, reach_m: f32) -> Self {
        Self {
            index: 0,
            probability,
            reach_m,
            reach_when_passed: false,
            catch_up_s: 0.0,
            held_steps: 0,
            skipped_cues: 0,
        }
    }

    /// [`Cueing::new`], catching up with a robot ahead of the demonstration ([`Cueing::catch_up_s`]).
    pub fn catching_up(mut self, seconds: f32) -> Self {
        self.catch_up_s = seconds.max(0.0);
        self
    }

    /// The cue from `index` on, within [`Cueing::catch_up_s`] of it, where the demonstration's robot was
    /// nearest `robot`: the first within [`CATCH_UP_TOLERANCE_M`] of the nearest.
    fn nearest_ahead(&self, timeline: &Timeline, robot: Vec3) -> usize {
        let Some(from) = timeline.cues.get(self.index) else { return self.index };
        let until = from.t_ns.saturating_add((f64::from(self.catch_up_s) * 1e9) as u64);
        // On the ground: the recorded base heights do not count.
        let dist = |c: &Cue| c.robot.map_or(f32::INFINITY, |at| at.truncate().distance(robot.truncate()));
        let window = || timeline.cues.iter().enumerate().skip(self.index).take_while(|(_, c)| c.t_ns <= until);
        let nearest = window().map(|(_, c)| dist(c)).fold(f32::INFINITY, f32::min);
        window().find(|(_, c)| dist(c) <= nearest + CATCH_UP_TOLERANCE_M).map_or(self.index, |(k, _)| k)
    }

    /// [`Cueing::new`], with a cue also reached once the robot is past it ([`Cueing::reach_when_passed`]).
    pub fn passing(mut self, on: bool) -> Self {
        self.reach_when_passed = on;
        self
    }

    /// Whether `robot` is past where the demonstration's robot was at cue `index`: ahead of it along the
    /// way it went on (to the first later position at least [`HEADING_MIN_M`] away). A demonstration's robot
    /// that stays put has no way on, and nothing is past it.
    fn passed(timeline: &Timeline, index: usize, robot: Vec3) -> bool {
        let Some(at) = timeline.cues.get(index).and_then(|c| c.robot) else { return false };
        let flat = |v: Vec3| Vec3::new(v.x, v.y, 0.0);
        let at = flat(at);
        let on = timeline.cues[index + 1..]
            .iter()
            .filter_map(|c| c.robot)
            .map(flat)
            .find(|p| p.distance(at) >= HEADING_MIN_M);
        on.is_some_and(|next| (flat(robot) - at).dot(next - at) >= 0.0)
    }

    /// One navigation step: with probability `probability`, the cue is held until the robot at `robot`
    /// has made the cue's progress (is within `reach_m` of where the demonstration's robot was then, or with
    /// `reach_when_passed` past it; of the goal when that is not known: the rod leads the robot, so the goal
    /// itself is reached only at the end);
    /// otherwise (and once reached) the timeline moves on by one sample, or, catching up
    /// ([`Cueing::catch_up_s`]) when cueing applies, to the cue past where the demonstration's robot was
    /// nearest the robot. Returns whether it has ended.
    pub fn advance(&mut self, timeline: &Timeline, robot: Vec3, rng: &mut Rng) -> bool {
        let Some(cue) = timeline.cues.get(self.index) else { return true };
        let target = cue.robot.unwrap_or(cue.goal);
        let cue_now = self.probability > 0.0 && rng.unit() < self.probability;
        // Judged only when the cue is drawn (the draw comes first either way, so the sequence is the same).
        let far = || {
            (target - Vec3::new(robot.x, robot.y, 0.0)).truncate().length() > self.reach_m
                && !(self.reach_when_passed && Self::passed(timeline, self.index, robot))
        };
        if cue_now && far() {
            self.held_steps += 1;
        } else if cue_now && self.catch_up_s > 0.0 {
            let next = (self.nearest_ahead(timeline, robot) + 1).max(self.index + 1);
            self.skipped_cues += (next - self.index - 1) as u64;
            self.index = next;
        } else {
            self.index += 1;
        }
        self.index >= timeline.cues.len()
    }

    /// The cue in force (the last one once the timeline has ended).
    pub fn current<'a>(&self, timeline: &'a Timeline) -> Option<&'a Cue> {
        timeline.cues.get(self.index.min(timeline.cues.len().saturating_sub(1)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Quat;

    fn line(n: usize) -> Timeline {
        // Goals 0.1 m apart along x, one per 0.1 s: a robot must move 1 m/s to keep up.
        Timeline {
            cues: (0..n)
                .map(|k| Cue {
                    t_ns: k as u64 * 100_000_000,
                    goal: Vec3::new(0.1 * k as f32, 0.0, 0.0),
                    human: None,
                    command: Some(if k < 5 { "go there".into() } else { "stop".into() }),
                    command_age_s: 0.0,
                    robot: None,
                })
                .collect(),
        }
    }

    #[test]
    fn the_expert_points_at_the_goal_in_the_robot_frame_and_clips() {
        // A robot at (1, 1) facing +y: a goal at (1, 3) is 2 m straight ahead.
        let pose = Pose::from_parts(Vec3::new(1.0, 1.0, 0.3), Quat::from_rotation_z(std::f32::consts::FRAC_PI_2));
        let g = expert_goal(&pose, Vec3::new(1.0, 3.0, 0.0), 10.0);
        assert!((g[0] - 2.0).abs() < 1e-5 && g[1].abs() < 1e-5, "{g:?}");
        // To its right (world +x) is -y in its frame; clipped to 1.5 m.
        let g = expert_goal(&pose, Vec3::new(4.0, 1.0, 0.0), 1.5);
        assert!(g[0].abs() < 1e-5 && (g[1] + 1.5).abs() < 1e-5, "{g:?}");
    }

    #[test]
    fn the_path_expert_follows_the_demonstration_around_a_corner() {
        // The rod went 2 m along +x, then 2 m along +y, one cue per 0.1 m and 0.1 s.
        let mut tl = line(21);
        let corner: Vec<Cue> = (1..=20)
            .map(|k| Cue {
                t_ns: (20 + k) as u64 * 100_000_000,
                goal: Vec3::new(2.0, 0.1 * k as f32, 0.0),
                ..tl.cues[0].clone()
            })
            .collect();
        tl.cues.extend(corner);
        // The demonstration's robot went where the rod went.
        for c in &mut tl.cues {
            c.robot = Some(c.goal);
        }
        let last = tl.cues.len() - 1;
        let at = |x: f32, y: f32| Pose::from_parts(Vec3::new(x, y, 0.3), Quat::IDENTITY);
        // A robot still at the start when g* is at (2, 2): straight at it cuts the corner; along the path, 1.5 m
        // down the first leg.
        let direct = tl.expert_label(last, &at(0.0, 0.0), 1.5, 0.0);
        assert!((direct[0] - direct[1]).abs() < 1e-5, "{direct:?}");
        let along = tl.expert_label(last, &at(0.0, 0.0), 1.5, 10.0);
        assert!((along[0] - 1.5).abs() < 1e-4 && along[1].abs() < 1e-4, "{along:?}");
        // Drifted 1 m off the first leg: toward the path 1.5 m on from its nearest point (1, 0), i.e. (2, 0.5),
        // which is (1, 1.5) away, clipped to 1.5 m.
        let g = tl.expert_label(last, &at(1.0, -1.0), 1.5, 10.0);
        assert!((g[1] / g[0] - 1.5).abs() < 1e-3 && (g[0].hypot(g[1]) - 1.5).abs() < 1e-4, "{g:?}");
        // Near the end of the path: g* itself.
        let g = tl.expert_label(last, &at(2.0, 1.5), 1.5, 10.0);
        assert!(g[0].abs() < 1e-4 && (g[1] - 0.5).abs() < 1e-4, "{g:?}");
        // A window of 1 s holds the second leg's last metre only: from the start, its nearest point is (2, 1),
        // and 1.5 m on is past the end, g* = (2, 2).
        let g = tl.expert_label(last, &at(0.0, 0.0), 1.5, 1.0);
        assert!((g[0] - g[1]).abs() < 1e-4 && (g[0].hypot(g[1]) - 1.5).abs() < 1e-4, "{g:?}");
        let g = tl.expert_label(last, &at(2.0, 0.0), 10.0, 1.0);
        assert!(g[0].abs() < 1e-4 && (g[1] - 2.0).abs() < 1e-4, "{g:?}");
        // One point: the direct expert.
        let one = [tl.cues[3].goal];
        assert_eq!(expert_goal_on_path(&at(0.5, 0.5), &one, 1.5), expert_goal(&at(0.5, 0.5), one[0], 1.5));
        // The path is the recorded robot's, then g*: a rod that led the robot on, then was lowered behind its
        // tip (stop), does not send a robot past where it was lowered.
        let mut stop = line(12);
        for (k, c) in stop.cues.iter_mut().enumerate() {
            c.robot = Some(Vec3::new(0.05 * k as f32, 0.0, 0.0));
        }
        stop.cues[11].goal = Vec3::new(0.5, 0.0, 0.0);
        let g = stop.expert_label(11, &at(0.2, 0.0), 1.5, 10.0);
        assert!((g[0] - 0.3).abs() < 1e-4 && g[1].abs() < 1e-4, "{g:?}");
    }

    #[test]
    fn without_cueing_the_clock_advances_every_step() {
        let tl = line(10);
        let mut c = Cueing::new(0.0, 0.2);
        let mut rng = Rng::seed(1);
        for k in 1..10 {
            assert!(!c.advance(&tl, Vec3::ZERO, &mut rng));
            assert_eq!(c.index, k);
        }
        assert!(c.advance(&tl, Vec3::ZERO, &mut rng));
        assert_eq!(c.current(&tl).unwrap().command.as_deref(), Some("stop"));
    }

    #[test]
    fn full_cueing_waits_for_a_robot_that_does_not_move() {
        let tl = line(10);
        let mut c = Cueing::new(1.0, 0.15);
        let mut rng = Rng::seed(1);
        // The robot stays at the origin: cues 0 and 1 (0.1 m away) are reached, cue 2 (0.2 m) holds forever.
        for _ in 0..50 {
            c.advance(&tl, Vec3::ZERO, &mut rng);
        }
        assert_eq!(c.index, 2);
        assert_eq!(c.held_steps, 48);
        // The robot arrives: the timeline moves on.
        c.advance(&tl, Vec3::new(0.2, 0.0, 0.3), &mut rng);
        assert_eq!(c.index, 3);
    }

    #[test]
    fn cueing_waits_for_the_demonstration_s_progress_not_the_rod() {
        // The rod leads the recorded robot by 0.6 m: a robot where the recording's was moves on, one that
        // lags is held.
        let mut tl = line(10);
        for c in &mut tl.cues {
            c.robot = Some(c.goal - Vec3::new(0.6, 0.0, 0.0));
        }
        let mut rng = Rng::seed(1);
        let mut c = Cueing::new(1.0, 0.15);
        for k in 0..5 {
            c.advance(&tl, Vec3::new(0.1 * k as f32 - 0.6, 0.0, 0.3), &mut rng);
        }
        assert_eq!(c.index, 5, "on the recording's pace: never held");
        for _ in 0..5 {
            c.advance(&tl, Vec3::new(-0.6, 0.0, 0.3), &mut rng);
        }
        assert_eq!(c.index, 5, "stopped: held");
    }

    #[test]
    fn a_robot_past_the_demonstration_is_held_only_without_reach_when_passed() {
        // The recorded robot walks +x at 1 m/s and then stands at x = 0.4; the robot runs 1 m ahead of it.
        let mut tl = line(10);
        for (k, c) in tl.cues.iter_mut().enumerate() {
            c.robot = Some(Vec3::new(0.1 * k.min(4) as f32, 0.0, 0.0));
        }
        let ahead = |k: usize| Vec3::new(0.1 * k as f32 + 1.0, 0.0, 0.3);
        let mut rng = Rng::seed(1);
        let mut held = Cueing::new(1.0, 0.15);
        let mut passing = Cueing::new(1.0, 0.15).passing(true);
        for k in 0..3 {
            held.advance(&tl, ahead(k), &mut rng);
            passing.advance(&tl, ahead(k), &mut rng);
        }
        assert_eq!(held.index, 0, "1 m from where the recording's robot was: held");
        assert_eq!(passing.index, 3, "past it along the way it went: moved on");
        // Where the recorded robot stands still, there is no way on: passing it does not count.
        for _ in 0..5 {
            passing.advance(&tl, ahead(3), &mut rng);
        }
        assert_eq!(passing.index, 4, "held at the standing robot's cue");
        // Beside the way (1 m off to the side, level with it) counts as past; behind it does not.
        let mut side = Cueing::new(1.0, 0.15).passing(true);
        side.advance(&tl, Vec3::new(0.0, 1.0, 0.3), &mut rng);
        assert_eq!(side.index, 1);
        let mut behind = Cueing::new(1.0, 0.15).passing(true);
        behind.advance(&tl, Vec3::new(-1.0, 0.0, 0.3), &mut rng);
        assert_eq!(behind.index, 0);
    }

    #[test]
    fn catching_up_jumps_to_where_the_demonstration_was_nearest_a_robot_ahead() {
        // The recorded robot stands at the origin for 1 s (the command), then walks +x at 0.6 m/s.
        let mut tl = line(40);
        for (k, c) in tl.cues.iter_mut().enumerate() {
            c.robot = Some(Vec3::new(0.06 * k.saturating_sub(10) as f32, 0.0, 0.0));
        }
        let mut rng = Rng::seed(1);
        // At the start, a robot standing where the recording's stood skips none of the command.
        let mut c = Cueing::new(1.0, 0.6).passing(true).catching_up(2.0);
        c.advance(&tl, Vec3::ZERO, &mut rng);
        assert_eq!((c.index, c.skipped_cues), (1, 0));
        // Walking, a robot 0.6 m ahead of the recording's (cue 15 at x = 0.3; it was at 0.9 at cue 25) is
        // caught up with: the next cue is the one after 25.
        c.index = 15;
        c.advance(&tl, Vec3::new(0.9, 0.0, 0.3), &mut rng);
        assert_eq!((c.index, c.skipped_cues), (26, 10));
        // No further than the window, here the end (cue 39, x = 1.74): the timeline has ended.
        assert!(c.advance(&tl, Vec3::new(5.0, 0.0, 0.3), &mut rng));
        assert_eq!((c.index, c.skipped_cues), (40, 23));
        // A robot behind is not moved on by catching up (it is held, as without).
        let mut behind = Cueing::new(1.0, 0.6).passing(true).catching_up(2.0);
        behind.index = 30;
        behind.advance(&tl, Vec3::new(0.0, 0.0, 0.3), &mut rng);
        assert_eq!((behind.index, behind.held_steps), (30, 1));
        // Without catching up, the robot ahead moves on one cue a step.
        let mut plain = Cueing::new(1.0, 0.6).passing(true);
        plain.index = 15;
        plain.advance(&tl, Vec3::new(0.9, 0.0, 0.3), &mut rng);
        assert_eq!(plain.index, 16);
        // Nor when cueing does not apply this step: the clock.
        let mut clock = Cueing::new(0.0, 0.6).passing(true).catching_up(2.0);
        clock.index = 15;
        clock.advance(&tl, Vec3::new(0.9, 0.0, 0.3), &mut rng);
        assert_eq!(clock.index, 16);
    }

    #[test]
    fn half_cueing_holds_about_half_the_steps_of_a_stuck_robot() {
        let tl = line(400);
        let mut c = Cueing::new(0.5, 0.15);
        let mut rng = Rng::seed(3);
        let mut steps = 0;
        while !c.advance(&tl, Vec3::ZERO, &mut rng) {
            steps += 1;
        }
        // Each cue is passed with probability 1/2 per step: about 2 steps per cue.
        let per_cue = steps as f32 / 400.0;
        assert!((1.8..2.2).contains(&per_cue), "{per_cue}");
    }
}
