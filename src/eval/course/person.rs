//! The course's synthetic person, in real time: streamed by the project's NatNet server as Motive streams a
//! person (the baseline skeleton's bones, the tires' and the box's rigid bodies, the robot's body where the
//! robot is), watching the robot through `lure deploy --telemetry`, and commanding by voice over UDP as
//! `lure deploy --verbal udp://` hears a recogniser: each command sent when its utterance ends. Per lap:
//! zigzag (from past the tires), stop, jump over (from past the box), go there (pointing at the start),
//! stop at the start. Between commands the person walks to the next station and waits their reaction time,
//! as the synthetic luring sessions' person does (`human::script`).

use super::{Layout, Step};
use crate::deploy::telemetry::TelemetryMsg;
use crate::geom::Vec3;
use crate::human::Style;
use crate::human::body::{Gesture, keypoints};
use crate::human::natnet_person::{ROBOT_BODY_ID, motive_body, person_model, skeleton};
use crate::mocap::natnet::{FrameOfData, ModelDef, RigidBodyData};
use crate::mocap::server::Scene;
use crate::rng::Rng;
use crate::scenario::Scenario;
use serde::Serialize;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Obstacles' rigid-body ids start here (tires in order, then the box).
const FIRST_OBSTACLE_ID: i32 = 20;

/// One command of the run and what the person saw of it.
#[derive(Debug, Clone, Serialize)]
pub struct Segment {
    pub lap: u32,
    pub scenario: Scenario,
    /// The words sent.
    pub words: String,
    /// When the command was sent, on the deploy run's clock (its log time), s.
    pub said_at_s: f64,
    /// Where the robot was then (the simulator's truth, else the estimate), m.
    pub robot_at_m: [f32; 2],
    /// Go there and jump over: where the robot is sent, m.
    pub target_m: Option<[f32; 2]>,
    /// The person gave up waiting (`timeout_s`) rather than seeing the segment done.
    pub timed_out: bool,
}

/// What the person and the runner share.
#[derive(Debug, Default)]
pub struct Shared {
    pub segments: Mutex<Vec<Segment>>,
    /// Every lap commanded and the last stop held.
    pub done: AtomicBool,
    /// Telemetry datagrams that were not a [`TelemetryMsg`].
    pub bad_telemetry: Mutex<u64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Until the robot drives (stood up), then `start_wait_s`.
    WaitReady {
        drive_since: Option<f32>,
    },
    /// Reacting (standing), then walking to the next command's station.
    Walk {
        from: f32,
    },
    /// Gesturing since `since`; the words go out at `send_at`; then watching until done.
    Command {
        since: f32,
        send_at: f32,
        sent_at: Option<f32>,
    },
    Finished,
}

/// The person: a [`Scene`] for [`crate::mocap::server::Server`].
pub struct CoursePerson {
    layout: Layout,
    style: Style,
    rng: Rng,
    telemetry: UdpSocket,
    verbal: (UdpSocket, SocketAddr),
    shared: Arc<Shared>,
    /// The latest telemetry and when it came (person's clock, s).
    robot: Option<(TelemetryMsg, f32)>,
    person: Vec3,
    yaw: f32,
    phase: Phase,
    /// A lap's commands; the index of the one in hand, and the lap (from 1).
    lap_steps: Vec<Step>,
    step: usize,
    lap: u32,
    /// The previous frame's time, s.
    last_t: f32,
}

impl CoursePerson {
    /// `telemetry`: the socket `lure deploy --telemetry` sends to; `verbal_to`: its `--verbal udp://` port.
    pub fn new(
        layout: Layout,
        telemetry: UdpSocket,
        verbal_to: SocketAddr,
        shared: Arc<Shared>,
        seed: u64,
    ) -> anyhow::Result<Self> {
        telemetry.set_nonblocking(true)?;
        let verbal = UdpSocket::bind("127.0.0.1:0")?;
        let style = Style::for_subject(&layout.subject);
        let person = layout.zigzag_station;
        let lap_steps = layout.lap();
        Ok(Self {
            lap_steps,
            layout,
            style,
            rng: Rng::fork(seed, 0xc0),
            telemetry,
            verbal: (verbal, verbal_to),
            shared,
            robot: None,
            person,
            yaw: std::f32::consts::PI,
            phase: Phase::WaitReady { drive_since: None },
            step: 0,
            lap: 1,
            last_t: 0.0,
        })
    }

