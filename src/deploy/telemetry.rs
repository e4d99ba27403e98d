//! `lure deploy --telemetry udp://HOST:PORT`: the runtime's state, one JSON datagram per navigation period,
//! for whatever watches the robot live (a dashboard, an experiment's script, the course's synthetic person).
//! Fire and forget: a listener that is not there costs nothing and never stalls the loop.

use serde::{Deserialize, Serialize};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};

/// One datagram (UTF-8 JSON, under 1 kB).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TelemetryMsg {
    /// Seconds since the run started.
    pub t_s: f64,
    /// ramp, settle, drive, hold or damp.
    pub mode: String,
    /// The command in force, as understood.
    pub command: Option<String>,
    /// The navigation goal in force (world frame), m.
    pub goal_m: Option<[f32; 3]>,
    /// The estimator's base position (world), m, heading, rad, and velocity, m/s.
    pub position_m: [f32; 3],
    pub yaw_rad: f32,
    pub velocity_mps: [f32; 3],
    /// Where the robot is simulated: its true base position, m, and whether a foot is on an obstacle.
    pub true_position_m: Option<[f32; 3]>,
    pub touching_obstacle: Option<bool>,
}

/// Where telemetry goes.
#[derive(Debug)]
pub struct Telemetry {
    socket: UdpSocket,
    to: SocketAddr,
    /// Datagrams the network refused (counted, never fatal).
    pub refused: u64,
}

impl Telemetry {
    /// `udp://HOST:PORT`.
    pub fn open(url: &str) -> anyhow::Result<Self> {
        let addr = url
            .strip_prefix("udp://")
            .ok_or_else(|| anyhow::anyhow!("--telemetry `{url}`: expected udp://HOST:PORT"))?;
        let to = addr
            .to_socket_addrs()
            .map_err(|e| anyhow::anyhow!("--telemetry `{url}`: {e}"))?
            .next()
            .ok_or_else(|| anyhow::anyhow!("--telemetry `{url}`: no address"))?;
        let bind: SocketAddr = if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" }.parse()?;
        let socket = UdpSocket::bind(bind).map_err(|e| anyhow::anyhow!("--telemetry `{url}`: binding: {e}"))?;
        socket.set_nonblocking(true)?;
        Ok(Self { socket, to, refused: 0 })
    }

    pub fn send(&mut self, m: &TelemetryMsg) {
        let ok = serde_json::to_vec(m).ok().is_some_and(|b| self.socket.send_to(&b, self.to).is_ok());
        if !ok {
            self.refused += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn datagrams_arrive_as_json_and_bad_urls_are_named() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_read_timeout(Some(std::time::Duration::from_secs(2))).unwrap();
        let mut t = Telemetry::open(&format!("udp://{}", rx.local_addr().unwrap())).unwrap();
        let m = TelemetryMsg {
            t_s: 1.5,
            mode: "drive".into(),
            command: Some("zigzag".into()),
            goal_m: Some([1.0, 2.0, 0.0]),
            position_m: [0.5, 0.0, 0.3],
            yaw_rad: 0.1,
            velocity_mps: [0.4, 0.0, 0.0],
            true_position_m: None,
            touching_obstacle: Some(false),
        };
        t.send(&m);
        let mut buf = [0u8; 2048];
        let n = rx.recv(&mut buf).unwrap();
        assert_eq!(serde_json::from_slice::<TelemetryMsg>(&buf[..n]).unwrap(), m);
        assert!(n < 1024);
        let e = Telemetry::open("tcp://127.0.0.1:9").unwrap_err().to_string();
        assert!(e.contains("--telemetry") && e.contains("udp://"), "{e}");
        assert!(Telemetry::open("udp://nowhere.invalid:1").is_err());
    }
}
