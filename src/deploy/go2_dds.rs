//! `--robot go2[:IFACE]`: the Unitree Go2's low-level control over DDS, as Unitree's SDK does it. RustDDS
//! (pure Rust RTPS) carries the messages; the robot runs CycloneDDS 0.10.
//!
//! - Before low-level control the robot's own controller (sport mode) is released through its motion
//!   switcher service: `CheckMode` (API 1001) on `rt/api/motion_switcher/request`, `ReleaseMode` (1003)
//!   while a mode is active, the answers on `.../response` (`unitree_api::msg::dds_::Request_` /
//!   `Response_`).
//! - `rt/lowstate` (`unitree_go::msg::dds_::LowState_`): CRC checked, read into the estimator's inputs;
//!   the robot's state age is the age of the latest one accepted.
//! - `rt/lowcmd` (`LowCmd_`): a sender thread repeats the latest command at `go2.lowcmd_hz` (500) on
//!   deadlines; each command carries the CRC the robot checks.

use super::cdr::{self, Reader, Writer};
use super::go2::{Gains, LowCmd, LowState};
use super::robot::{JointCommand, Robot, RobotReading};
use crate::config::Go2Config;
use anyhow::Context;
use rustdds::no_key::{DataReader, DataWriter, Decode, DefaultDecoder, DeserializerAdapter, SerializerAdapter};
use rustdds::policy::{History, Reliability};
use rustdds::{DomainParticipant, DomainParticipantBuilder, QosPolicies, QosPolicyBuilder, RepresentationIdentifier};
use rustdds::{TopicKind, bytes::Bytes};
use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The robot's topics and their types, as its SDK names them.
pub const LOW_CMD_TOPIC: &str = "rt/lowcmd";
pub const LOW_STATE_TOPIC: &str = "rt/lowstate";
pub const LOW_CMD_TYPE: &str = "unitree_go::msg::dds_::LowCmd_";
pub const LOW_STATE_TYPE: &str = "unitree_go::msg::dds_::LowState_";
pub const SWITCHER_REQUEST_TOPIC: &str = "rt/api/motion_switcher/request";
pub const SWITCHER_RESPONSE_TOPIC: &str = "rt/api/motion_switcher/response";
pub const REQUEST_TYPE: &str = "unitree_api::msg::dds_::Request_";
pub const RESPONSE_TYPE: &str = "unitree_api::msg::dds_::Response_";
/// The motion switcher's API: the mode in force, and releasing it.
pub const API_CHECK_MODE: i64 = 1001;
pub const API_RELEASE_MODE: i64 = 1003;

/// A serialized payload as it crossed the wire, with its representation.
#[derive(Debug, Clone)]
pub struct Payload {
    pub bytes: Vec<u8>,
    pub version: cdr::Version,
}

/// Hands payloads to RustDDS as they are: the conversions are ours (`cdr.rs`, `go2.rs`).
pub struct Raw;

const ENCODINGS: [RepresentationIdentifier; 2] = [RepresentationIdentifier::CDR_LE, RepresentationIdentifier::XCDR2_LE];

impl SerializerAdapter<Payload> for Raw {
    type Error = std::convert::Infallible;
    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }
    fn to_bytes(value: &Payload) -> Result<Bytes, Self::Error> {
        Ok(Bytes::from(value.bytes.clone()))
    }
}

impl DeserializerAdapter<Payload> for Raw {
    type Error = std::convert::Infallible;
    type Decoded = Payload;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &ENCODINGS
    }
    fn transform_decoded(decoded: Payload) -> Payload {
        decoded
    }
}

#[derive(Clone)]
pub struct RawDecoder;

impl Decode<'_, Payload> for RawDecoder {
    type Error = std::convert::Infallible;
    fn decode_bytes(self, input: &[u8], encoding: RepresentationIdentifier) -> Result<Payload, Self::Error> {
        let version =
            if encoding == RepresentationIdentifier::XCDR2_LE { cdr::Version::Xcdr2 } else { cdr::Version::Xcdr1 };
        Ok(Payload { bytes: input.to_vec(), version })
    }
}

impl DefaultDecoder<Payload> for Raw {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

/// A motion switcher request (`Request_`: identity {id, api_id}, lease {id}, policy {priority, noreply},
/// parameter, binary), XCDR1.
pub fn encode_request(id: i64, api_id: i64, parameter: &str) -> Vec<u8> {
    let mut w = Writer::default();
    w.i64(id);
    w.i64(api_id);
    w.i64(0);
    w.i32(0);
    w.bool(false);
    w.string(parameter);
    w.bytes(&[]);
    w.buf
}

/// A motion switcher answer: which request, its status code, its data.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    pub id: i64,
    pub api_id: i64,
    pub code: i32,
    pub data: String,
}

