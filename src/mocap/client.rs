//! The NatNet client: the CONNECT / SERVERINFO handshake, MODELDEF for names, then FRAMEOFDATA by
//! multicast (Motive's default, 239.255.42.99:1511) or unicast (frames to our command socket, kept alive
//! with KEEPALIVE). Receiving runs on a thread per socket; decoding and counting on the caller's.

use super::natnet::{self, Packet, ServerInfo, Version, encode};
use super::sync::{FrameSync, Verdict};
use super::{Mapper, MocapError, MocapFrame, MocapSource, SourceStats};
use crate::config::MocapConfig;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::{Duration, Instant};

/// How frames reach us.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    Multicast,
    Unicast,
}

/// The NatNet version lure announces in CONNECT.
pub const CLIENT_VERSION: Version = Version([4, 1, 0, 0]);

/// `natnet://HOST[:PORT]` (PORT: Motive's command port, default 1510) to a socket address.
pub fn parse_url(url: &str) -> Result<SocketAddr, MocapError> {
    let bad = |message: &str| MocapError::Url { url: url.to_string(), message: message.to_string() };
    let rest = url.strip_prefix("natnet://").ok_or_else(|| bad("expected natnet://HOST[:PORT]"))?;
    let rest = rest.trim_end_matches('/');
    if rest.is_empty() {
        return Err(bad("no host"));
    }
    let with_port = if rest.rsplit_once(':').is_some_and(|(_, p)| p.parse::<u16>().is_ok()) {
        rest.to_string()
    } else {
        format!("{rest}:{}", natnet::COMMAND_PORT)
    };
    with_port
        .to_socket_addrs()
        .map_err(|e| bad(&format!("cannot resolve: {e}")))?
        .find(SocketAddr::is_ipv4)
        .ok_or_else(|| bad("no IPv4 address"))
}

/// The local interface lure's sockets bind to: `mocap.interface` when set, else loopback for a server on
/// loopback and every interface otherwise.
fn local_interface(cfg: &MocapConfig, server: SocketAddr) -> Result<Ipv4Addr, MocapError> {
    if !cfg.interface.is_empty() {
        return cfg.interface.parse().map_err(|_| MocapError::Url {
            url: cfg.interface.clone(),
            message: "mocap.interface: expected an IPv4 address of this machine, e.g. 192.168.1.20".into(),
        });
    }
    Ok(if server.ip().is_loopback() { Ipv4Addr::LOCALHOST } else { Ipv4Addr::UNSPECIFIED })
}

/// A connected NatNet client.
pub struct NatNetClient {
    server: SocketAddr,
    command: UdpSocket,
    rx: Receiver<Vec<u8>>,
    stop: Arc<AtomicBool>,
    pub info: ServerInfo,
    mapper: Mapper,
    mode: Mode,
    keepalive: Duration,
    last_keepalive: Instant,
    sync: FrameSync<MocapFrame>,
    /// Frames passed on by the sync and not yet returned (a re-synchronisation releases several).
    ready: std::collections::VecDeque<MocapFrame>,
    stats: SourceStats,
    /// Datagrams the receive threads dropped for coming from another sender.
    foreign: Arc<AtomicU64>,
    cfg: MocapConfig,
}

fn io(context: impl Into<String>) -> impl FnOnce(std::io::Error) -> MocapError {
    let context = context.into();
    move |source| MocapError::Io { context, source }
}

/// Which senders a socket takes datagrams from.
#[derive(Debug, Clone, Copy)]
enum Admit {
    /// The server's command port itself (unicast frames and replies).
    Exactly(SocketAddr),
    /// Any port of the server's host (multicast frames are sent from Motive's data socket).
    Host(IpAddr),
}

impl Admit {
    fn admits(self, sender: SocketAddr) -> bool {
        match self {
            Admit::Exactly(a) => sender == a,
            Admit::Host(ip) => sender.ip() == ip,
        }
    }
}

