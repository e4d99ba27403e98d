//! Verbal commands as text lines: typed at the terminal (time-stamped at Enter) or received as UDP
//! datagrams of one or more lines, so any speech recogniser can feed them. Each source runs on its own
//! thread and hands `(Instant, text)` to the recorder; the end of standard input ends verbal input only.
//! What a network controls is bounded (`configs/mocap.toml [verbal]`): UDP commands only from the allowed
//! senders, no command longer than `max_chars`, at most `max_per_s` a second, control characters removed
//! before anything is logged or printed; every refusal is counted.

use crate::config::{SpeechConfig, VerbalLimits};
use crate::interaction::speech::{self, Recogniser, audio};
use std::io::BufRead;
use std::net::{IpAddr, SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};

/// Where verbal commands come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VerbalSpec {
    Stdin,
    Udp(SocketAddr),
    /// A recording played in real time through the speech path (VAD, Whisper).
    Wav(std::path::PathBuf),
    /// A microphone through the speech path: the named input device, or the default one.
    Mic(Option<String>),
    None,
}

impl std::str::FromStr for VerbalSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "stdin" | "-" => Ok(Self::Stdin),
            "none" => Ok(Self::None),
            _ if s.starts_with("wav:") => Ok(Self::Wav(s["wav:".len()..].into())),
            "mic" => Ok(Self::Mic(None)),
            _ if s.starts_with("mic:") && s.len() > 4 => Ok(Self::Mic(Some(s["mic:".len()..].to_string()))),
            _ => {
                let addr = s.strip_prefix("udp://").ok_or_else(|| {
                    format!("`{s}`: expected stdin, none, udp://ADDR:PORT, wav:FILE, mic or mic:DEVICE")
                })?;
                let a = addr
                    .to_socket_addrs()
                    .map_err(|e| format!("`{s}`: {e}"))?
                    .next()
                    .ok_or_else(|| format!("`{s}`: no address"))?;
                Ok(Self::Udp(a))
            }
        }
    }
}

/// One line of verbal input.
#[derive(Debug, Clone, PartialEq)]
pub enum VerbalEvent {
    Line(Instant, String),
    /// A command heard by the speech recogniser: when its segment started and ended, how sure it was.
    Heard {
        at: Instant,
        text: String,
        start: Instant,
        end: Instant,
        confidence: f32,
    },
    /// A speech segment the recogniser judged not speech.
    NotSpeech,
    /// A datagram that was not UTF-8 text.
    Malformed,
    /// A command refused, and why.
    Refused(Refusal),
    /// The source ended (standard input closed).
    Ended,
}

/// Why a command was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// From a sender not in `verbal.allow`.
    Sender,
    /// Longer than `verbal.max_chars`.
    TooLong,
    /// Beyond `verbal.max_per_s`.
    TooFast,
}

/// Cleans a line: control characters (NUL, escape sequences' ESC, ...) become spaces, whitespace collapses,
/// the ends are trimmed; empty lines are dropped.
pub fn clean(line: &str) -> Option<String> {
    let no_control: String = line.chars().map(|c| if c.is_control() { ' ' } else { c }).collect();
    let s = no_control.split_whitespace().collect::<Vec<_>>().join(" ");
    (!s.is_empty()).then_some(s)
}

/// Turns raw lines into events under the limits: length and rate.
struct Gate {
    max_chars: usize,
    per_s: f64,
    /// A token bucket: up to `capacity` commands at once, refilled at `per_s`.
    tokens: f64,
    capacity: f64,
    last: Instant,
}

impl Gate {
    fn new(limits: &VerbalLimits) -> Self {
        let per_s = f64::from(limits.max_per_s);
        let capacity = per_s.max(1.0);
        Self { max_chars: limits.max_chars, per_s, tokens: capacity, capacity, last: Instant::now() }
    }

    fn admit(&mut self, at: Instant, line: &str) -> Option<VerbalEvent> {
        let text = clean(line)?;
        if text.chars().count() > self.max_chars {
            return Some(VerbalEvent::Refused(Refusal::TooLong));
        }
        let dt = at.saturating_duration_since(self.last).as_secs_f64();
        self.last = self.last.max(at);
        self.tokens = (self.tokens + dt * self.per_s).min(self.capacity);
        if self.tokens < 1.0 {
            return Some(VerbalEvent::Refused(Refusal::TooFast));
        }
        self.tokens -= 1.0;
        Some(VerbalEvent::Line(at, text))
    }
}

