//! [`LogWriter`]: writes a session to MCAP as it happens.

use super::foxglove::{self, FrameTransform, Log};
use super::messages::*;
use super::{LogError, topics};
use mcap::records::MessageHeader;
use schemars::JsonSchema;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// How the writer chunks and flushes.
#[derive(Debug, Clone, Copy)]
pub struct WriterOptions {
    /// Finish the current chunk and flush the file at least this often, in log time, ns. Default 1 s:
    /// what a crash can lose.
    pub flush_interval_ns: u64,
    /// Chunks close when they reach this many uncompressed bytes. Default 1 MiB.
    pub chunk_size_bytes: u64,
    /// `/scene` (Foxglove drawing) at most this often, ns. Default 0.1 s (10 Hz).
    pub scene_interval_ns: u64,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self { flush_interval_ns: 1_000_000_000, chunk_size_bytes: 1 << 20, scene_interval_ns: 100_000_000 }
    }
}

struct Channels {
    session: u16,
    robot_state: u16,
    rod: u16,
    human: u16,
    obstacles: u16,
    verbal: u16,
    markers: u16,
    tf: u16,
    scene: u16,
    verbal_log: u16,
    /// Added on first use.
    mocap_frame: Option<u16>,
    events: Option<u16>,
    deploy: Option<u16>,
}

/// Writes one session. Call [`LogWriter::finish`] at the end; a dropped writer also finishes the file.
pub struct LogWriter {
    mcap: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    ch: Channels,
    opts: WriterOptions,
    sequence: u32,
    buf: Vec<u8>,
    last_flush_ns: Option<u64>,
    last_scene_ns: Option<u64>,
    obstacles: Vec<ObstacleMsg>,
    rod: Option<RodMsg>,
    human: Option<HumanMsg>,
    messages: u64,
}

fn schema_json<T: JsonSchema>() -> Vec<u8> {
    serde_json::to_vec(&schemars::schema_for!(T)).unwrap_or_default()
}