/// Forwards every datagram on `socket` from a sender `from` admits to `tx` (counting the others in
/// `foreign`) until `stop` is set or the receiver is gone.
fn spawn_reader(socket: UdpSocket, from: Admit, foreign: Arc<AtomicU64>, tx: Sender<Vec<u8>>, stop: Arc<AtomicBool>) {
    std::thread::spawn(move || {
        let mut buf = vec![0u8; natnet::MAX_PACKET + 64];
        while !stop.load(Ordering::Relaxed) {
            match socket.recv_from(&mut buf) {
                Ok((_, sender)) if !from.admits(sender) => {
                    foreign.fetch_add(1, Ordering::Relaxed);
                }
                Ok((n, _)) => {
                    if tx.send(buf[..n].to_vec()).is_err() {
                        return;
                    }
                }
                Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
                Err(_) => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    });
}

impl NatNetClient {
    /// Connects to the server at `url`: handshake, names, then frames start flowing.
    pub fn connect(url: &str, mode: Mode, cfg: &MocapConfig) -> Result<Self, MocapError> {
        let server = parse_url(url)?;
        let addr = server.to_string();
        let local = local_interface(cfg, server)?;
        let command = UdpSocket::bind((local, 0)).map_err(io(format!("binding the command socket on {local}")))?;
        command.set_read_timeout(Some(Duration::from_millis(100))).map_err(io("command socket"))?;
        // Checked by MocapConfig::validate (0.01-3600 s).
        let timeout = Duration::from_secs_f64(f64::from(cfg.connect_timeout_s));
        let send = |msg: &[u8]| command.send_to(msg, server).map_err(io(format!("sending to {addr}")));
        let mut buf = vec![0u8; natnet::MAX_PACKET + 64];
        // Waits for one kind of answer, repeating the request every 0.5 s.
        let mut ask = |request: &[u8], waiting_for: &'static str, version: Version| -> Result<Packet, MocapError> {
            let deadline = Instant::now() + timeout;
            let mut next_send = Instant::now();
            loop {
                if Instant::now() >= deadline {
                    return Err(MocapError::Timeout {
                        addr: addr.clone(),
                        seconds: cfg.connect_timeout_s,
                        waiting_for,
                    });
                }
                if Instant::now() >= next_send {
                    send(request)?;
                    next_send = Instant::now() + Duration::from_millis(500);
                }
                let n = match command.recv_from(&mut buf) {
                    Ok((n, sender)) if sender == server => n,
                    Ok(_) => continue,
                    Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                        continue;
                    }
                    // Windows-style "connection reset" on ICMP port unreachable: the server is not up yet.
                    Err(_) => continue,
                };
                match natnet::decode(&buf[..n], version) {
                    Ok(p @ Packet::ServerInfo(_)) if waiting_for == "SERVERINFO" => return Ok(p),
                    Ok(p @ Packet::ModelDef(_)) if waiting_for == "MODELDEF" => return Ok(p),
                    Err(e @ natnet::NatNetError::UnsupportedVersion(_)) => {
                        return Err(MocapError::Protocol { addr: addr.clone(), source: e });
                    }
                    _ => {}
                }
            }
        };
        let info = match ask(&encode::connect("lure", CLIENT_VERSION), "SERVERINFO", Version::default())? {
            Packet::ServerInfo(info) => info,
            _ => return Err(MocapError::Timeout { addr, seconds: cfg.connect_timeout_s, waiting_for: "SERVERINFO" }),
        };
        info.natnet_version.check_supported().map_err(|source| MocapError::Protocol { addr: addr.clone(), source })?;
        let model = match ask(&encode::request(natnet::REQUEST_MODELDEF, ""), "MODELDEF", info.natnet_version)? {
            Packet::ModelDef(m) => m,
            _ => return Err(MocapError::Timeout { addr, seconds: cfg.connect_timeout_s, waiting_for: "MODELDEF" }),
        };
        let (tx, rx) = channel();
        let stop = Arc::new(AtomicBool::new(false));
        let foreign = Arc::new(AtomicU64::new(0));
        let command_reader = command.try_clone().map_err(io("command socket"))?;
        spawn_reader(command_reader, Admit::Exactly(server), foreign.clone(), tx.clone(), stop.clone());
        if mode == Mode::Multicast {
            let port = info.data_port.unwrap_or(natnet::DATA_PORT);
            let group = Ipv4Addr::from(info.multicast_group.unwrap_or(natnet::MULTICAST_GROUP));
            // Bound to the group, so only its datagrams arrive, and joined on the configured interface.
            let data = UdpSocket::bind((group, port))
                .map_err(io(format!("binding data port {group}:{port} (is another NatNet client running here?)")))?;
            data.join_multicast_v4(&group, &local).map_err(io(format!("joining {group} on {local}")))?;
            data.set_read_timeout(Some(Duration::from_millis(100))).map_err(io("data socket"))?;
            // Frames come from Motive's data socket, another port of the server's host.
            spawn_reader(data, Admit::Host(server.ip()), foreign.clone(), tx, stop.clone());
        }
        Ok(Self {
            server,
            command,
            rx,
            stop,
            mapper: Mapper::new(&model, cfg),
            info,
            mode,
            keepalive: Duration::from_secs_f64(f64::from(cfg.keepalive_s)),
            last_keepalive: Instant::now(),
            sync: FrameSync::default(),
            ready: std::collections::VecDeque::new(),
            stats: SourceStats::default(),
            foreign,
            cfg: cfg.clone(),
        })
    }

    pub fn server(&self) -> SocketAddr {
        self.server
    }
}

