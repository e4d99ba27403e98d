//! A NatNet server of ours (unicast), speaking Motive's protocol as the client expects it: it answers
//! CONNECT with SERVERINFO and REQUEST_MODELDEF with the model, then streams the frames a scene gives it at
//! the scene's rate to the client that asked. It stands in for Motive where there is none: the demo's deploy
//! run, the tests, the experiments.

use super::natnet::{self, FrameOfData, ModelDef, ServerInfo, Version};
use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What a server streams.
pub trait Scene: Send + 'static {
    fn model(&self) -> ModelDef;
    /// The frame numbered `n` at `t_s` seconds after the client asked for the model; `None` ends the stream.
    fn frame(&mut self, n: i32, t_s: f32) -> Option<FrameOfData>;
}

/// A running server; dropped, it stops.
pub struct Server {
    pub addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    /// Serves `scene` at `hz` on an ephemeral port of loopback.
    pub fn start(mut scene: impl Scene, hz: f32, version: Version) -> std::io::Result<Self> {
        let socket = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0))?;
        socket.set_read_timeout(Some(Duration::from_millis(1)))?;
        let addr = socket.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let period = Duration::from_secs_f64(1.0 / f64::from(hz.clamp(1.0, 2000.0)));
        let thread = std::thread::spawn(move || {
            let model = scene.model();
            let (mut client, mut t0, mut next, mut n) = (None::<SocketAddr>, None::<Instant>, Instant::now(), 0i32);
            let mut buf = [0u8; 2048];
            while !flag.load(Ordering::Relaxed) {
                if let Ok((len, from)) = socket.recv_from(&mut buf)
                    && len >= 2
                {
                    let id = u16::from_le_bytes([buf[0], buf[1]]);
                    if id == natnet::CONNECT {
                        let info = ServerInfo {
                            app_name: "lure NatNet server".into(),
                            natnet_version: version,
                            ..ServerInfo::default()
                        };
                        let _ = socket.send_to(&natnet::encode::server_info(&info), from);
                    } else if id == natnet::REQUEST_MODELDEF {
                        let _ = socket.send_to(&natnet::encode::modeldef(&model, version), from);
                        client = Some(from);
                        t0 = Some(Instant::now());
                    }
                }
                let (Some(c), Some(t0)) = (client, t0) else { continue };
                if Instant::now() < next {
                    continue;
                }
                next += period;
                n += 1;
                match scene.frame(n, t0.elapsed().as_secs_f32()) {
                    Some(f) => {
                        let _ = socket.send_to(&natnet::encode::frame(&f, version), c);
                    }
                    None => client = None,
                }
            }
        });
        Ok(Self { addr, stop, thread: Some(thread) })
    }

    /// `natnet://127.0.0.1:PORT`.
    pub fn url(&self) -> String {
        format!("natnet://{}", self.addr)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