/// Reads a `Response_` (identity {id, api_id}, status {code}, data, binary).
pub fn decode_response(payload: &[u8]) -> Result<Response, cdr::DecodeError> {
    let mut r = Reader::new(payload);
    let (id, api_id, code) = (r.i64()?, r.i64()?, r.i32()?);
    let data = r.string()?;
    r.bytes()?;
    Ok(Response { id, api_id, code, data })
}

/// The mode name in a `CheckMode` answer (`{"form": "0", "name": "normal"}`); empty once released.
pub fn mode_name(data: &str) -> anyhow::Result<String> {
    let v: serde_json::Value = serde_json::from_str(data).with_context(|| format!("CheckMode answered `{data}`"))?;
    Ok(v.get("name").and_then(|n| n.as_str()).unwrap_or_default().to_string())
}

/// What the bridge counts.
#[derive(Debug, Default)]
pub struct Counters {
    pub lowcmd_sent: AtomicU64,
    pub lowcmd_late: AtomicU64,
}

/// The Go2 over DDS.
pub struct Go2Dds {
    /// Kept for the readers' and writers' lifetime.
    _participant: DomainParticipant,
    state: DataReader<Payload, Raw>,
    cfg: Go2Config,
    gains: Gains,
    /// The CDR of the command the sender repeats.
    latest: Arc<Mutex<Payload>>,
    counters: Arc<Counters>,
    lowcmd: Option<DataWriter<Payload, Raw>>,
    sender: Option<(JoinHandle<()>, Arc<AtomicBool>)>,
    last: Option<(LowState, Instant)>,
    /// The session clock at an instant (from `advance`), to date readings.
    clock: Option<(f64, Instant)>,
    states: u64,
    refused: u64,
    last_refusal: Option<String>,
    iface: String,
}

/// Reliable (commands, RPC) or best effort (the state, which matches any writer); the readers keep enough
/// history for the 20 ms between two control periods at 500 Hz.
fn qos(reliable: bool) -> QosPolicies {
    let b = QosPolicyBuilder::new().history(History::KeepLast { depth: 32 });
    if reliable {
        b.reliability(Reliability::Reliable { max_blocking_time: rustdds::Duration::from_millis(10) }).build()
    } else {
        b.reliability(Reliability::BestEffort).build()
    }
}

/// The addresses of a network interface given by name, or the address itself.
fn interface_addresses(iface: &str) -> anyhow::Result<Vec<IpAddr>> {
    if let Ok(ip) = iface.parse::<IpAddr>() {
        return Ok(vec![ip]);
    }
    let all = netdev::get_interfaces();
    let found = all.iter().find(|i| i.name == iface).with_context(|| {
        let names: Vec<&str> = all.iter().map(|i| i.name.as_str()).collect();
        format!("--robot go2:{iface}: no such network interface (there are: {})", names.join(", "))
    })?;
    let addrs: Vec<IpAddr> = found.ipv4_addrs().into_iter().map(IpAddr::V4).collect();
    anyhow::ensure!(!addrs.is_empty(), "--robot go2:{iface}: the interface has no IPv4 address");
    Ok(addrs)
}

