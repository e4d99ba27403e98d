//! The OptiTrack NatNet wire format (Motive 3.x and 4.x): message framing, SERVERINFO, MODELDEF and
//! FRAMEOFDATA decoding, and the matching encoder (used by our loopback server in tests and by
//! `lure collect --mocap` tests; it writes exactly what the decoder reads).
//!
//! Every datagram starts with a little-endian u16 message id and a u16 payload size. The FRAMEOFDATA
//! layout depends on the server's NatNet version (announced in SERVERINFO): 3.0 added the camera and
//! transmit clock stamps and marker residuals, 4.1 added the asset section and a byte size after each
//! section's count. Nothing here panics on bad input: a datagram that is short, longer than it says, or
//! malformed is an error naming what was being read and where.

use thiserror::Error;

pub const CONNECT: u16 = 0;
pub const SERVERINFO: u16 = 1;
pub const REQUEST: u16 = 2;
pub const RESPONSE: u16 = 3;
pub const REQUEST_MODELDEF: u16 = 4;
pub const MODELDEF: u16 = 5;
pub const REQUEST_FRAMEOFDATA: u16 = 6;
pub const FRAMEOFDATA: u16 = 7;
pub const MESSAGESTRING: u16 = 8;
pub const DISCONNECT: u16 = 9;
pub const KEEPALIVE: u16 = 10;
pub const UNRECOGNIZED: u16 = 100;

/// Default ports and group (Motive's defaults).
pub const COMMAND_PORT: u16 = 1510;
pub const DATA_PORT: u16 = 1511;
pub const MULTICAST_GROUP: [u8; 4] = [239, 255, 42, 99];
/// Largest datagram Motive sends (NatNet's MAX_PACKETSIZE).
pub const MAX_PACKET: usize = 65503;

/// Why a datagram could not be decoded.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NatNetError {
    #[error("datagram of {0} bytes is shorter than the 4-byte header")]
    NoHeader(usize),
    #[error("datagram of {0} bytes is larger than NatNet's largest packet ({MAX_PACKET} bytes)")]
    Oversized(usize),
    #[error("message {id}: header says {declared} payload bytes, datagram has {actual}")]
    SizeMismatch { id: u16, declared: usize, actual: usize },
    #[error("message {id}: truncated while reading {what} at payload byte {offset}")]
    Truncated { id: u16, what: &'static str, offset: usize },
    #[error("message {id}: {what} count {count} at payload byte {offset} cannot fit in the datagram")]
    BadCount { id: u16, what: &'static str, count: i64, offset: usize },
    #[error("message {id}: string at payload byte {offset} is not terminated")]
    BadString { id: u16, offset: usize },
    #[error("message {id}: unknown data description type {kind} (NatNet {version}) at payload byte {offset}")]
    UnknownDescription { id: u16, kind: i32, version: Version, offset: usize },
    #[error("NatNet {0} is not supported (lure speaks NatNet 3.0 to 4.x, Motive 2.2 and later)")]
    UnsupportedVersion(Version),
}

/// A NatNet version: major, minor, build, revision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Version(pub [u8; 4]);

impl Version {
    pub const V3_0: Version = Version([3, 0, 0, 0]);
    pub const V3_1: Version = Version([3, 1, 0, 0]);
    pub const V4_0: Version = Version([4, 0, 0, 0]);
    pub const V4_1: Version = Version([4, 1, 0, 0]);

    pub fn major(self) -> u8 {
        self.0[0]
    }
    fn at_least(self, major: u8, minor: u8) -> bool {
        (self.0[0], self.0[1]) >= (major, minor)
    }
    /// Whether this decoder reads frames of this version.
    pub fn check_supported(self) -> Result<(), NatNetError> {
        if self.at_least(3, 0) && self.0[0] <= 4 { Ok(()) } else { Err(NatNetError::UnsupportedVersion(self)) }
    }
}

impl std::fmt::Display for Version {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}.{}.{}", self.0[0], self.0[1], self.0[2], self.0[3])
    }
}

/// SERVERINFO: who is streaming, and how.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ServerInfo {
    pub app_name: String,
    pub app_version: Version,
    pub natnet_version: Version,
    /// NatNet 3.0+: where frames are sent from, and whether by multicast.
    pub high_res_clock_hz: Option<u64>,
    pub data_port: Option<u16>,
    pub multicast: Option<bool>,
    pub multicast_group: Option<[u8; 4]>,
}

