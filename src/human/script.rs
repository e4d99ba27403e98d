//! One synthetic episode: a layout for the scenario, the person's timeline (gesture, command, waiting for
//! the robot, "stop"), the rod handler leading the robot along the scenario's path, and the recording.

use super::Style;
use super::body::{Gesture, keypoints};
use crate::config::{ObstacleConfig, PlannerConfig, SceneConfig, SyntheticConfig};
use crate::geom::{Pose, Quat, Vec3};
use crate::locomotion::VelocityTracker;
use crate::locomotion::closed_loop::{ClosedLoop, GoalSource};
use crate::log::*;
use crate::rng::Rng;
use crate::scenario::{Scenario, success, success_reference};
use crate::sim::Setup;
use crate::sim::{PhysicalParams, SimWorld};
use std::f32::consts::PI;
use std::path::Path;

/// What an episode needs.
pub struct EpisodeSetup<'a> {
    pub setup: &'a Setup,
    pub planner: &'a PlannerConfig,
    /// The rod handler (configs/synthetic.toml).
    pub synthetic: &'a SyntheticConfig,
    pub scenario: Scenario,
    pub subject: &'a str,
    pub style: &'a Style,
    pub seed: u64,
    /// Makes the robot's velocity tracker (the shipped learned tracker, or the trot stand-in).
    pub tracker: &'a dyn Fn() -> anyhow::Result<Box<dyn VelocityTracker>>,
}

/// How a recorded episode went: its length and whether the rod-led robot met the scenario's criterion.
#[derive(Debug, Clone)]
pub struct EpisodeReport {
    pub duration_s: f64,
    pub success: bool,
    pub detail: String,
}

/// Navigation period, s.
const DT: f32 = 0.1;

/// A scenario's layout in the world frame.
struct Plan {
    obstacles: Vec<ObstacleConfig>,
    robot_start: Pose,
    person: Vec3,
    person_yaw: f32,
    gesture: Gesture,
    /// The rod's path (world, ground).
    path: Vec<Vec3>,
    /// Follow me: the person walks with this velocity for this long, the robot kept on side `.2`.
    walk: Option<(Vec3, f32, f32)>,
}

