//! The synthetic luring session (paper IV-B, V-A): a person who plays the seven scenarios with gestures
//! and verbal commands timed to the robot's progress, a rod handler who leads the robot along the path
//! the command means, and the robot in the simulator driven toward the rod by the velocity planner and
//! the tracker, exactly as in a real session. Recorded at 10 Hz in the live sessions' schema.

pub mod body;
pub mod natnet_person;
mod script;

pub use body::{Gesture, keypoints};
pub use natnet_person::NatNetPerson;
pub use script::{EpisodeReport, EpisodeSetup, record_episode};

use crate::config::RodLead;
use crate::scenario::Scenario;

/// The rod's lead for `scenario` (follow me's rod follows the person: no lead).
pub fn rod_lead_m(lead: &RodLead, scenario: Scenario) -> f32 {
    match scenario {
        Scenario::Stop => lead.stop,
        Scenario::GoThere => lead.go_there,
        Scenario::ComeHere => lead.come_here,
        Scenario::FollowMe => 0.0,
        Scenario::ComeAround => lead.come_around,
        Scenario::JumpOver => lead.jump_over,
        Scenario::Zigzag => lead.zigzag,
    }
}

/// How one person gestures and speaks: the new-user experiment (V-D) needs people who differ.
#[derive(Debug, Clone, PartialEq)]
pub struct Style {
    /// Dominant hand: -1 right-handed, +1 left-handed.
    pub dominant_side: f32,
    /// How far the arms go toward the full gesture (1: all the way).
    pub amplitude: f32,
    /// Waving and sweeping frequency, Hz.
    pub wave_hz: f32,
    /// Body size relative to a 1.75 m person.
    pub height_scale: f32,
    /// From seeing the robot arrive to starting the next gesture, s.
    pub reaction_s: f32,
    /// From starting a gesture to starting to speak, s.
    pub speech_delay_s: f32,
    /// How long a command takes to say, s.
    pub speech_s: f32,
    /// Standard deviation of the keypoints' jitter, m.
    pub noise_m: f32,
    /// The words this person uses, per scenario (in [`Scenario::ALL`] order).
    pub phrases: [&'static str; 7],
}

const PHRASES: [&str; 7] = ["stop", "go there", "come here", "follow me", "come around", "jump over", "zigzag"];

impl Style {
    /// Subject 1 is the main demonstrator; 2, 3 and 4 differ in handedness, amplitude, timing, noise and
    /// wording; any other id gets a style drawn from its name.
    pub fn for_subject(id: &str) -> Style {
        match id {
            "1" => Style {
                dominant_side: -1.0,
                amplitude: 1.0,
                wave_hz: 1.2,
                height_scale: 1.0,
                reaction_s: 0.4,
                speech_delay_s: 0.2,
                speech_s: 0.8,
                noise_m: 0.005,
                phrases: PHRASES,
            },
            "2" => Style {
                dominant_side: 1.0,
                amplitude: 0.75,
                wave_hz: 0.8,
                height_scale: 0.93,
                reaction_s: 0.8,
                speech_delay_s: 0.5,
                speech_s: 1.1,
                noise_m: 0.01,
                phrases: ["stop", "go over there", "come here", "follow me", "come around", "jump over it", "zigzag"],
            },
            "3" => Style {
                dominant_side: -1.0,
                amplitude: 1.2,
                wave_hz: 1.8,
                height_scale: 1.06,
                reaction_s: 0.25,
                speech_delay_s: 0.05,
                speech_s: 0.6,
                noise_m: 0.015,
                phrases: ["stop", "go there", "come over here", "follow me", "go around", "jump over", "zigzag"],
            },
            // Unlike all three: left-handed with small, slow gestures, a long wait before speaking, slow
            // speech, the most jitter, and words of its own for all but stop (which ends an episode; each
            // in the paraphrase lists, none another subject's).
            "4" => Style {
                dominant_side: 1.0,
                amplitude: 0.6,
                wave_hz: 0.6,
                height_scale: 0.88,
                reaction_s: 1.0,
                speech_delay_s: 0.8,
                speech_s: 1.3,
                noise_m: 0.02,
                phrases: [
                    "stop",
                    "head over there",
                    "come to me",
                    "walk with me",
                    "go round the box",
                    "hop over",
                    "weave through",
                ],
            },
            other => {
                let h = other
                    .bytes()
                    .fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3));
                let mut rng = crate::rng::Rng::seed(h);
                Style {
                    dominant_side: if rng.unit() < 0.85 { -1.0 } else { 1.0 },
                    amplitude: rng.uniform(0.7, 1.2),
                    wave_hz: rng.uniform(0.8, 1.8),
                    height_scale: rng.uniform(0.9, 1.08),
                    reaction_s: rng.uniform(0.25, 0.8),
                    speech_delay_s: rng.uniform(0.05, 0.5),
                    speech_s: rng.uniform(0.6, 1.1),
                    noise_m: rng.uniform(0.005, 0.015),
                    phrases: PHRASES,
                }
            }
        }
    }

    pub fn phrase(&self, scenario: Scenario) -> &'static str {
        self.phrases[scenario.index()]
    }
}