    fn scenario(&self) -> Scenario {
        self.lap_steps[self.step].scenario
    }

    /// The robot's position as the person sees it (the truth where simulated).
    fn robot_at(&self) -> Option<Vec3> {
        self.robot.as_ref().map(|(m, _)| {
            let p = m.true_position_m.unwrap_or(m.position_m);
            Vec3::new(p[0], p[1], 0.0)
        })
    }

    /// The deploy run's clock now.
    fn deploy_clock(&self, t: f32) -> f64 {
        self.robot.as_ref().map_or(0.0, |(m, at)| m.t_s + f64::from(t - at))
    }

    fn poll_telemetry(&mut self, t: f32) {
        let mut buf = [0u8; 2048];
        while let Ok(n) = self.telemetry.recv(&mut buf) {
            match serde_json::from_slice::<TelemetryMsg>(&buf[..n]) {
                Ok(m) => self.robot = Some((m, t)),
                Err(_) => *self.shared.bad_telemetry.lock().unwrap_or_else(|e| e.into_inner()) += 1,
            }
        }
    }

    /// Whether the command in force has done its part, seen from the robot's position.
    fn segment_done(&self, robot: Vec3, held_s: f32) -> bool {
        let near = |p: Vec3| robot.distance(p) <= self.layout.arrived_m;
        match self.scenario() {
            Scenario::Zigzag => {
                near(self.layout.zigzag_end) || robot.x > self.layout.zigzag_end.x + self.layout.arrived_m
            }
            Scenario::JumpOver => {
                let past = (robot - self.layout.jump_end).dot(self.layout.box_forward);
                near(self.layout.jump_end) || past > self.layout.arrived_m
            }
            Scenario::GoThere => self.lap_steps[self.step].target.is_some_and(near),
            _ => held_s >= self.layout.stop_hold_s,
        }
    }

    /// Advances the person's timeline to `t` (s since the stream began).
    fn update(&mut self, t: f32, dt: f32) {
        let robot = self.robot_at();
        match self.phase {
            Phase::WaitReady { drive_since } => {
                let driving = self.robot.as_ref().is_some_and(|(m, _)| m.mode == "drive");
                let since = if driving { Some(drive_since.unwrap_or(t)) } else { None };
                self.phase = match since {
                    Some(s) if t - s >= self.layout.start_wait_s => Phase::Walk { from: t },
                    _ => Phase::WaitReady { drive_since: since },
                };
            }
            Phase::Walk { from } => {
                if t - from < self.style.reaction_s {
                    return;
                }
                let Some(robot) = robot else { return };
                let to = self.layout.station(&self.lap_steps[self.step], robot).unwrap_or(self.person);
                let d = to - self.person;
                let step = self.layout.walk_mps * dt;
                if d.length() > step {
                    self.person += d * (step / d.length());
                } else {
                    self.person = to;
                    let words = self.style.phrase(self.scenario());
                    let speech = self.style.speech_s * (words.split_whitespace().count() as f32 / 2.0).clamp(0.6, 1.5);
                    self.phase =
                        Phase::Command { since: t, send_at: t + self.style.speech_delay_s + speech, sent_at: None };
                }
            }
            Phase::Command { since, send_at, sent_at } => {
                let Some(robot) = robot else { return };
                match sent_at {
                    None if t >= send_at => {
                        let words = self.style.phrase(self.scenario());
                        let _ = self.verbal.0.send_to(format!("{words}\n").as_bytes(), self.verbal.1);
                        let seg = Segment {
                            lap: self.lap,
                            scenario: self.scenario(),
                            words: words.to_string(),
                            said_at_s: self.deploy_clock(t),
                            robot_at_m: [robot.x, robot.y],
                            target_m: self.lap_steps[self.step].target.map(|t| [t.x, t.y]),
                            timed_out: false,
                        };
                        self.shared.segments.lock().unwrap_or_else(|e| e.into_inner()).push(seg);
                        self.phase = Phase::Command { since, send_at, sent_at: Some(t) };
                    }
                    Some(at) => {
                        let timed_out = t - at >= self.layout.timeout_s;
                        if !self.segment_done(robot, t - at) && !timed_out {
                            return;
                        }
                        if timed_out
                            && let Some(s) = self.shared.segments.lock().unwrap_or_else(|e| e.into_inner()).last_mut()
                        {
                            s.timed_out = true;
                        }
                        self.step += 1;
                        if self.step == self.lap_steps.len() {
                            self.step = 0;
                            self.lap += 1;
                        }
                        self.phase = if self.lap > self.layout.laps {
                            self.shared.done.store(true, Ordering::Relaxed);
                            Phase::Finished
                        } else {
                            Phase::Walk { from: t }
                        };
                    }
                    None => {}
                }
            }
            Phase::Finished => {}
        }
    }