/// A rigid body (or skeleton bone) description from MODELDEF.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RigidBodyDef {
    pub name: String,
    pub id: i32,
    /// -1 (or 0 for bones) when there is no parent.
    pub parent_id: i32,
    /// Offset from the parent, m, Motive axes.
    pub offset_m: [f32; 3],
}

/// A skeleton description: its bones, with their parents.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkeletonDef {
    pub name: String,
    pub id: i32,
    pub bones: Vec<RigidBodyDef>,
}

/// MODELDEF: the names behind the ids of FRAMEOFDATA.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelDef {
    pub marker_sets: Vec<(String, Vec<String>)>,
    pub rigid_bodies: Vec<RigidBodyDef>,
    pub skeletons: Vec<SkeletonDef>,
    /// Datasets of other kinds (force plates, devices, cameras, assets) that were skipped.
    pub skipped: usize,
}

/// One rigid body (or bone) in a frame, Motive axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigidBodyData {
    pub id: i32,
    pub position_m: [f32; 3],
    pub orientation_xyzw: [f32; 4],
    pub mean_error_m: f32,
    /// Bit 0 of the params: the body is tracked in this frame.
    pub tracked: bool,
}

/// One skeleton in a frame; bone ids are `skeleton_id << 16 | bone_id`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkeletonData {
    pub id: i32,
    pub bones: Vec<RigidBodyData>,
}

/// A labeled marker.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LabeledMarker {
    pub id: i32,
    pub position_m: [f32; 3],
    pub size_m: f32,
    pub params: i16,
    pub residual: f32,
}

/// FRAMEOFDATA, the sections lure uses (marker sets, force plates and devices are read past).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameOfData {
    pub frame_number: i32,
    pub rigid_bodies: Vec<RigidBodyData>,
    pub skeletons: Vec<SkeletonData>,
    pub labeled_markers: Vec<LabeledMarker>,
    pub timecode: u32,
    pub timecode_sub: u32,
    /// Seconds since Motive started streaming.
    pub timestamp_s: f64,
    /// NatNet 3.0+ high-resolution clock stamps (mid-exposure, data received, transmit).
    pub camera_mid_exposure: u64,
    pub camera_data_received: u64,
    pub transmit: u64,
    pub params: i16,
}

/// A decoded datagram.
#[derive(Debug, Clone, PartialEq)]
pub enum Packet {
    ServerInfo(ServerInfo),
    ModelDef(ModelDef),
    Frame(FrameOfData),
    MessageString(String),
    Response(Vec<u8>),
    KeepAlive,
    Unrecognized,
    /// A message lure does not read (a client's request, for example).
    Other(u16),
}

/// Splits the header off a datagram: (message id, payload).
pub fn split(datagram: &[u8]) -> Result<(u16, &[u8]), NatNetError> {
    if datagram.len() < 4 {
        return Err(NatNetError::NoHeader(datagram.len()));
    }
    if datagram.len() > MAX_PACKET + 4 {
        return Err(NatNetError::Oversized(datagram.len()));
    }
    let id = u16::from_le_bytes([datagram[0], datagram[1]]);
    let declared = usize::from(u16::from_le_bytes([datagram[2], datagram[3]]));
    let actual = datagram.len() - 4;
    if declared != actual {
        return Err(NatNetError::SizeMismatch { id, declared, actual });
    }
    Ok((id, &datagram[4..]))
}

/// Decodes one datagram from a server speaking `version` (SERVERINFO and strings need no version).
pub fn decode(datagram: &[u8], version: Version) -> Result<Packet, NatNetError> {
    let (id, payload) = split(datagram)?;
    let mut r = Reader { id, buf: payload, pos: 0 };
    Ok(match id {
        SERVERINFO => Packet::ServerInfo(read_server_info(&mut r)?),
        MODELDEF => {
            version.check_supported()?;
            Packet::ModelDef(read_modeldef(&mut r, version)?)
        }
        FRAMEOFDATA => {
            version.check_supported()?;
            Packet::Frame(read_frame(&mut r, version)?)
        }
        MESSAGESTRING => Packet::MessageString(r.string()?),
        RESPONSE => Packet::Response(payload.to_vec()),
        KEEPALIVE => Packet::KeepAlive,
        UNRECOGNIZED => Packet::Unrecognized,
        other => Packet::Other(other),
    })
}

