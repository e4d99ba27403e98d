//! Reading a session back: every `lure.*` topic decoded into time-ordered vectors, with a report of what
//! was odd about the file (truncation, duplicates, out-of-order or undecodable messages).

use super::messages::*;
use super::{LogError, topics};
use mcap::read::{MessageStream, Options};
use rayon::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What one topic looked like.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct TopicStats {
    pub count: u64,
    pub first_ns: u64,
    pub last_ns: u64,
    /// Largest time between consecutive messages, ns.
    pub max_gap_ns: u64,
    /// Gaps between consecutive messages longer than [`GAP_NS`].
    pub gaps: u64,
    /// Exact repeats (same time and bytes) dropped.
    pub duplicates: u64,
    /// Messages that arrived with a time before an earlier one (kept, re-ordered by time).
    pub out_of_order: u64,
    /// Messages that did not decode as the topic's type (skipped).
    pub decode_errors: u64,
}

impl TopicStats {
    pub fn rate_hz(&self) -> f64 {
        let span = self.last_ns.saturating_sub(self.first_ns) as f64 * 1e-9;
        if self.count > 1 && span > 0.0 { (self.count - 1) as f64 / span } else { 0.0 }
    }
}

/// How reading went.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ReadReport {
    pub topics: BTreeMap<String, TopicStats>,
    pub warnings: Vec<String>,
    /// The file ended early (no summary, or a cut-off chunk).
    pub truncated: bool,
}

/// A decoded session. Every vector is sorted by log time (ns).
#[derive(Debug, Clone)]
pub struct Session {
    pub path: PathBuf,
    pub info: SessionInfo,
    pub robot: Vec<(u64, RobotStateMsg)>,
    pub rod: Vec<(u64, RodMsg)>,
    pub human: Vec<(u64, HumanMsg)>,
    pub obstacles: Vec<(u64, ObstaclesMsg)>,
    pub verbal: Vec<(u64, VerbalMsg)>,
    pub markers: Vec<(u64, MarkerMsg)>,
    pub report: ReadReport,
}

impl Session {
    /// Time of the first and last message of any lure topic, ns.
    pub fn span_ns(&self) -> (u64, u64) {
        let all = self.report.topics.values().filter(|s| s.count > 0);
        let first = all.clone().map(|s| s.first_ns).min().unwrap_or(0);
        let last = all.map(|s| s.last_ns).max().unwrap_or(0);
        (first, last)
    }
}

/// A silence longer than this on a topic counts as a gap: 0.5 s, as for a stalled mocap stream.
pub const GAP_NS: u64 = 500_000_000;

const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// Messages of every topic, decoded as they are read.
#[derive(Default)]
struct Collected {
    session: Vec<(u64, SessionInfo)>,
    robot: Vec<(u64, RobotStateMsg)>,
    rod: Vec<(u64, RodMsg)>,
    human: Vec<(u64, HumanMsg)>,
    obstacles: Vec<(u64, ObstaclesMsg)>,
    verbal: Vec<(u64, VerbalMsg)>,
    markers: Vec<(u64, MarkerMsg)>,
    /// Foxglove and unknown topics: time and a hash of the bytes, for counts and duplicates.
    other: BTreeMap<String, Vec<(u64, u64)>>,
    /// Per topic: undecodable messages and the first error.
    bad: BTreeMap<String, (u64, String)>,
}

fn push<T: DeserializeOwned>(
    v: &mut Vec<(u64, T)>,
    bad: &mut BTreeMap<String, (u64, String)>,
    topic: &str,
    t: u64,
    data: &[u8],
) {
    match serde_json::from_slice::<T>(data) {
        Ok(m) => v.push((t, m)),
        Err(e) => {
            let entry = bad.entry(topic.to_string()).or_insert((0, e.to_string()));
            entry.0 += 1;
        }
    }
}