impl LogWriter {
    /// Creates `path` and writes the session header at `t_ns`.
    pub fn create(path: &Path, info: &SessionInfo, t_ns: u64, opts: WriterOptions) -> Result<Self, LogError> {
        let file = File::create(path).map_err(|source| LogError::Create { path: path.to_path_buf(), source })?;
        let write_err = |e: mcap::McapError| LogError::Write { path: path.to_path_buf(), message: e.to_string() };
        let mut mcap = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(opts.chunk_size_bytes))
            .profile("lure")
            .library(format!("lure {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(write_err)?;
        let none = BTreeMap::new();
        let channel = |mcap: &mut mcap::Writer<_>, topic: &str, schema: &str, data: &[u8]| -> Result<u16, LogError> {
            let sid = mcap.add_schema(schema, "jsonschema", data).map_err(write_err)?;
            mcap.add_channel(sid, topic, "json", &none).map_err(write_err)
        };
        let ch = Channels {
            session: channel(&mut mcap, topics::SESSION, "lure.SessionInfo", &schema_json::<SessionInfo>())?,
            robot_state: channel(&mut mcap, topics::ROBOT_STATE, "lure.RobotState", &schema_json::<RobotStateMsg>())?,
            rod: channel(&mut mcap, topics::ROD, "lure.Rod", &schema_json::<RodMsg>())?,
            human: channel(&mut mcap, topics::HUMAN, "lure.Human", &schema_json::<HumanMsg>())?,
            obstacles: channel(&mut mcap, topics::OBSTACLES, "lure.Obstacles", &schema_json::<ObstaclesMsg>())?,
            verbal: channel(&mut mcap, topics::VERBAL, "lure.VerbalCommand", &schema_json::<VerbalMsg>())?,
            markers: channel(&mut mcap, topics::MARKERS, "lure.Marker", &schema_json::<MarkerMsg>())?,
            tf: channel(&mut mcap, topics::TF, "foxglove.FrameTransform", foxglove::FRAME_TRANSFORM_SCHEMA.as_bytes())?,
            scene: channel(&mut mcap, topics::SCENE, "foxglove.SceneUpdate", foxglove::SCENE_UPDATE_SCHEMA.as_bytes())?,
            verbal_log: channel(&mut mcap, topics::VERBAL_LOG, "foxglove.Log", foxglove::LOG_SCHEMA.as_bytes())?,
            mocap_frame: None,
            events: None,
            deploy: None,
        };
        let mut w = Self {
            mcap,
            path: path.to_path_buf(),
            ch,
            opts,
            sequence: 0,
            buf: Vec::with_capacity(4096),
            last_flush_ns: None,
            last_scene_ns: None,
            obstacles: Vec::new(),
            rod: None,
            human: None,
            messages: 0,
        };
        w.put(w.ch.session, t_ns, info)?;
        // The header is on disk before anything else happens.
        w.flush()?;
        w.last_flush_ns = Some(t_ns);
        Ok(w)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far (all topics).
    pub fn messages(&self) -> u64 {
        self.messages
    }

    fn put<T: Serialize>(&mut self, channel_id: u16, t_ns: u64, msg: &T) -> Result<(), LogError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg)
            .map_err(|e| LogError::Write { path: self.path.clone(), message: e.to_string() })?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader { channel_id, sequence: self.sequence, log_time: t_ns, publish_time: t_ns };
        self.mcap
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| LogError::Write { path: self.path.clone(), message: e.to_string() })?;
        self.messages += 1;
        match self.last_flush_ns {
            Some(last) if t_ns < last.saturating_add(self.opts.flush_interval_ns) => Ok(()),
            _ => {
                self.last_flush_ns = Some(t_ns);
                self.flush()
            }
        }
    }

    /// Finishes the current chunk and flushes it to disk.
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.mcap.flush().map_err(|e| LogError::Write { path: self.path.clone(), message: e.to_string() })
    }

    /// Robot state, with the matching `/tf` world -> base.
    pub fn robot_state(&mut self, t_ns: u64, s: &RobotStateMsg) -> Result<(), LogError> {
        self.put(self.ch.robot_state, t_ns, s)?;
        self.put(self.ch.tf, t_ns, &FrameTransform::world_from_base(t_ns, s))
    }

    pub fn rod(&mut self, t_ns: u64, r: &RodMsg) -> Result<(), LogError> {
        self.put(self.ch.rod, t_ns, r)?;
        self.rod = Some(r.clone());
        self.maybe_scene(t_ns)
    }

    pub fn human(&mut self, t_ns: u64, h: &HumanMsg) -> Result<(), LogError> {
        self.put(self.ch.human, t_ns, h)?;
        self.human = Some(h.clone());
        self.maybe_scene(t_ns)
    }

    pub fn obstacles(&mut self, t_ns: u64, o: &ObstaclesMsg) -> Result<(), LogError> {
        self.put(self.ch.obstacles, t_ns, o)?;
        self.obstacles = o.obstacles.clone();
        // Obstacles always redraw at once.
        self.last_scene_ns = None;
        self.maybe_scene(t_ns)
    }

    /// A verbal command, logged at `t_ns` (normally its end time), with its `/verbal_log` line.
    pub fn verbal(&mut self, t_ns: u64, v: &VerbalMsg) -> Result<(), LogError> {
        self.put(self.ch.verbal, t_ns, v)?;
        self.put(self.ch.verbal_log, t_ns, &Log::verbal(t_ns, v))
    }

    pub fn marker(&mut self, t_ns: u64, m: &MarkerMsg) -> Result<(), LogError> {
        self.put(self.ch.markers, t_ns, m)
    }

    /// A channel added on first use.
    fn lazy_channel(&mut self, topic: &str, schema: &str, data: &[u8]) -> Result<u16, LogError> {
        let path = self.path.clone();
        let err = |e: mcap::McapError| LogError::Write { path: path.clone(), message: e.to_string() };
        let sid = self.mcap.add_schema(schema, "jsonschema", data).map_err(err)?;
        self.mcap.add_channel(sid, topic, "json", &std::collections::BTreeMap::new()).map_err(err)
    }

    /// The mocap frame a live record tick used (`/lure/mocap_frame`).
    pub fn mocap_frame(&mut self, t_ns: u64, m: &MocapFrameMsg) -> Result<(), LogError> {
        let id = match self.ch.mocap_frame {
            Some(id) => id,
            None => {
                let id = self.lazy_channel(topics::MOCAP_FRAME, "lure.MocapFrame", &schema_json::<MocapFrameMsg>())?;
                *self.ch.mocap_frame.insert(id)
            }
        };
        self.put(id, t_ns, m)
    }

    /// One control period of `lure deploy` (`/lure/deploy`).
    pub fn deploy_tick(&mut self, t_s_ns: u64, m: &DeployTickMsg) -> Result<(), LogError> {
        let id = match self.ch.deploy {
            Some(id) => id,
            None => {
                let id = self.lazy_channel(topics::DEPLOY, "lure.DeployTick", &schema_json::<DeployTickMsg>())?;
                *self.ch.deploy.insert(id)
            }
        };
        self.put(id, t_s_ns, m)
    }

    /// A session event (`/lure/events`, a Foxglove log line): the stream stopped, resumed, a set-up warning.
    pub fn event(&mut self, t_ns: u64, level: u8, name: &str, message: &str) -> Result<(), LogError> {
        let id = match self.ch.events {
            Some(id) => id,
            None => {
                let id = self.lazy_channel(topics::EVENTS, "foxglove.Log", foxglove::LOG_SCHEMA.as_bytes())?;
                *self.ch.events.insert(id)
            }
        };
        self.put(id, t_ns, &Log::event(t_ns, level, name, message))
    }

    fn maybe_scene(&mut self, t_ns: u64) -> Result<(), LogError> {
        if let Some(last) = self.last_scene_ns
            && t_ns < last.saturating_add(self.opts.scene_interval_ns)
        {
            return Ok(());
        }
        self.last_scene_ns = Some(t_ns);
        let update = foxglove::scene_update(t_ns, &self.obstacles, self.rod.as_ref(), self.human.as_ref());
        self.put(self.ch.scene, t_ns, &update)
    }

    /// Writes the summary and indexes and closes the file.
    pub fn finish(mut self) -> Result<u64, LogError> {
        self.mcap.finish().map_err(|e| LogError::Write { path: self.path.clone(), message: e.to_string() })?;
        Ok(self.messages)
    }
}