/// Layouts are drawn in a frame with the robot at the origin facing +x, then placed in the world.
fn plan(scenario: Scenario, synthetic: &SyntheticConfig, rng: &mut Rng, spawn_z: f32) -> Plan {
    let side = if rng.unit() < 0.5 { 1.0f32 } else { -1.0 };
    let mut obstacles = Vec::new();
    let p = |x: f32, y: f32| Vec3::new(x, y, 0.0);
    let facing = |from: Vec3, to: Vec3| (to.y - from.y).atan2(to.x - from.x);
    let (person, gesture, path, walk) = match scenario {
        Scenario::GoThere => {
            let (r, th) = (rng.uniform(2.5, 4.0), rng.uniform(-0.8, 0.8));
            let target = p(r * th.cos(), r * th.sin());
            let person = p(rng.uniform(0.8, 1.8), -side * rng.uniform(1.2, 2.0));
            (person, Gesture::Point(target), vec![p(0.0, 0.0), target], None)
        }
        Scenario::ComeHere => {
            let (r, th) = (rng.uniform(3.0, 4.5), rng.uniform(-0.6, 0.6));
            let person = p(r * th.cos(), r * th.sin());
            let stop_at = person * ((r - 0.7) / r);
            (person, Gesture::Neutral, vec![p(0.0, 0.0), stop_at], None)
        }
        Scenario::FollowMe => {
            // The robot starts on the raised hand's side of the person, who walks ahead.
            let person = p(rng.uniform(0.1, 0.4), -side * 0.7);
            let speed = rng.uniform(0.4, 0.6);
            let walk_s = rng.uniform(5.0, 8.0);
            let v = Vec3::new(speed, 0.0, 0.0);
            (person, Gesture::RaiseHand(side), vec![p(0.0, 0.0)], Some((v, walk_s, side)))
        }
        Scenario::ComeAround => {
            let w = rng.uniform(0.8, 1.2);
            let bx = rng.uniform(1.8, 2.4);
            obstacles.push(ObstacleConfig::Box { position_m: [bx, 0.0], size_m: [0.3, w, 0.2], yaw_rad: 0.0 });
            let person = p(bx + rng.uniform(1.8, 2.4), rng.uniform(-0.2, 0.2));
            let lane = side * (0.5 * w + 0.5);
            let path = vec![p(0.0, 0.0), p(bx - 0.8, lane), p(bx + 0.8, lane), person + p(-0.7, 0.0)];
            // The person faces the robot: the robot's left is the person's right.
            (person, Gesture::Sweep(-side), path, None)
        }
        Scenario::JumpOver => {
            let bx = rng.uniform(1.8, 2.4);
            let h = rng.in_range(synthetic.jump_over_box_height_m);
            obstacles.push(ObstacleConfig::Box { position_m: [bx, 0.0], size_m: [0.3, 1.0, h], yaw_rad: 0.0 });
            let person = p(bx + rng.uniform(2.2, 2.8), side * rng.uniform(0.5, 0.9));
            // The handler leads the robot over the box at a run (configs/synthetic.toml rod_lead_m).
            (person, Gesture::WaveOverHead, vec![p(0.0, 0.0), p(bx + 1.4, 0.0)], None)
        }
        Scenario::Zigzag => {
            // Wide enough to weave through at the protocol's smallest scale (0.75): tires 1.7-1.9 m apart
            // with the path 0.7 m off the row left the robot's feet on the tires at s = 0.8 (the expert
            // replaying the demonstrations: 8% success there).
            let spacing = rng.uniform(2.1, 2.4);
            let x0 = rng.uniform(1.8, 2.2);
            let xs: Vec<f32> = (0..3).map(|k| x0 + k as f32 * spacing).collect();
            for x in &xs {
                obstacles.push(ObstacleConfig::Tire {
                    position_m: [*x, 0.0],
                    outer_radius_m: 0.3,
                    width_m: 0.12,
                    height_m: 0.2,
                });
            }
            let mut path = vec![p(0.0, 0.0)];
            for (k, x) in xs.iter().enumerate() {
                let s = if k % 2 == 0 { side } else { -side };
                path.push(p(*x, s * 0.85));
                if k + 1 < xs.len() {
                    path.push(p(x + 0.5 * spacing, 0.0));
                }
            }
            path.push(p(xs[2] + 0.9, 0.0));
            let person = p(xs[2] + rng.uniform(1.5, 2.0), -side * rng.uniform(1.0, 1.4));
            (person, Gesture::ShowDirection(0.0), path, None)
        }
        // stop: the robot is being led straight ahead when the person stops it.
        Scenario::Stop => {
            let person = p(rng.uniform(2.0, 3.0), side * rng.uniform(1.5, 2.2));
            (person, Gesture::BothArmsUp, vec![p(0.0, 0.0), p(6.0, rng.uniform(-0.5, 0.5))], None)
        }
    };
    // Place the layout in the world: a random heading and offset.
    let (yaw0, off) = (rng.uniform(-PI, PI), Vec3::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), 0.0));
    let q = Quat::from_rotation_z(yaw0);
    let place = |v: Vec3| q * v + off;
    let obstacles = obstacles
        .into_iter()
        .map(|o| match o {
            ObstacleConfig::Box { position_m, size_m, yaw_rad } => {
                let c = place(Vec3::new(position_m[0], position_m[1], 0.0));
                ObstacleConfig::Box { position_m: [c.x, c.y], size_m, yaw_rad: yaw_rad + yaw0 }
            }
            ObstacleConfig::Tire { position_m, outer_radius_m, width_m, height_m } => {
                let c = place(Vec3::new(position_m[0], position_m[1], 0.0));
                ObstacleConfig::Tire { position_m: [c.x, c.y], outer_radius_m, width_m, height_m }
            }
            ObstacleConfig::Cylinder { position_m, radius_m, height_m } => {
                let c = place(Vec3::new(position_m[0], position_m[1], 0.0));
                ObstacleConfig::Cylinder { position_m: [c.x, c.y], radius_m, height_m }
            }
        })
        .collect();
    let person_w = place(person);
    let path: Vec<Vec3> = path.into_iter().map(place).collect();
    let robot_start = Pose::from_parts(off + Vec3::new(0.0, 0.0, spawn_z), q);
    let person_yaw = match walk {
        Some(_) => yaw0,
        None => facing(person_w, off),
    };
    let gesture = match gesture {
        Gesture::Point(t) => Gesture::Point(place(t)),
        Gesture::ShowDirection(h) => Gesture::ShowDirection(h + yaw0),
        g => g,
    };
    let walk = walk.map(|(v, s, side)| (q * v, s, side));
    Plan { obstacles, robot_start, person: person_w, person_yaw, gesture, path, walk }
}