struct Reader<'a> {
    id: u16,
    buf: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize, what: &'static str) -> Result<&[u8], NatNetError> {
        if self.buf.len() - self.pos < n {
            return Err(NatNetError::Truncated { id: self.id, what, offset: self.pos });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn arr<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], NatNetError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, what)?);
        Ok(a)
    }
    fn i32(&mut self, what: &'static str) -> Result<i32, NatNetError> {
        Ok(i32::from_le_bytes(self.arr(what)?))
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, NatNetError> {
        Ok(u32::from_le_bytes(self.arr(what)?))
    }
    fn i16(&mut self, what: &'static str) -> Result<i16, NatNetError> {
        Ok(i16::from_le_bytes(self.arr(what)?))
    }
    fn u64(&mut self, what: &'static str) -> Result<u64, NatNetError> {
        Ok(u64::from_le_bytes(self.arr(what)?))
    }
    fn f32(&mut self, what: &'static str) -> Result<f32, NatNetError> {
        Ok(f32::from_le_bytes(self.arr(what)?))
    }
    fn f64(&mut self, what: &'static str) -> Result<f64, NatNetError> {
        Ok(f64::from_le_bytes(self.arr(what)?))
    }
    fn vec3(&mut self, what: &'static str) -> Result<[f32; 3], NatNetError> {
        Ok([self.f32(what)?, self.f32(what)?, self.f32(what)?])
    }
    /// A count of items at least `min_item_bytes` each: refused when they could not fit in what is left.
    fn count(&mut self, what: &'static str, min_item_bytes: usize) -> Result<usize, NatNetError> {
        let offset = self.pos;
        let n = self.i32(what)?;
        let left = self.buf.len() - self.pos;
        if n < 0 || (n as usize).saturating_mul(min_item_bytes.max(1)) > left {
            return Err(NatNetError::BadCount { id: self.id, what, count: i64::from(n), offset });
        }
        Ok(n as usize)
    }
    /// A null-terminated string.
    fn string(&mut self) -> Result<String, NatNetError> {
        let rest = &self.buf[self.pos..];
        let end = rest.iter().position(|b| *b == 0).ok_or(NatNetError::BadString { id: self.id, offset: self.pos })?;
        let s = String::from_utf8_lossy(&rest[..end]).into_owned();
        self.pos += end + 1;
        Ok(s)
    }
    /// A fixed-size, null-padded string field.
    fn fixed_string(&mut self, n: usize, what: &'static str) -> Result<String, NatNetError> {
        let raw = self.take(n, what)?;
        let end = raw.iter().position(|b| *b == 0).unwrap_or(n);
        Ok(String::from_utf8_lossy(&raw[..end]).into_owned())
    }
    fn skip(&mut self, n: usize, what: &'static str) -> Result<(), NatNetError> {
        self.take(n, what).map(|_| ())
    }
}

fn read_server_info(r: &mut Reader) -> Result<ServerInfo, NatNetError> {
    let app_name = r.fixed_string(256, "server name")?;
    let app_version = Version(r.arr("server version")?);
    let natnet_version = Version(r.arr("NatNet version")?);
    let mut info = ServerInfo { app_name, app_version, natnet_version, ..ServerInfo::default() };
    if r.buf.len() - r.pos >= 8 + 2 + 1 + 4 {
        info.high_res_clock_hz = Some(r.u64("clock frequency")?);
        info.data_port = Some(u16::from_le_bytes(r.arr("data port")?));
        info.multicast = Some(r.arr::<1>("multicast flag")?[0] != 0);
        info.multicast_group = Some(r.arr("multicast group")?);
    }
    Ok(info)
}

fn read_rigid_body_def(r: &mut Reader, v: Version) -> Result<RigidBodyDef, NatNetError> {
    let name = r.string()?;
    let id = r.i32("rigid body id")?;
    let parent_id = r.i32("rigid body parent id")?;
    let offset_m = r.vec3("rigid body offset")?;
    // NatNet 3.0+: the body's markers (positions and required labels; 4.0+ also names).
    let markers = r.count("rigid body markers", 16)?;
    r.skip(markers * 12, "rigid body marker positions")?;
    r.skip(markers * 4, "rigid body marker labels")?;
    if v.at_least(4, 0) {
        for _ in 0..markers {
            r.string()?;
        }
    }
    Ok(RigidBodyDef { name, id, parent_id, offset_m })
}