/// Asks the motion switcher for the mode in force and releases it until none is (Unitree's low-level
/// examples do the same before their first LowCmd).
fn release_sport_mode(participant: &DomainParticipant, cfg: &Go2Config) -> anyhow::Result<()> {
    let request_topic =
        participant.create_topic(SWITCHER_REQUEST_TOPIC.into(), REQUEST_TYPE.into(), &qos(true), TopicKind::NoKey)?;
    let response_topic =
        participant.create_topic(SWITCHER_RESPONSE_TOPIC.into(), RESPONSE_TYPE.into(), &qos(true), TopicKind::NoKey)?;
    let writer =
        participant.create_publisher(&qos(true))?.create_datawriter_no_key::<Payload, Raw>(&request_topic, None)?;
    let mut reader = participant
        .create_subscriber(&qos(true))?
        .create_datareader_no_key::<Payload, Raw>(&response_topic, Some(qos(true)))?;
    let deadline = Instant::now() + Duration::from_secs_f32(cfg.release_timeout_s);
    let base = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(1, |d| d.as_nanos() as i64);
    let mut n = 0i64;
    // One call: the request repeated every 200 ms (discovery takes a moment) until its answer comes.
    let mut call = |api_id: i64| -> anyhow::Result<Option<Response>> {
        n += 1;
        let id = base + n;
        while Instant::now() < deadline {
            let bytes = encode_request(id, api_id, "");
            writer
                .write(Payload { bytes, version: cdr::Version::Xcdr1 }, None)
                .map_err(|e| anyhow::anyhow!("writing {SWITCHER_REQUEST_TOPIC}: {e:?}"))?;
            let resend = Instant::now() + Duration::from_millis(200);
            while Instant::now() < resend {
                while let Ok(Some(s)) = reader.take_next_sample() {
                    if let Ok(r) = decode_response(&s.into_value().bytes)
                        && r.id == id
                    {
                        return Ok(Some(r));
                    }
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        Ok(None)
    };
    let silent = || {
        anyhow::anyhow!(
            "the motion switcher did not answer within {} s (go2.release_timeout_s); set \
             go2.release_sport_mode = false if the robot is already in low-level mode",
            cfg.release_timeout_s
        )
    };
    loop {
        let r = call(API_CHECK_MODE)?.ok_or_else(silent)?;
        anyhow::ensure!(r.code == 0, "CheckMode failed with code {}", r.code);
        let mode = mode_name(&r.data)?;
        if mode.is_empty() {
            return Ok(());
        }
        eprintln!("go2: releasing the robot's mode `{mode}`");
        let r = call(API_RELEASE_MODE)?.ok_or_else(silent)?;
        anyhow::ensure!(r.code == 0, "ReleaseMode failed with code {}", r.code);
        if Instant::now() > deadline {
            anyhow::bail!("mode `{mode}` still in force after {} s (go2.release_timeout_s)", cfg.release_timeout_s);
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

impl Go2Dds {
    /// Joins the robot's DDS domain on `iface` (a name, an address, or empty for every interface), releases
    /// sport mode (unless configured not to) and waits for the first `rt/lowstate`.
    pub fn connect(iface: &str, cfg: &Go2Config) -> anyhow::Result<Self> {
        let mut b = DomainParticipantBuilder::new(cfg.domain_id);
        if !iface.is_empty() {
            b = b.with_only_networks(interface_addresses(iface)?);
        }
        let participant = b.build().context("joining the robot's DDS domain")?;
        let topic = |name: &str, ty: &str| {
            participant
                .create_topic(name.into(), ty.into(), &qos(true), TopicKind::NoKey)
                .with_context(|| format!("DDS topic {name}"))
        };
        let state = participant
            .create_subscriber(&qos(false))?
            .create_datareader_no_key::<Payload, Raw>(&topic(LOW_STATE_TOPIC, LOW_STATE_TYPE)?, Some(qos(false)))?;
        let lowcmd = participant
            .create_publisher(&qos(true))?
            .create_datawriter_no_key::<Payload, Raw>(&topic(LOW_CMD_TOPIC, LOW_CMD_TYPE)?, Some(qos(true)))?;
        if cfg.release_sport_mode {
            release_sport_mode(&participant, cfg).context("releasing sport mode")?;
        }
        let mut me = Self {
            _participant: participant,
            state,
            cfg: cfg.clone(),
            gains: Gains::per_kind(cfg.kp_nm_per_rad, cfg.kd_nm_s_per_rad),
            latest: Arc::new(Mutex::new(Payload {
                bytes: LowCmd::damping(cfg.damping_kd_nm_s_per_rad).to_cdr(),
                version: cdr::Version::Xcdr1,
            })),
            counters: Arc::default(),
            lowcmd: Some(lowcmd),
            sender: None,
            last: None,
            clock: None,
            states: 0,
            refused: 0,
            last_refusal: None,
            iface: if iface.is_empty() { "every interface".into() } else { iface.into() },
        };
        let wait = Instant::now() + Duration::from_secs_f32(cfg.first_state_timeout_s);
        while me.last.is_none() {
            me.drain();
            if Instant::now() > wait {
                let why =
                    me.last_refusal.as_deref().map_or(String::new(), |r| format!(" ({} refused: {r})", me.refused));
                anyhow::bail!(
                    "no LowState on {LOW_STATE_TOPIC} within {} s on {}{why}: is the robot on this network?",
                    cfg.first_state_timeout_s,
                    me.iface
                );
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        Ok(me)
    }

    /// Takes every LowState that arrived; keeps the latest accepted.
    fn drain(&mut self) {
        while let Ok(Some(s)) = self.state.take_next_sample() {
            let p = s.into_value();
            match LowState::from_cdr(&p.bytes, p.version) {
                Ok(state) => {
                    self.last = Some((state, Instant::now()));
                    self.states += 1;
                }
                Err(e) => {
                    self.refused += 1;
                    self.last_refusal = Some(e.to_string());
                }
            }
        }
    }

    /// Starts repeating the latest command at `lowcmd_hz`, on deadlines (the first `send`).
    fn start_sender(&mut self) -> anyhow::Result<()> {
        let Some(writer) = self.lowcmd.take() else { return Ok(()) };
        let stop = Arc::new(AtomicBool::new(false));
        let (latest, counters, stop2) = (self.latest.clone(), self.counters.clone(), stop.clone());
        let period = Duration::from_secs_f64(1.0 / f64::from(self.cfg.lowcmd_hz));
        let handle = std::thread::Builder::new()
            .name("go2-lowcmd".into())
            .spawn(move || {
                let mut next = Instant::now();
                while !stop2.load(Ordering::Relaxed) {
                    let payload = latest.lock().map(|p| p.clone()).ok();
                    if let Some(p) = payload
                        && writer.write(p, Some(rustdds::Timestamp::now())).is_ok()
                    {
                        counters.lowcmd_sent.fetch_add(1, Ordering::Relaxed);
                    }
                    next += period;
                    let now = Instant::now();
                    if next > now {
                        std::thread::sleep(next - now);
                    } else {
                        counters.lowcmd_late.fetch_add(1, Ordering::Relaxed);
                        next = now;
                    }
                }
            })
            .context("starting the LowCmd sender")?;
        self.sender = Some((handle, stop));
        Ok(())
    }

    /// LowCmd written so far, and how many of their periods started late.
    pub fn commands_sent(&self) -> (u64, u64) {
        (self.counters.lowcmd_sent.load(Ordering::Relaxed), self.counters.lowcmd_late.load(Ordering::Relaxed))
    }

    /// LowState accepted and refused (a bad CRC, a short payload) so far.
    pub fn states_read(&self) -> (u64, u64) {
        (self.states, self.refused)
    }
}

impl Robot for Go2Dds {
    fn name(&self) -> String {
        format!("go2 (Unitree Go2 over DDS on {}, domain {})", self.iface, self.cfg.domain_id)
    }

    fn advance(&mut self, t_s: f64, _max_steps: usize) -> anyhow::Result<usize> {
        self.clock = Some((t_s, Instant::now()));
        Ok(0)
    }

    fn read(&mut self) -> anyhow::Result<RobotReading> {
        self.drain();
        let (state, at) = self.last.as_ref().context("no LowState yet")?;
        // The reading is dated by its arrival on the session clock: its age is what the watchdog sees.
        let t_s = self.clock.map_or(0.0, |(t, now)| t - now.saturating_duration_since(*at).as_secs_f64());
        Ok(RobotReading { proprio: state.proprioception(self.cfg.contact_threshold), mocap: Vec::new(), t_s })
    }

    fn send(&mut self, cmd: &JointCommand) -> anyhow::Result<()> {
        let c = match cmd {
            JointCommand::Targets(t) => LowCmd::from_targets(t, &self.gains),
            JointCommand::Damp => LowCmd::damping(self.cfg.damping_kd_nm_s_per_rad),
        };
        let bytes = c.to_cdr();
        if let Ok(mut p) = self.latest.lock() {
            p.bytes = bytes;
        }
        self.start_sender()
    }

    fn own_mocap(&self) -> bool {
        false
    }

    fn status(&self) -> Option<String> {
        let (sent, late) = self.commands_sent();
        Some(format!("lowcmd {sent} sent ({late} late), lowstate {} ({} refused)", self.states, self.refused))
    }
}

impl Drop for Go2Dds {
    /// The last command (damping, after any run) is repeated a little longer, then the sender stops.
    fn drop(&mut self) {
        if let Some((handle, stop)) = self.sender.take() {
            std::thread::sleep(Duration::from_millis(50));
            stop.store(true, Ordering::Relaxed);
            let _ = handle.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_and_responses_have_the_sdk_s_layout() {
        let b = encode_request(7, API_RELEASE_MODE, "");
        // identity (2 x i64), lease (i64), priority (i32), noreply, the empty string (length 1, NUL), the empty
        // sequence (aligned to 4).
        assert_eq!(b.len(), 24 + 4 + 1 + 3 + 4 + 1 + 3 + 4);
        assert_eq!(&b[8..16], &API_RELEASE_MODE.to_le_bytes());
        let mut w = Writer::default();
        w.i64(7);
        w.i64(API_CHECK_MODE);
        w.i32(0);
        w.string(r#"{"form":"0","name":"normal"}"#);
        w.bytes(&[]);
        let r = decode_response(&w.buf).unwrap();
        assert_eq!((r.id, r.api_id, r.code), (7, API_CHECK_MODE, 0));
        assert_eq!(mode_name(&r.data).unwrap(), "normal");
        assert_eq!(mode_name(r#"{"form":"0","name":""}"#).unwrap(), "");
        assert!(mode_name("garbage").is_err());
        assert!(decode_response(&w.buf[..20]).is_err());
    }
}