/// A running verbal reader: its events, and a stop flag its thread watches (set when this is dropped).
pub struct VerbalInput {
    pub rx: Receiver<VerbalEvent>,
    stop: Arc<AtomicBool>,
}

impl Drop for VerbalInput {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Starts reading `spec` on a thread under `limits`. For UDP, the socket is bound before this returns; for
/// speech, the models are loaded and the recording read (errors name the file). (A thread blocked on
/// standard input ends with the process.)
pub fn start(spec: &VerbalSpec, limits: &VerbalLimits, speech: &SpeechConfig) -> anyhow::Result<VerbalInput> {
    let (tx, rx) = channel();
    let stop = Arc::new(AtomicBool::new(false));
    let mut gate = Gate::new(limits);
    match spec {
        VerbalSpec::None => drop(tx),
        VerbalSpec::Stdin => {
            std::thread::spawn(move || {
                let stdin = std::io::stdin();
                for line in stdin.lock().lines() {
                    let Ok(line) = line else { break };
                    if let Some(e) = gate.admit(Instant::now(), &line)
                        && tx.send(e).is_err()
                    {
                        return;
                    }
                }
                let _ = tx.send(VerbalEvent::Ended);
            });
        }
        VerbalSpec::Udp(addr) => {
            let allow: Vec<IpAddr> = limits.allow.iter().filter_map(|a| a.parse().ok()).collect();
            let socket = UdpSocket::bind(addr)?;
            socket.set_read_timeout(Some(Duration::from_millis(200)))?;
            let stop = stop.clone();
            std::thread::spawn(move || udp_loop(socket, &allow, gate, tx, &stop));
        }
        VerbalSpec::Wav(path) => {
            let samples = audio::read_wav_16k(path)?;
            let recogniser = Recogniser::load(speech)?;
            let stop = stop.clone();
            std::thread::spawn(move || speech_loop(&samples, recogniser, gate, tx, &stop));
        }
        VerbalSpec::Mic(device) => {
            let recogniser = Recogniser::load(speech)?;
            let (opened_tx, opened) = channel();
            let (device, stop) = (device.clone(), stop.clone());
            std::thread::spawn(move || mic_loop(device, recogniser, gate, tx, &stop, opened_tx));
            let name = opened.recv().map_err(|_| anyhow::anyhow!("--verbal mic: the capture thread ended"))??;
            eprintln!("verbal: listening on {name}");
        }
    }
    Ok(VerbalInput { rx, stop })
}

/// Where the recogniser's utterances go: each through the gate's limits, stamped on the stream's clock
/// (started at `t0`, never ahead of now), and each segment judged not speech reported.
struct SpeechOut {
    gate: Gate,
    tx: Sender<VerbalEvent>,
    t0: Instant,
    rejected: u64,
}

impl SpeechOut {
    fn at(&self, s: f64) -> Instant {
        (self.t0 + Duration::from_secs_f64(s.max(0.0))).min(Instant::now())
    }

    /// Samples through the recogniser, and what it heard sent on; false when reading should stop (the
    /// recogniser failed, reported, or the receiver is gone).
    fn push(&mut self, r: &mut Recogniser, samples: &[f32]) -> bool {
        match r.push(samples) {
            Ok(heard) => self.send(heard, r),
            Err(e) => {
                eprintln!("\nspeech: {e:#}");
                false
            }
        }
    }

    /// The end of the stream: an open segment transcribed and sent, then the end of verbal input.
    fn finish(mut self, r: &mut Recogniser) {
        if let Ok(h) = r.finish() {
            self.send(h, r);
        }
        let _ = self.tx.send(VerbalEvent::Ended);
    }