impl Collected {
    fn add(&mut self, topic: &str, t: u64, data: &[u8]) {
        let bad = &mut self.bad;
        match topic {
            topics::SESSION => push(&mut self.session, bad, topic, t, data),
            topics::ROBOT_STATE => push(&mut self.robot, bad, topic, t, data),
            topics::ROD => push(&mut self.rod, bad, topic, t, data),
            topics::HUMAN => push(&mut self.human, bad, topic, t, data),
            topics::OBSTACLES => push(&mut self.obstacles, bad, topic, t, data),
            topics::VERBAL => push(&mut self.verbal, bad, topic, t, data),
            topics::MARKERS => push(&mut self.markers, bad, topic, t, data),
            _ => {
                use std::hash::{Hash, Hasher};
                let mut h = std::collections::hash_map::DefaultHasher::new();
                data.hash(&mut h);
                match self.other.get_mut(topic) {
                    Some(v) => v.push((t, h.finish())),
                    None => {
                        self.other.insert(topic.to_string(), vec![(t, h.finish())]);
                    }
                }
            }
        }
    }

    fn append(&mut self, mut o: Collected) {
        self.session.append(&mut o.session);
        self.robot.append(&mut o.robot);
        self.rod.append(&mut o.rod);
        self.human.append(&mut o.human);
        self.obstacles.append(&mut o.obstacles);
        self.verbal.append(&mut o.verbal);
        self.markers.append(&mut o.markers);
        for (k, mut v) in o.other {
            self.other.entry(k).or_default().append(&mut v);
        }
        for (k, (n, e)) in o.bad {
            self.bad.entry(k).or_insert((0, e)).0 += n;
        }
    }
}

/// Orders a topic's messages by time, dropping exact repeats; fills the counts.
fn order<P: PartialEq>(mut raw: Vec<(u64, P)>, stats: &mut TopicStats) -> Vec<(u64, P)> {
    let mut latest = 0;
    for (t, _) in &raw {
        if *t < latest {
            stats.out_of_order += 1;
        }
        latest = latest.max(*t);
    }
    raw.sort_by_key(|(t, _)| *t);
    let before = raw.len();
    raw.dedup_by(|b, a| a.0 == b.0 && a.1 == b.1);
    stats.duplicates = (before - raw.len()) as u64;
    stats.count = raw.len() as u64;
    stats.first_ns = raw.first().map_or(0, |m| m.0);
    stats.last_ns = raw.last().map_or(0, |m| m.0);
    stats.max_gap_ns = raw.windows(2).map(|w| w[1].0 - w[0].0).max().unwrap_or(0);
    // Gaps only mean something on streams (a message every 0.1 s or more often), not on event topics.
    let mut intervals: Vec<u64> = raw.windows(2).map(|w| w[1].0 - w[0].0).collect();
    intervals.sort_unstable();
    if intervals.get(intervals.len() / 2).is_some_and(|m| *m <= GAP_NS / 5) {
        stats.gaps = intervals.iter().filter(|d| **d > GAP_NS).count() as u64;
    }
    raw
}

/// Reads every message: chunks in parallel through the summary's index when the file has one, else
/// one pass from the start that stops, with a warning, at the first damaged or cut-off record.
fn collect(path: &Path, bytes: &[u8], report: &mut ReadReport) -> Result<Collected, LogError> {
    let summary = match mcap::read::Summary::read(bytes) {
        Ok(Some(s)) if !s.chunk_indexes.is_empty() => Some(s),
        Ok(_) | Err(_) => None,
    };
    if let Some(summary) = summary {
        let parts: Vec<Result<Collected, String>> = summary
            .chunk_indexes
            .par_iter()
            .map(|ci| {
                let mut c = Collected::default();
                for m in summary.stream_chunk(bytes, ci).map_err(|e| e.to_string())? {
                    let m = m.map_err(|e| e.to_string())?;
                    c.add(&m.channel.topic, m.log_time, &m.data);
                }
                Ok(c)
            })
            .collect();
        let mut all = Collected::default();
        for (i, p) in parts.into_iter().enumerate() {
            match p {
                Ok(c) => all.append(c),
                Err(e) => report.warnings.push(format!("chunk {i} is damaged ({e}); its messages are skipped")),
            }
        }
        return Ok(all);
    }
    report.truncated = true;
    report.warnings.push("no summary section: the writer did not finish (killed?); reading what was flushed".into());
    let stream = MessageStream::new_with_options(bytes, Options::IgnoreEndMagic.into())
        .map_err(|e| LogError::NotMcap { path: path.to_path_buf(), message: e.to_string() })?;
    let mut all = Collected::default();
    let mut recovered = 0u64;
    for m in stream {
        match m {
            Ok(m) => {
                all.add(&m.channel.topic, m.log_time, &m.data);
                recovered += 1;
            }
            Err(e) => {
                report
                    .warnings
                    .push(format!("stopped at a damaged or cut-off record ({e}); {recovered} messages recovered"));
                break;
            }
        }
    }
    Ok(all)
}

