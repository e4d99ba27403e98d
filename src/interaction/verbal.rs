//! Verbal commands as text lines: typed at the terminal (time-stamped at Enter) or received as UDP
//! datagrams of one or more lines, so any speech recogniser can feed them. Each source runs on its own
//! thread and hands `(Instant, text)` to the recorder; the end of standard input ends verbal input only.

use std::io::BufRead;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};

/// Where verbal commands come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VerbalSpec {
    Stdin,
    Udp(SocketAddr),
    None,
}

impl std::str::FromStr for VerbalSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "stdin" | "-" => Ok(Self::Stdin),
            "none" => Ok(Self::None),
            _ => {
                let addr = s
                    .strip_prefix("udp://")
                    .ok_or_else(|| format!("`{s}`: expected stdin, none or udp://ADDR:PORT"))?;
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
    /// A datagram that was not UTF-8 text.
    Malformed,
    /// The source ended (standard input closed).
    Ended,
}

/// Cleans a line: trims it, collapses whitespace; empty lines are dropped.
pub fn clean(line: &str) -> Option<String> {
    let s = line.split_whitespace().collect::<Vec<_>>().join(" ");
    (!s.is_empty()).then_some(s)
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

/// Starts reading `spec` on a thread. For UDP, the socket is bound before this returns. (A thread blocked on
/// standard input ends with the process.)
pub fn start(spec: &VerbalSpec) -> std::io::Result<VerbalInput> {
    let (tx, rx) = channel();
    let stop = Arc::new(AtomicBool::new(false));
    match spec {
        VerbalSpec::None => drop(tx),
        VerbalSpec::Stdin => {
            std::thread::spawn(move || {
                let stdin = std::io::stdin();
                for line in stdin.lock().lines() {
                    let Ok(line) = line else { break };
                    if let Some(text) = clean(&line)
                        && tx.send(VerbalEvent::Line(Instant::now(), text)).is_err()
                    {
                        return;
                    }
                }
                let _ = tx.send(VerbalEvent::Ended);
            });
        }
        VerbalSpec::Udp(addr) => {
            let socket = UdpSocket::bind(addr)?;
            socket.set_read_timeout(Some(Duration::from_millis(200)))?;
            let stop = stop.clone();
            std::thread::spawn(move || udp_loop(socket, tx, &stop));
        }
    }
    Ok(VerbalInput { rx, stop })
}

fn udp_loop(socket: UdpSocket, tx: Sender<VerbalEvent>, stop: &AtomicBool) {
    let mut buf = vec![0u8; 65536];
    while !stop.load(Ordering::Relaxed) {
        match socket.recv_from(&mut buf) {
            Ok((n, _)) => {
                let now = Instant::now();
                let events: Vec<VerbalEvent> = match std::str::from_utf8(&buf[..n]) {
                    Ok(text) => text.lines().filter_map(clean).map(|t| VerbalEvent::Line(now, t)).collect(),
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
    }

    #[test]
    fn udp_lines_arrive_and_garbage_is_flagged() {
        let rx = start(&"udp://127.0.0.1:0".parse().unwrap());
        // Port 0 cannot be sent to; bind our own to learn the port.
        drop(rx);
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = sock.local_addr().unwrap();
        drop(sock);
        let rx = start(&VerbalSpec::Udp(addr)).unwrap();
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
    }

    #[test]
    fn a_dropped_udp_reader_stops_and_frees_its_port() {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = sock.local_addr().unwrap();
        drop(sock);
        let input = start(&VerbalSpec::Udp(addr)).unwrap();
        assert!(UdpSocket::bind(addr).is_err(), "the reader holds the port");
        drop(input);
        let deadline = Instant::now() + Duration::from_secs(3);
        while UdpSocket::bind(addr).is_err() {
            assert!(Instant::now() < deadline, "the reader thread did not stop");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}
