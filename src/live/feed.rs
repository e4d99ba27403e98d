//! The live inputs of a session, as `lure collect` and `lure deploy` both take them: the mocap source polled
//! for frames (each mapped to its roles; the stream's stop, resumption and staleness logged as events; the
//! set-up checked on the first frames) and the verbal source drained (each command logged; malformed and
//! refused lines counted; its end reported once). The status line's input half comes from here too.

use crate::config::MocapConfig;
use crate::interaction::verbal::{Refusal, VerbalEvent};
use crate::log::{LogWriter, MocapFrameMsg, VerbalMsg, VerbalSource};
use crate::mocap::{MocapSource, Roles, roles, setup_problems};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

/// Frames looked at before the set-up check gives its verdict (it waits for the roles to be tracked).
const SETUP_CHECK_FRAMES: u32 = 30;

/// The latest frame: its roles, number, Motive timestamp and arrival.
#[derive(Debug, Clone)]
pub struct Frame {
    pub roles: Roles,
    pub number: i32,
    pub motive_timestamp_s: f64,
    pub arrived: Instant,
}

/// The live inputs and what they counted.
pub struct Feed<'a> {
    mocap: &'a mut dyn MocapSource,
    verbal: &'a Receiver<VerbalEvent>,
    cfg: &'a MocapConfig,
    start: Instant,
    strict: bool,
    verbal_open: bool,
    /// The latest frame, fresh or not.
    pub latest: Option<Frame>,
    last_frame_at: Instant,
    stream_stopped: bool,
    stale: bool,
    setup_checked: u32,
    frames_in_window: u32,
    window_start: Option<Instant>,
    rate_hz: f32,
    /// The latest command and when it arrived.
    pub last_command: Option<(Instant, String)>,
    pub commands: u64,
    verbal_malformed: u64,
    /// Speech segments the recogniser judged not speech.
    not_speech: u64,
    /// Verbal commands refused: from a sender not allowed, too long, too fast.
    refused: [u64; 3],
}

impl<'a> Feed<'a> {
    /// `start`: the session's time zero (log times count from it). `strict`: a set-up the first frames
    /// contradict is an error, not a warning. `verbal_open`: whether a verbal source is there.
    pub fn new(
        mocap: &'a mut dyn MocapSource,
        verbal: &'a Receiver<VerbalEvent>,
        cfg: &'a MocapConfig,
        start: Instant,
        strict: bool,
        verbal_open: bool,
    ) -> Self {
        Self {
            mocap,
            verbal,
            cfg,
            start,
            strict,
            verbal_open,
            latest: None,
            last_frame_at: Instant::now(),
            stream_stopped: false,
            stale: false,
            setup_checked: 0,
            frames_in_window: 0,
            window_start: None,
            rate_hz: 0.0,
            last_command: None,
            commands: 0,
            verbal_malformed: 0,
            not_speech: 0,
            refused: [0; 3],
        }
    }

    fn since(&self, t: Instant) -> u64 {
        t.saturating_duration_since(self.start).as_nanos() as u64
    }

    /// Waits up to `wait` for a mocap frame; whether one came. Logs the stream stopping (no frame for
    /// `mocap.stream_timeout_s`), resuming, and turning stale (no fresh frame for `mocap.stale_after_s`).
    pub fn poll_mocap(&mut self, wait: Duration, writer: &mut LogWriter) -> anyhow::Result<bool> {
        let got = if let Some(frame) = self.mocap.next_frame(wait)? {
            let now = Instant::now();
            if self.stream_stopped {
                let msg = format!("mocap stream resumed after {:.2} s", (now - self.last_frame_at).as_secs_f32());
                eprintln!("\n{msg}");
                writer.event(self.since(now), 2, "mocap", &msg)?;
                self.stream_stopped = false;
            }
            if self.stale {
                writer.event(self.since(now), 2, "mocap", "fresh frames again: tracked as streamed")?;
                self.stale = false;
            }
            self.last_frame_at = now;
            let ws = *self.window_start.get_or_insert(now);
            self.frames_in_window += 1;
            if now - ws >= Duration::from_secs(1) {
                self.rate_hz = self.frames_in_window as f32 / (now - ws).as_secs_f32();
                self.frames_in_window = 0;
                self.window_start = Some(now);
            }
            let r = roles(&frame, self.cfg);
            // The set-up check: on the first frame that shows a problem, or once enough frames looked right.
            if self.setup_checked < SETUP_CHECK_FRAMES {
                self.setup_checked += 1;
                let problems = setup_problems(&r, self.cfg);
                if !problems.is_empty() {
                    self.setup_checked = SETUP_CHECK_FRAMES;
                    let text = problems.join("; ");
                    if self.strict {
                        writer.event(self.since(now), 4, "mocap/setup", &text)?;
                        anyhow::bail!("mocap set-up (--strict): {text}");
                    }
                    eprintln!("\nwarning: mocap set-up: {text}");
                    writer.event(self.since(now), 3, "mocap/setup", &text)?;
                }
            }
            self.latest = Some(Frame {
                roles: r,
                number: frame.frame_number,
                motive_timestamp_s: frame.timestamp_s,
                arrived: now,
            });
            true
        } else {
            let timeout = Duration::from_secs_f64(f64::from(self.cfg.stream_timeout_s));
            if !self.stream_stopped && self.last_frame_at.elapsed() > timeout {
                self.stream_stopped = true;
                self.rate_hz = 0.0;
                let msg = format!("mocap stream stopped (no frame for {:.1} s)", self.cfg.stream_timeout_s);
                eprintln!("\nwarning: {msg}");
                writer.event(self.since(Instant::now()), 3, "mocap", &msg)?;
            }
            false
        };
        // No fresh frame for `stale_after_s`: what was last seen is not presented as tracked.
        let stale_after = Duration::from_secs_f64(f64::from(self.cfg.stale_after_s));
        if self.latest.is_some() && !self.stale && self.last_frame_at.elapsed() > stale_after {
            self.stale = true;
            let msg =
                format!("no fresh mocap frame for {:.3} s: logging the roles as not tracked", self.cfg.stale_after_s);
            writer.event(self.since(Instant::now()), 3, "mocap", &msg)?;
        }
        Ok(got)
    }

