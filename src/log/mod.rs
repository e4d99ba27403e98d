//! Interaction logs: every luring session, synthetic session and simulator run is one MCAP file.
//!
//! The `lure.*` topics carry the interaction data D = {verbal command, gesture, obstacles, robot state,
//! target goal} in the world frame, JSON-encoded with their JSON schemas stored in the file (schema
//! version [`SCHEMA_VERSION`]). Foxglove topics (`/tf`, `/scene`, `/verbal_log`) carry the same session in
//! Foxglove's well-known schemas so it opens in Foxglove's 3D panel. The README's "Log format" section
//! is the table of topics, fields, units, frames and rates.
//!
//! The writer finishes a zstd chunk and flushes the file at least every second of log time, so a
//! process killed mid-session leaves a file readable up to about a second before; the reader reads
//! such files (no summary, truncated last chunk) with a warning.

pub mod demo;
mod foxglove;
pub mod messages;
mod reader;
mod writer;

pub use messages::*;
pub use reader::{GAP_NS, ReadReport, Session, TopicStats, find_logs, read_session};
pub use writer::{LogWriter, WriterOptions};

use std::path::PathBuf;

/// Topic names.
pub mod topics {
    pub const SESSION: &str = "/lure/session";
    pub const ROBOT_STATE: &str = "/lure/robot_state";
    pub const ROD: &str = "/lure/rod";
    pub const HUMAN: &str = "/lure/human";
    pub const OBSTACLES: &str = "/lure/obstacles";
    pub const VERBAL: &str = "/lure/verbal";
    pub const MARKERS: &str = "/lure/markers";
    pub const TF: &str = "/tf";
    pub const SCENE: &str = "/scene";
    pub const VERBAL_LOG: &str = "/verbal_log";
    /// Live sessions only (their channels are added on first use, so other logs do not change).
    pub const MOCAP_FRAME: &str = "/lure/mocap_frame";
    pub const EVENTS: &str = "/lure/events";
    /// `lure deploy` runs only.
    pub const DEPLOY: &str = "/lure/deploy";
}

/// A log problem, naming the file and, where there is one, the topic.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("cannot create log {path}: {source}")]
    Create {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write log {path}: {message}")]
    Write { path: PathBuf, message: String },
    #[error("cannot read log {path}: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path} is not an MCAP file: {message}")]
    NotMcap { path: PathBuf, message: String },
    #[error("log {path} has no `{topic}` messages; a {kind} log needs them")]
    MissingTopic { path: PathBuf, topic: String, kind: String },
    #[error(
        "log {path}: none of its {undecodable} `{topic}` messages decodes (first: {first}); a {kind} log needs them"
    )]
    UndecodableTopic { path: PathBuf, topic: String, kind: String, undecodable: u64, first: String },
    #[error("log {path} uses lure schema version {found}; this lure reads up to version {supported}")]
    NewerSchema { path: PathBuf, found: u32, supported: u32 },
}