    /// False once the receiver is gone.
    fn send(&mut self, heard: Vec<speech::Utterance>, r: &Recogniser) -> bool {
        for _ in self.rejected..r.counts.rejected {
            if self.tx.send(VerbalEvent::NotSpeech).is_err() {
                return false;
            }
        }
        self.rejected = r.counts.rejected;
        for u in heard {
            let e = match self.gate.admit(Instant::now(), &u.text) {
                Some(VerbalEvent::Line(now, text)) => VerbalEvent::Heard {
                    at: now,
                    text,
                    start: self.at(u.start_s),
                    end: self.at(u.end_s),
                    confidence: u.confidence,
                },
                Some(other) => other,
                None => continue,
            };
            if self.tx.send(e).is_err() {
                return false;
            }
        }
        true
    }
}

/// Plays 16 kHz samples in real time (each chunk when its last sample would have arrived) through the
/// recogniser.
fn speech_loop(samples: &[f32], mut r: Recogniser, gate: Gate, tx: Sender<VerbalEvent>, stop: &AtomicBool) {
    let mut out = SpeechOut { gate, tx, t0: Instant::now(), rejected: 0 };
    for (k, chunk) in samples.chunks(speech::vad::CHUNK).enumerate() {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let due = out.t0 + Duration::from_secs_f64(((k + 1) * speech::vad::CHUNK) as f64 / f64::from(audio::RATE));
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        if !out.push(&mut r, chunk) {
            break;
        }
    }
    out.finish(&mut r);
}

/// A microphone through the recogniser until `stop` or the device fails (reported, then the verbal input
/// ends). The device is opened here, on its reading thread, and the outcome sent on `opened`.
fn mic_loop(
    device: Option<String>,
    mut r: Recogniser,
    gate: Gate,
    tx: Sender<VerbalEvent>,
    stop: &AtomicBool,
    opened: Sender<anyhow::Result<String>>,
) {
    let cap = match speech::mic::open(device.as_deref()) {
        Ok(c) => {
            let _ = opened.send(Ok(c.name.clone()));
            c
        }
        Err(e) => {
            let _ = opened.send(Err(e));
            return;
        }
    };
    let mut out = SpeechOut { gate, tx, t0: Instant::now(), rejected: 0 };
    let mut resampler = audio::StreamResampler::new(cap.rate, audio::RATE);
    let (mut dropped, mut last_report) = (0, None);
    while !stop.load(Ordering::Relaxed) {
        let block = match cap.rx.recv_timeout(Duration::from_millis(200)) {
            Ok(speech::mic::Block::Audio(b)) => b,
            Ok(speech::mic::Block::Error(e)) => {
                eprintln!("\nmicrophone {}: {e}", cap.name);
                continue;
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => continue,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                eprintln!("\nmicrophone {}: the stream ended", cap.name);
                break;
            }
        };
        // Dropped audio reported at most every 5 s.
        let now_dropped = cap.dropped.load(Ordering::Relaxed);
        if now_dropped > dropped && last_report.is_none_or(|t: Instant| t.elapsed() > Duration::from_secs(5)) {
            eprintln!(
                "\nmicrophone {}: {now_dropped} audio blocks dropped so far (the recogniser fell behind)",
                cap.name
            );
            (dropped, last_report) = (now_dropped, Some(Instant::now()));
        }
        if !out.push(&mut r, &resampler.push(&block)) {
            break;
        }
    }
    out.finish(&mut r);
}

fn udp_loop(socket: UdpSocket, allow: &[IpAddr], mut gate: Gate, tx: Sender<VerbalEvent>, stop: &AtomicBool) {
    let mut buf = vec![0u8; 65536];
    while !stop.load(Ordering::Relaxed) {
        match socket.recv_from(&mut buf) {
            Ok((_, sender)) if !allow.contains(&sender.ip()) => {
                if tx.send(VerbalEvent::Refused(Refusal::Sender)).is_err() {
                    return;
                }
            }
            Ok((n, _)) => {
                let now = Instant::now();
                let events: Vec<VerbalEvent> = match std::str::from_utf8(&buf[..n]) {
                    Ok(text) => text.lines().filter_map(|l| gate.admit(now, l)).collect(),
                    Err(_) => vec![VerbalEvent::Malformed],
                };
                for e in events {
                    if tx.send(e).is_err() {
                        return;
                    }
                }
            }
            // The read timeout: a chance to see the stop flag.
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_lines_are_cleaned() {
        assert_eq!("stdin".parse::<VerbalSpec>(), Ok(VerbalSpec::Stdin));
        assert!(matches!("udp://127.0.0.1:9000".parse::<VerbalSpec>(), Ok(VerbalSpec::Udp(_))));
        assert!("tcp://x".parse::<VerbalSpec>().is_err());
        assert_eq!(clean("  go   there \r"), Some("go there".into()));
        assert_eq!(clean(" \t "), None);
        // NUL and an ANSI escape sequence's ESC never reach the log or the terminal.
        assert_eq!(clean("st\0op \x1b[31mred"), Some("st op [31mred".into()));
    }

    #[test]
    fn long_and_fast_commands_are_refused() {
        let limits = VerbalLimits { max_chars: 10, max_per_s: 2.0, ..VerbalLimits::default() };
        let mut gate = Gate::new(&limits);
        let t0 = Instant::now();
        assert_eq!(gate.admit(t0, &"x".repeat(11)), Some(VerbalEvent::Refused(Refusal::TooLong)));
        // Two at once, then the rate: 13 000 "stop" lines in one datagram are 2 commands.
        let got: Vec<_> = (0..13_000).filter_map(|_| gate.admit(t0, "stop")).collect();
        assert_eq!(got.iter().filter(|e| matches!(e, VerbalEvent::Line(..))).count(), 2);
        assert_eq!(got.iter().filter(|e| **e == VerbalEvent::Refused(Refusal::TooFast)).count(), 12_998);
        // Half a second later one more is due.
        assert!(matches!(gate.admit(t0 + Duration::from_millis(500), "stop"), Some(VerbalEvent::Line(..))));
    }

    #[test]
    fn udp_lines_arrive_and_garbage_is_flagged() {
        let rx = start(&"udp://127.0.0.1:0".parse().unwrap(), &VerbalLimits::default(), &SpeechConfig::default());
        // Port 0 cannot be sent to; bind our own to learn the port.
        drop(rx);
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = sock.local_addr().unwrap();
        drop(sock);
        let rx = start(&VerbalSpec::Udp(addr), &VerbalLimits::default(), &SpeechConfig::default()).unwrap();
        let out = UdpSocket::bind("127.0.0.1:0").unwrap();
        out.send_to(b"go there\njump over\n", addr).unwrap();
        out.send_to(&[0xff, 0xfe, 0x00], addr).unwrap();
        let mut got = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(3);
        while got.len() < 3 && Instant::now() < deadline {
            match rx.rx.recv_timeout(Duration::from_millis(500)) {
                Ok(VerbalEvent::Line(_, t)) => got.push(t),
                Ok(VerbalEvent::Malformed) => got.push("<malformed>".into()),
                _ => {}
            }
        }
        assert_eq!(got, ["go there", "jump over", "<malformed>"]);
        // A sender not allowed is refused.
        let limits = VerbalLimits { allow: vec!["127.0.0.2".into()], ..VerbalLimits::default() };
        drop(rx);
        let deadline = Instant::now() + Duration::from_secs(3);
        let rx = loop {
            match start(&VerbalSpec::Udp(addr), &limits, &SpeechConfig::default()) {
                Ok(r) => break r,
                Err(e) if Instant::now() > deadline => panic!("{e}"),
                Err(_) => std::thread::sleep(Duration::from_millis(50)),
            }
        };
        out.send_to(b"go there\n", addr).unwrap();
        let e = rx.rx.recv_timeout(Duration::from_secs(3)).unwrap();
        assert_eq!(e, VerbalEvent::Refused(Refusal::Sender));
    }

    #[test]
    fn a_dropped_udp_reader_stops_and_frees_its_port() {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = sock.local_addr().unwrap();
        drop(sock);
        let input = start(&VerbalSpec::Udp(addr), &VerbalLimits::default(), &SpeechConfig::default()).unwrap();
        assert!(UdpSocket::bind(addr).is_err(), "the reader holds the port");
        drop(input);
        let deadline = Instant::now() + Duration::from_secs(3);
        while UdpSocket::bind(addr).is_err() {
            assert!(Instant::now() < deadline, "the reader thread did not stop");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}