    /// Drains the verbal source: each command logged where it arrived; the new ones, oldest first.
    pub fn poll_verbal(&mut self, writer: &mut LogWriter) -> anyhow::Result<Vec<(Instant, String)>> {
        let mut new = Vec::new();
        while self.verbal_open {
            match self.verbal.try_recv() {
                Ok(VerbalEvent::Line(at, text)) => {
                    super::log_typed(writer, self.since(at), &text)?;
                    self.last_command = Some((at, text.clone()));
                    self.commands += 1;
                    new.push((at, text));
                }
                Ok(VerbalEvent::Heard { at, text, start, end, confidence }) => {
                    let v = VerbalMsg {
                        text: text.clone(),
                        start_ns: self.since(start),
                        end_ns: self.since(end),
                        source: VerbalSource::Asr,
                        confidence,
                    };
                    writer.verbal(self.since(at), &v)?;
                    self.last_command = Some((at, text.clone()));
                    self.commands += 1;
                    new.push((at, text));
                }
                Ok(VerbalEvent::NotSpeech) => self.not_speech += 1,
                Ok(VerbalEvent::Malformed) => self.verbal_malformed += 1,
                Ok(VerbalEvent::Refused(why)) => {
                    self.refused[match why {
                        Refusal::Sender => 0,
                        Refusal::TooLong => 1,
                        Refusal::TooFast => 2,
                    }] += 1;
                }
                Ok(VerbalEvent::Ended) | Err(TryRecvError::Disconnected) => {
                    eprintln!("\nverbal input ended; the session goes on (Ctrl-C to finish)");
                    writer.event(self.since(Instant::now()), 3, "verbal", "verbal input ended")?;
                    self.verbal_open = false;
                }
                Err(TryRecvError::Empty) => break,
            }
        }
        Ok(new)
    }

    /// Whether the latest frame is older than `mocap.stale_after_s`.
    pub fn stale(&self) -> bool {
        self.stale
    }

    /// The latest frame, where it is fresh.
    pub fn fresh(&self) -> Option<&Frame> {
        self.latest.as_ref().filter(|_| !self.stale)
    }

    /// The latest frame as `/lure/mocap_frame` logs it.
    pub fn frame_msg(&self) -> Option<MocapFrameMsg> {
        self.fresh().map(|f| MocapFrameMsg {
            frame_number: f.number,
            motive_timestamp_s: f.motive_timestamp_s,
            received_ns: self.since(f.arrived),
        })
    }

    /// The inputs' half of the status line: the stream's rate and health, the roles, the last command, and
    /// what the decoders and the verbal source refused.
    pub fn status(&self) -> String {
        let s = self.mocap.stats();
        let (tracked, lost) =
            self.latest.as_ref().map_or((Vec::new(), Vec::new()), |f| (f.roles.tracked.clone(), f.roles.lost.clone()));
        let last = self
            .last_command
            .as_ref()
            .map_or("-".to_string(), |(at, t)| format!("\"{t}\" ({:.1} s ago)", at.elapsed().as_secs_f32()));
        let [refused_sender, refused_long, refused_fast] = self.refused;
        format!(
            "mocap {:5.1} Hz{} | tracked {} | lost {} | last command {} | malformed {} stale {} missed {} \
             unconfirmed {} resyncs {} foreign {} | verbal bad {} refused {}/{}/{} (sender/long/fast) not speech {}",
            self.rate_hz,
            if self.stale { " STALE" } else { "" },
            if tracked.is_empty() { "-".into() } else { tracked.join(",") },
            if lost.is_empty() { "-".into() } else { lost.join(",") },
            last,
            s.malformed,
            s.stale,
            s.missed,
            s.unconfirmed,
            s.resyncs,
            s.foreign,
            self.verbal_malformed,
            refused_sender,
            refused_long,
            refused_fast,
            self.not_speech,
        )
    }
}