impl Drop for NatNetClient {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.command.send_to(&encode::request(natnet::DISCONNECT, ""), self.server);
    }
}

impl MocapSource for NatNetClient {
    fn next_frame(&mut self, timeout: Duration) -> Result<Option<MocapFrame>, MocapError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(f) = self.ready.pop_front() {
                return Ok(Some(f));
            }
            if self.mode == Mode::Unicast && self.last_keepalive.elapsed() >= self.keepalive {
                self.last_keepalive = Instant::now();
                // A failed keepalive is not fatal: the stream-gap report says what it means.
                let _ = self.command.send_to(&encode::request(natnet::KEEPALIVE, ""), self.server);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            let datagram = match self.rx.recv_timeout(left.min(Duration::from_millis(100))) {
                Ok(d) => d,
                Err(RecvTimeoutError::Timeout) if Instant::now() < deadline => continue,
                Err(RecvTimeoutError::Timeout) => return Ok(None),
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(MocapError::Io {
                        context: "receiving".into(),
                        source: std::io::Error::other("the receive threads stopped"),
                    });
                }
            };
            match natnet::decode(&datagram, self.info.natnet_version) {
                Ok(Packet::Frame(f)) => {
                    let (verdict, pass) = self.sync.see(f.frame_number, f.timestamp_s, self.mapper.frame(&f));
                    match verdict {
                        Verdict::Accept { missed } => self.stats.missed += missed,
                        Verdict::Resync => self.stats.resyncs += 1,
                        Verdict::Stale => self.stats.stale += 1,
                        Verdict::Unconfirmed => self.stats.unconfirmed += 1,
                    }
                    self.stats.frames += pass.len() as u64;
                    self.ready.extend(pass);
                }
                // Motive re-sends the model when assets change.
                Ok(Packet::ModelDef(m)) => self.mapper = Mapper::new(&m, &self.cfg),
                Ok(_) => {}
                Err(_) => self.stats.malformed += 1,
            }
        }
    }

    fn stats(&self) -> SourceStats {
        SourceStats { foreign: self.foreign.load(Ordering::Relaxed), ..self.stats }
    }
}