fn read_modeldef(r: &mut Reader, v: Version) -> Result<ModelDef, NatNetError> {
    let mut m = ModelDef::default();
    let datasets = r.count("datasets", 8)?;
    for _ in 0..datasets {
        let kind_at = r.pos;
        let kind = r.i32("dataset type")?;
        let size = if v.at_least(4, 1) { Some(r.count("dataset size", 1)?) } else { None };
        let start = r.pos;
        match kind {
            0 => {
                let name = r.string()?;
                let n = r.count("marker names", 1)?;
                let names = (0..n).map(|_| r.string()).collect::<Result<_, _>>()?;
                m.marker_sets.push((name, names));
            }
            1 => m.rigid_bodies.push(read_rigid_body_def(r, v)?),
            2 => {
                let name = r.string()?;
                let id = r.i32("skeleton id")?;
                let n = r.count("skeleton bones", 24)?;
                let bones = (0..n).map(|_| read_rigid_body_def(r, v)).collect::<Result<_, _>>()?;
                m.skeletons.push(SkeletonDef { name, id, bones });
            }
            _ => match size {
                Some(_) => m.skipped += 1,
                None => return Err(NatNetError::UnknownDescription { id: r.id, kind, version: v, offset: kind_at }),
            },
        }
        // 4.1+: the size says where the next dataset starts, whatever this one held.
        if let Some(size) = size {
            r.pos = start;
            r.skip(size, "dataset")?;
        }
    }
    Ok(m)
}

fn read_rigid_body(r: &mut Reader) -> Result<RigidBodyData, NatNetError> {
    let id = r.i32("rigid body id")?;
    let position_m = r.vec3("rigid body position")?;
    let q = [r.f32("orientation")?, r.f32("orientation")?, r.f32("orientation")?, r.f32("orientation")?];
    let mean_error_m = r.f32("rigid body error")?;
    let params = r.i16("rigid body params")?;
    Ok(RigidBodyData { id, position_m, orientation_xyzw: q, mean_error_m, tracked: params & 1 != 0 })
}

/// 4.1+: the byte size written after a section's count.
fn section_size(r: &mut Reader, v: Version) -> Result<(), NatNetError> {
    if v.at_least(4, 1) {
        r.i32("section size")?;
    }
    Ok(())
}

const RIGID_BODY_BYTES: usize = 4 + 12 + 16 + 4 + 2;
/// A labeled (or asset) marker: id, position, size, params, residual.
const MARKER_BYTES: usize = 4 + 12 + 4 + 2 + 4;

fn read_frame(r: &mut Reader, v: Version) -> Result<FrameOfData, NatNetError> {
    let mut f = FrameOfData { frame_number: r.i32("frame number")?, ..FrameOfData::default() };
    // Marker sets: name, then points.
    let sets = r.count("marker sets", 5)?;
    section_size(r, v)?;
    for _ in 0..sets {
        r.string()?;
        let n = r.count("marker set markers", 12)?;
        r.skip(n * 12, "marker set markers")?;
    }
    let legacy = r.count("unlabeled markers", 12)?;
    section_size(r, v)?;
    r.skip(legacy * 12, "unlabeled markers")?;
    let bodies = r.count("rigid bodies", RIGID_BODY_BYTES)?;
    section_size(r, v)?;
    for _ in 0..bodies {
        f.rigid_bodies.push(read_rigid_body(r)?);
    }
    let skeletons = r.count("skeletons", 8)?;
    section_size(r, v)?;
    for _ in 0..skeletons {
        let id = r.i32("skeleton id")?;
        let n = r.count("skeleton bones", RIGID_BODY_BYTES)?;
        let bones = (0..n).map(|_| read_rigid_body(r)).collect::<Result<_, _>>()?;
        f.skeletons.push(SkeletonData { id, bones });
    }
    if v.at_least(4, 1) {
        let assets = r.count("assets", 12)?;
        section_size(r, v)?;
        for _ in 0..assets {
            r.i32("asset id")?;
            let n = r.count("asset rigid bodies", RIGID_BODY_BYTES)?;
            for _ in 0..n {
                read_rigid_body(r)?;
            }
            let n = r.count("asset markers", MARKER_BYTES)?;
            r.skip(n * MARKER_BYTES, "asset markers")?;
        }
    }
    let labeled = r.count("labeled markers", MARKER_BYTES)?;
    section_size(r, v)?;
    for _ in 0..labeled {
        f.labeled_markers.push(LabeledMarker {
            id: r.i32("marker id")?,
            position_m: r.vec3("marker position")?,
            size_m: r.f32("marker size")?,
            params: r.i16("marker params")?,
            residual: r.f32("marker residual")?,
        });
    }
    for what in ["force plates", "devices"] {
        let n = r.count(what, 8)?;
        section_size(r, v)?;
        for _ in 0..n {
            r.i32("id")?;
            let channels = r.count("channels", 4)?;
            for _ in 0..channels {
                let frames = r.count("channel frames", 4)?;
                r.skip(frames * 4, "channel values")?;
            }
        }
    }
    f.timecode = r.u32("timecode")?;
    f.timecode_sub = r.u32("timecode subframe")?;
    f.timestamp_s = r.f64("timestamp")?;
    f.camera_mid_exposure = r.u64("mid-exposure stamp")?;
    f.camera_data_received = r.u64("data-received stamp")?;
    f.transmit = r.u64("transmit stamp")?;
    if v.at_least(4, 1) {
        r.u32("precision timestamp")?;
        r.u32("precision timestamp fraction")?;
    }
    f.params = r.i16("frame params")?;
    // The end-of-data tag (0) is optional in practice: some servers stop right after the params.
    Ok(f)
}