/// The rod handler: holds the rod's tip `lookahead` ahead of the robot along the path.
struct Rod {
    path: Vec<Vec3>,
    /// Cumulative arc length at each vertex.
    arc: Vec<f32>,
    progress_m: f32,
    lookahead_m: f32,
}

impl Rod {
    fn new(path: Vec<Vec3>, lookahead_m: f32) -> Self {
        let mut arc = vec![0.0];
        for w in path.windows(2) {
            arc.push(arc.last().copied().unwrap_or(0.0) + (w[1] - w[0]).truncate().length());
        }
        Self { path, arc, progress_m: 0.0, lookahead_m }
    }
    fn length(&self) -> f32 {
        self.arc.last().copied().unwrap_or(0.0)
    }
    fn at(&self, s: f32) -> Vec3 {
        let s = s.clamp(0.0, self.length());
        for k in 0..self.path.len().saturating_sub(1) {
            if s <= self.arc[k + 1] || k + 2 == self.path.len() {
                let seg = (self.arc[k + 1] - self.arc[k]).max(1e-6);
                let t = ((s - self.arc[k]) / seg).clamp(0.0, 1.0);
                return self.path[k].lerp(self.path[k + 1], t);
            }
        }
        self.path.first().copied().unwrap_or(Vec3::ZERO)
    }
    /// Advances the progress to the robot's nearest point on the path ahead (never backwards, at most
    /// a lookahead at a time) and returns the goal.
    fn goal(&mut self, robot: Vec3) -> Vec3 {
        let (mut best, mut best_d) = (self.progress_m, f32::INFINITY);
        let mut s = self.progress_m;
        while s <= (self.progress_m + self.lookahead_m).min(self.length()) {
            let d = (self.at(s) - robot).truncate().length();
            if d < best_d {
                (best, best_d) = (s, d);
            }
            s += 0.05;
        }
        self.progress_m = best;
        self.at(best + self.lookahead_m)
    }
    fn end(&self) -> Vec3 {
        self.path.last().copied().unwrap_or(Vec3::ZERO)
    }
}

/// The goal source of the loop: whatever the rod handler holds this period.
/// The rod handler as the robot's goal source: leads it along the scenario's path (or, in follow me, holds the
/// rod beside the walking person) and, once the person says stop, lowers the rod where the robot is.
struct RodHandler {
    rod: Rod,
    /// Follow me: the person's velocity, how long they walk and their raised hand's side.
    walk: Option<(Vec3, f32, f32)>,
    beside_m: f32,
    behind_m: f32,
    /// Where the rod's tip is held (the robot's goal).
    held: Option<Vec3>,
    lowered: bool,
    /// The path the handler meant: the planned one, and in follow me each point the rod was held at.
    reference: Vec<Vec3>,
}

impl RodHandler {
    /// One navigation period of leading: the robot at `robot`, the person at `person`.
    fn lead(&mut self, robot: Vec3, person: Vec3) {
        self.held = Some(match self.walk {
            Some((v, _, side)) => {
                let heading = v.truncate().normalize_or_zero();
                let left = Vec3::new(-heading.y, heading.x, 0.0);
                let target =
                    person + left * (self.beside_m * side) - Vec3::new(heading.x, heading.y, 0.0) * self.behind_m;
                self.reference.push(target);
                target
            }
            None => self.rod.goal(robot),
        });
    }