/// Orders one decoded topic and records its statistics and decode failures in the report.
fn take<T: PartialEq>(
    topic: &str,
    v: Vec<(u64, T)>,
    bad: &BTreeMap<String, (u64, String)>,
    report: &mut ReadReport,
) -> Vec<(u64, T)> {
    let mut stats = TopicStats::default();
    if let Some((n, e)) = bad.get(topic) {
        stats.decode_errors = *n;
        report.warnings.push(format!("{topic}: {n} messages did not decode (first: {e}); skipped"));
    }
    let v = order(v, &mut stats);
    report.topics.insert(topic.to_string(), stats);
    v
}

/// Reads a session log. A truncated file is read as far as it goes, with a warning in the report.
pub fn read_session(path: &Path) -> Result<Session, LogError> {
    let bytes = std::fs::read(path).map_err(|source| LogError::Read { path: path.to_path_buf(), source })?;
    if !bytes.starts_with(MCAP_MAGIC) {
        return Err(LogError::NotMcap {
            path: path.to_path_buf(),
            message: "it does not start with the MCAP magic".into(),
        });
    }
    let mut report = ReadReport::default();
    let c = collect(path, &bytes, &mut report)?;
    let bad = &c.bad;
    let session_msgs = take(topics::SESSION, c.session, bad, &mut report);
    let robot = take(topics::ROBOT_STATE, c.robot, bad, &mut report);
    let rod = take(topics::ROD, c.rod, bad, &mut report);
    let human = take(topics::HUMAN, c.human, bad, &mut report);
    let obstacles = take(topics::OBSTACLES, c.obstacles, bad, &mut report);
    let verbal = take(topics::VERBAL, c.verbal, bad, &mut report);
    let markers = take(topics::MARKERS, c.markers, bad, &mut report);
    for (topic, v) in c.other {
        let mut stats = TopicStats::default();
        order(v, &mut stats);
        report.topics.insert(topic, stats);
    }
    let missing = |topic: &str, kind: &str| LogError::MissingTopic {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        kind: kind.to_string(),
    };
    let Some((_, info)) = session_msgs.into_iter().next() else {
        return Err(missing(topics::SESSION, "lure"));
    };
    if info.schema_version > SCHEMA_VERSION {
        return Err(LogError::NewerSchema {
            path: path.to_path_buf(),
            found: info.schema_version,
            supported: SCHEMA_VERSION,
        });
    }
    let session = Session { path: path.to_path_buf(), info, robot, rod, human, obstacles, verbal, markers, report };
    // What every log of its kind that lure writes holds. Verbal commands are not required (a session in which
    // nobody spoke has no episodes, and says so); a live session holds what the Motive scene streamed.
    let required: &[&str] = match session.info.source {
        SessionSource::Sim => &[topics::ROBOT_STATE],
        SessionSource::Synthetic => &[topics::ROBOT_STATE, topics::ROD, topics::HUMAN, topics::OBSTACLES],
        SessionSource::Live => &[],
    };
    let kind = format!("{:?}", session.info.source).to_lowercase();
    for topic in required {
        if session.report.topics.get(*topic).is_none_or(|s| s.count == 0) {
            if let Some((n, first)) = bad.get(*topic) {
                return Err(LogError::UndecodableTopic {
                    path: path.to_path_buf(),
                    topic: topic.to_string(),
                    kind,
                    undecodable: *n,
                    first: first.clone(),
                });
            }
            return Err(missing(topic, &kind));
        }
    }
    Ok(session)
}

/// The logs at `path`: the file itself, or every `.mcap` below the directory (recursively), in path order.
pub fn find_logs(path: &Path) -> Result<Vec<std::path::PathBuf>, LogError> {
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let read = |p: &Path, source| LogError::Read { path: p.to_path_buf(), source };
    let mut out = Vec::new();
    let mut stack = vec![path.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).map_err(|e| read(&dir, e))? {
            let p = entry.map_err(|e| read(&dir, e))?.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "mcap") {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}