    /// The gesture in force and how long it has been made, s.
    fn gesture(&self, t: f32) -> (Gesture, f32) {
        match self.phase {
            Phase::Command { since, .. } => {
                let g = match self.scenario() {
                    Scenario::Zigzag => Gesture::ShowDirection(0.0),
                    Scenario::JumpOver => Gesture::WaveOverHead,
                    Scenario::GoThere => Gesture::Point(self.lap_steps[self.step].target.unwrap_or(Vec3::ZERO)),
                    _ => Gesture::BothArmsUp,
                };
                (g, t - since)
            }
            // A stop is held until the next command's gesture.
            Phase::Walk { from }
                if self.step > 0
                    && self.lap_steps[self.step - 1].scenario == Scenario::Stop
                    && t - from < self.style.reaction_s =>
            {
                (Gesture::BothArmsUp, t - from + 1.0)
            }
            Phase::Finished => (Gesture::BothArmsUp, 1.0),
            _ => (Gesture::Neutral, 0.0),
        }
    }
}

impl Scene for CoursePerson {
    fn model(&self) -> ModelDef {
        person_model(&self.layout.rigid_body_names(), FIRST_OBSTACLE_ID)
    }

    fn frame(&mut self, n: i32, t_s: f32) -> Option<FrameOfData> {
        let dt = (t_s - self.last_t).clamp(0.0, 0.1);
        self.last_t = t_s;
        self.poll_telemetry(t_s);
        self.update(t_s, dt);
        let (gesture, since) = self.gesture(t_s);
        // People face the robot; a pointing person faces the robot as they started to point.
        if let Some(r) = self.robot_at()
            && (r - self.person).length() > 0.1
            && !(matches!(gesture, Gesture::Point(_)) && since > 0.05)
        {
            self.yaw = (r.y - self.person.y).atan2(r.x - self.person.x);
        }
        let ramp = if gesture == Gesture::Neutral { 1.0 } else { (since / 0.4).min(1.0) };
        let mut h = keypoints(self.person, self.yaw, gesture, since, ramp, &self.style);
        for k in h.arm_keypoints_mut() {
            for c in k.iter_mut() {
                *c += self.style.noise_m * self.rng.normal();
            }
        }
        let robot = self.robot.as_ref().map(|(m, _)| (m.true_position_m.unwrap_or(m.position_m), m.yaw_rad));
        let mut rigid_bodies = vec![RigidBodyData {
            tracked: robot.is_some(),
            ..motive_body(ROBOT_BODY_ID, robot.map_or([0.0, 0.0, 0.3], |r| r.0), robot.map_or(0.0, |r| r.1))
        }];
        for (i, (p, yaw)) in self.layout.rigid_body_poses().iter().enumerate() {
            rigid_bodies.push(motive_body(FIRST_OBSTACLE_ID + i as i32, *p, *yaw));
        }
        Some(FrameOfData {
            frame_number: n,
            rigid_bodies,
            skeletons: vec![skeleton(&h)],
            timestamp_s: f64::from(t_s),
            ..FrameOfData::default()
        })
    }
}