    /// Lowers the rod where the robot is (once).
    fn lower(&mut self, robot: Vec3) {
        if !self.lowered {
            self.lowered = true;
            self.held = Some(robot);
        }
    }
}

impl GoalSource for RodHandler {
    fn goals(&mut self, _world: &SimWorld, out: &mut [Option<Vec3>]) -> anyhow::Result<()> {
        out.fill(self.held);
        Ok(())
    }
}

/// The person's phases.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Idle,
    Commanding,
    Leading,
    Stopping,
}

/// Plays and records one episode of `s.scenario` to `path`.
pub fn record_episode(s: &EpisodeSetup, path: &Path) -> anyhow::Result<EpisodeReport> {
    let cfg = s.synthetic;
    // Follow me's rod follows the walking person, not a path (no lead).
    let lead_m = super::rod_lead_m(&cfg.rod_lead_m, s.scenario);
    let mut rng = Rng::fork(s.seed, 77);
    let setup = s.setup;
    let plan = plan(s.scenario, s.synthetic, &mut rng, setup.robot_cfg.spawn.base_height_m);
    let style = s.style;
    let terrain = SceneConfig {
        name: format!("synthetic {}", s.scenario),
        obstacles: plan.obstacles.clone(),
        ..SceneConfig::default()
    };
    let mut world = SimWorld::new(&setup.sim_cfg, &setup.robot_cfg, setup.model.clone(), &terrain);
    world.add_robot(plan.robot_start, PhysicalParams::nominal(&setup.robot_cfg));
    let tracker = (s.tracker)()?;
    let tracker_name = tracker.name();
    let mut lp = ClosedLoop::new(world, vec![tracker], s.planner.clone());

    let info = SessionInfo::new(
        SessionSource::Synthetic,
        s.subject,
        vec![s.scenario.name().to_string()],
        &setup.model.name,
        &setup.robot_cfg.joint_names,
        format!("lure collect --synthetic, seed {}, tracker {tracker_name}", s.seed),
    );
    let mut w = LogWriter::create(path, &info, 0, WriterOptions::default())?;
    let obstacles = ObstaclesMsg {
        obstacles: plan
            .obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| ObstacleMsg { id: i as u32, distractor: false, shape: o.clone() })
            .collect(),
    };
    w.obstacles(0, &obstacles)?;
    w.marker(0, &MarkerMsg { kind: MarkerKind::ScenarioStart, scenario: s.scenario.name().to_string(), episode: 0 })?;

    let ns = |t: f32| (f64::from(t) * 1e9).round() as u64;
    let t_gesture = rng.uniform(0.6, 1.4);
    let say = |w: &mut LogWriter, start: f32, text: &str| -> anyhow::Result<f32> {
        let end = start + style.speech_s * (text.split_whitespace().count() as f32 / 2.0).clamp(0.6, 1.5);
        let v = VerbalMsg {
            text: text.into(),
            start_ns: ns(start),
            end_ns: ns(end),
            source: VerbalSource::Synthetic,
            confidence: 1.0,
        };
        w.verbal(ns(end), &v)?;
        Ok(end)
    };
    let mut handler = RodHandler {
        rod: Rod::new(plan.path.clone(), lead_m),
        walk: plan.walk,
        beside_m: cfg.follow_beside_m,
        behind_m: cfg.follow_behind_m,
        held: Some(plan.robot_start.translation),
        lowered: false,
        reference: plan.path.clone(),
    };
    let mut phase = Phase::Idle;
    let (mut speech_end, mut lead_start, mut stop_start, mut stop_end) = (f32::MAX, f32::MAX, f32::MAX, f32::MAX);
    let mut person = plan.person;
    let mut trajectory = Vec::new();
    let mut arrived = false;
    let mut stepped_on_obstacle = false;
    let stop_after = rng.uniform(2.5, 4.0); // stop scenario: how long the robot walks before "stop"
    let mut t = 0.0f32;
    let mut pending_speech: Option<(f32, &'static str)> = None;
    loop {
        let robot = lp.world.state(0).world_from_base.translation;
        // The person's timeline.
        match phase {
            Phase::Idle if t >= t_gesture => {
                if s.scenario == Scenario::Stop {
                    phase = Phase::Leading;
                    lead_start = t;
                } else {
                    phase = Phase::Commanding;
                    pending_speech = Some((t + style.speech_delay_s, style.phrase(s.scenario)));
                }
            }
            Phase::Commanding if t >= speech_end + style.reaction_s => {
                phase = Phase::Leading;
                lead_start = t;
            }
            Phase::Leading => {
                let done = if s.scenario == Scenario::Stop {
                    t - lead_start >= stop_after
                } else if let Some((_, walk_s, _)) = plan.walk {
                    t - lead_start >= walk_s + 1.5
                } else {
                    arrived |= (robot - handler.rod.end()).truncate().length() < cfg.arrived_m;
                    arrived
                };
                if done || t - lead_start > cfg.lead_timeout_s {
                    arrived = done;
                    phase = Phase::Stopping;
                    stop_start = t + style.reaction_s;
                    pending_speech = Some((stop_start + style.speech_delay_s, style.phrase(Scenario::Stop)));
                }
            }
            _ => {}
        }
        if let Some((at, text)) = pending_speech
            && t >= at
        {
            let end = say(&mut w, at, text)?;
            if phase == Phase::Stopping {
                stop_end = end;
            } else {
                speech_end = end;
            }
            pending_speech = None;
        }
        // The person walks (follow me) while leading.
        if phase == Phase::Leading
            && let Some((v, walk_s, _)) = plan.walk
            && t - lead_start < walk_s
        {
            person += v * DT;
        }
        // The rod.
        if phase == Phase::Leading {
            handler.lead(robot, person);
        }
        if phase == Phase::Stopping && t >= stop_start {
            handler.lower(robot);
        }
        // Gesture in force.
        let (gesture, since) = match phase {
            Phase::Idle => (Gesture::Neutral, 0.0),
            Phase::Stopping if t >= stop_start => (Gesture::BothArmsUp, t - stop_start),
            Phase::Leading if s.scenario == Scenario::Stop => (Gesture::Neutral, 0.0),
            _ => (plan.gesture, t - t_gesture),
        };
        let ramp = if gesture == Gesture::Neutral { 1.0 } else { (since / 0.4).min(1.0) };
        let person_yaw = match plan.gesture {
            Gesture::Point(_) | Gesture::RaiseHand(_) => plan.person_yaw,
            _ if plan.walk.is_none() => {
                // People keep facing the robot.
                let d = robot - person;
                d.y.atan2(d.x)
            }
            _ => plan.person_yaw,
        };
        let mut h = keypoints(person, person_yaw, gesture, since, ramp, style);
        for k in h.arm_keypoints_mut() {
            for c in k.iter_mut() {
                *c += style.noise_m * rng.normal();
            }
        }
        let t_ns = ns(t);
        w.human(t_ns, &h)?;
        if let Some(g) = handler.held {
            let tip = [g.x, g.y, cfg.rod_tip_height_m];
            w.rod(t_ns, &RodMsg { tip_m: tip, goal_m: [g.x, g.y, 0.0], tracked: true })?;
        }
        let state = lp.world.state(0);
        w.robot_state(t_ns, &RobotStateMsg::from(&state))?;
        trajectory.push(state.world_from_base.translation);
        stepped_on_obstacle |= lp.world.touches_obstacle(0);
        if t >= stop_end + 0.8 {
            break;
        }
        lp.nav_step(&mut handler)?;
        t += DT;
    }
    w.finish()?;
    let obstacles: Vec<(ObstacleConfig, bool)> = plan.obstacles.iter().map(|o| (o.clone(), false)).collect();
    // Judged as the evaluation judges it (stop: against the rod's last goal, the one written last).
    let reference = success_reference(s.scenario, &handler.reference, handler.held);
    let mut outcome = success(s.scenario, &obstacles, &reference, &trajectory, stepped_on_obstacle);
    if !arrived {
        outcome.success = false;
        outcome.detail = format!("the robot never reached the end of the path; {}", outcome.detail);
    }
    Ok(EpisodeReport { duration_s: f64::from(t), success: outcome.success, detail: outcome.detail })
}