/// The encoder: what a NatNet server sends. It writes every section (empty where lure has no data), so
/// the decoder is tested on the full layout.
pub mod encode {
    use super::*;

    fn finish(id: u16, payload: Vec<u8>) -> Vec<u8> {
        let mut out = Vec::with_capacity(payload.len() + 4);
        out.extend_from_slice(&id.to_le_bytes());
        out.extend_from_slice(&(payload.len().min(usize::from(u16::MAX)) as u16).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    fn string(b: &mut Vec<u8>, s: &str) {
        b.extend_from_slice(s.as_bytes());
        b.push(0);
    }

    fn vec3(b: &mut Vec<u8>, v: [f32; 3]) {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }

    fn i32(b: &mut Vec<u8>, x: i32) {
        b.extend_from_slice(&x.to_le_bytes());
    }

    /// A request with no payload (or a string one): CONNECT, REQUEST_MODELDEF, KEEPALIVE, DISCONNECT.
    pub fn request(id: u16, text: &str) -> Vec<u8> {
        let mut b = Vec::new();
        if !text.is_empty() {
            string(&mut b, text);
        }
        finish(id, b)
    }

    /// CONNECT as a NatNet client sends it: its name, version and NatNet version (sSender).
    pub fn connect(client: &str, natnet: Version) -> Vec<u8> {
        let mut b = vec![0u8; 256];
        for (i, c) in client.bytes().take(255).enumerate() {
            b[i] = c;
        }
        b.extend_from_slice(&[0, 1, 0, 0]);
        b.extend_from_slice(&natnet.0);
        finish(CONNECT, b)
    }

    pub fn server_info(s: &ServerInfo) -> Vec<u8> {
        let mut b = vec![0u8; 256];
        for (i, c) in s.app_name.bytes().take(255).enumerate() {
            b[i] = c;
        }
        b.extend_from_slice(&s.app_version.0);
        b.extend_from_slice(&s.natnet_version.0);
        if let (Some(hz), Some(port), Some(mc), Some(group)) =
            (s.high_res_clock_hz, s.data_port, s.multicast, s.multicast_group)
        {
            b.extend_from_slice(&hz.to_le_bytes());
            b.extend_from_slice(&port.to_le_bytes());
            b.push(u8::from(mc));
            b.extend_from_slice(&group);
        }
        finish(SERVERINFO, b)
    }

    fn rigid_body_def(b: &mut Vec<u8>, d: &RigidBodyDef, v: Version) {
        string(b, &d.name);
        i32(b, d.id);
        i32(b, d.parent_id);
        vec3(b, d.offset_m);
        // One marker per body, so the marker fields are exercised.
        i32(b, 1);
        vec3(b, [0.01, 0.0, 0.0]);
        i32(b, 0);
        if v.at_least(4, 0) {
            string(b, &format!("{}_marker1", d.name));
        }
    }

    pub fn modeldef(m: &ModelDef, v: Version) -> Vec<u8> {
        let mut b = Vec::new();
        let count = m.marker_sets.len() + m.rigid_bodies.len() + m.skeletons.len();
        i32(&mut b, count as i32);
        let dataset = |b: &mut Vec<u8>, kind: i32, body: Vec<u8>| {
            i32(b, kind);
            if v.at_least(4, 1) {
                i32(b, body.len() as i32);
            }
            b.extend_from_slice(&body);
        };
        for (name, markers) in &m.marker_sets {
            let mut d = Vec::new();
            string(&mut d, name);
            i32(&mut d, markers.len() as i32);
            for n in markers {
                string(&mut d, n);
            }
            dataset(&mut b, 0, d);
        }
        for rb in &m.rigid_bodies {
            let mut d = Vec::new();
            rigid_body_def(&mut d, rb, v);
            dataset(&mut b, 1, d);
        }
        for s in &m.skeletons {
            let mut d = Vec::new();
            string(&mut d, &s.name);
            i32(&mut d, s.id);
            i32(&mut d, s.bones.len() as i32);
            for bone in &s.bones {
                rigid_body_def(&mut d, bone, v);
            }
            dataset(&mut b, 2, d);
        }
        finish(MODELDEF, b)
    }

    fn rigid_body(b: &mut Vec<u8>, r: &RigidBodyData) {
        i32(b, r.id);
        vec3(b, r.position_m);
        for q in r.orientation_xyzw {
            b.extend_from_slice(&q.to_le_bytes());
        }
        b.extend_from_slice(&r.mean_error_m.to_le_bytes());
        b.extend_from_slice(&i16::from(r.tracked).to_le_bytes());
    }

    /// A section: its count, (4.1+) its byte size, its items.
    fn section(b: &mut Vec<u8>, v: Version, count: usize, items: Vec<u8>) {
        i32(b, count as i32);
        if v.at_least(4, 1) {
            i32(b, items.len() as i32);
        }
        b.extend_from_slice(&items);
    }

    pub fn frame(f: &FrameOfData, v: Version) -> Vec<u8> {
        let mut b = Vec::new();
        i32(&mut b, f.frame_number);
        // One marker set ("all") holding the labeled markers' positions, no unlabeled markers.
        let mut sets = Vec::new();
        string(&mut sets, "all");
        i32(&mut sets, f.labeled_markers.len() as i32);
        for m in &f.labeled_markers {
            vec3(&mut sets, m.position_m);
        }
        section(&mut b, v, 1, sets);
        section(&mut b, v, 0, Vec::new());
        let mut bodies = Vec::new();
        for r in &f.rigid_bodies {
            rigid_body(&mut bodies, r);
        }
        section(&mut b, v, f.rigid_bodies.len(), bodies);
        let mut skels = Vec::new();
        for s in &f.skeletons {
            i32(&mut skels, s.id);
            i32(&mut skels, s.bones.len() as i32);
            for bone in &s.bones {
                rigid_body(&mut skels, bone);
            }
        }
        section(&mut b, v, f.skeletons.len(), skels);
        if v.at_least(4, 1) {
            section(&mut b, v, 0, Vec::new());
        }
        let mut markers = Vec::new();
        for m in &f.labeled_markers {
            i32(&mut markers, m.id);
            vec3(&mut markers, m.position_m);
            markers.extend_from_slice(&m.size_m.to_le_bytes());
            markers.extend_from_slice(&m.params.to_le_bytes());
            markers.extend_from_slice(&m.residual.to_le_bytes());
        }
        section(&mut b, v, f.labeled_markers.len(), markers);
        section(&mut b, v, 0, Vec::new()); // force plates
        section(&mut b, v, 0, Vec::new()); // devices
        b.extend_from_slice(&f.timecode.to_le_bytes());
        b.extend_from_slice(&f.timecode_sub.to_le_bytes());
        b.extend_from_slice(&f.timestamp_s.to_le_bytes());
        b.extend_from_slice(&f.camera_mid_exposure.to_le_bytes());
        b.extend_from_slice(&f.camera_data_received.to_le_bytes());
        b.extend_from_slice(&f.transmit.to_le_bytes());
        if v.at_least(4, 1) {
            b.extend_from_slice(&0u32.to_le_bytes());
            b.extend_from_slice(&0u32.to_le_bytes());
        }
        b.extend_from_slice(&f.params.to_le_bytes());
        i32(&mut b, 0); // end of data
        finish(FRAMEOFDATA, b)
    }
}
