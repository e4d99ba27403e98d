//! NatNet: the decoder on frames built from the published layout (3.0, 3.1, 4.0, 4.1), on truncated
//! and random datagrams; the mapping to world-frame roles; and `lure collect` end to end against a
//! loopback NatNet server of ours.

use super::util::repo;
use lure::config::{BoneCoordinates, MocapConfig, UpAxis};
use lure::mocap::natnet::{self, *};
use lure::mocap::{Mapper, roles};
use lure::rng::Rng;
use std::net::UdpSocket;
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const VERSIONS: [Version; 5] = [Version::V3_0, Version::V3_1, Version::V4_0, Version::V4_1, Version([4, 2, 0, 0])];

/// Motive's baseline upper body, bones in the skeleton's id space (1 = Hip).
use lure::human::natnet_person::BONES;

fn model() -> ModelDef {
    let rb = |name: &str, id| RigidBodyDef { name: name.into(), id, parent_id: -1, offset_m: [0.0; 3] };
    ModelDef {
        marker_sets: vec![("all".into(), vec!["m1".into(), "m2".into()])],
        rigid_bodies: vec![rb("rod", 1), rb("robot", 2), rb("box", 3)],
        skeletons: vec![SkeletonDef {
            name: "Skeleton_001".into(),
            id: 9,
            bones: BONES
                .iter()
                .map(|(n, id, parent)| RigidBodyDef {
                    name: format!("Skeleton_001_{n}"),
                    id: *id,
                    parent_id: *parent,
                    offset_m: [0.0, 0.1, 0.0],
                })
                .collect(),
        }],
        skipped: 0,
    }
}

/// Bone positions, Motive y-up, global: the person stands at x = 2, facing -x... arms down.
fn bone_positions(t: f32) -> Vec<[f32; 3]> {
    vec![
        [2.0, 0.95, 0.0],
        [2.0, 1.42, 0.19],
        [2.0, 1.13, 0.2],
        [2.0 + 0.1 * t, 0.87, 0.21],
        [2.0, 1.42, -0.19],
        [2.0, 1.13, -0.2],
        [2.0, 0.87, -0.21],
    ]
}

fn frame(n: i32, t: f32) -> FrameOfData {
    let body = |id, p: [f32; 3]| RigidBodyData {
        id,
        position_m: p,
        orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        mean_error_m: 0.0005,
        tracked: true,
    };
    FrameOfData {
        frame_number: n,
        rigid_bodies: vec![body(1, [1.0, 0.4, -0.5]), body(2, [0.5, 0.3, 0.0]), body(3, [3.0, 0.1, 1.0])],
        skeletons: vec![SkeletonData {
            id: 9,
            bones: BONES.iter().zip(bone_positions(t)).map(|((_, id, _), p)| body((9 << 16) | id, p)).collect(),
        }],
        labeled_markers: vec![LabeledMarker {
            id: 5,
            position_m: [0.1, 0.2, 0.3],
            size_m: 0.014,
            params: 0,
            residual: 0.0002,
        }],
        timestamp_s: f64::from(t),
        transmit: 42,
        ..FrameOfData::default()
    }
}

#[test]
fn frames_and_models_round_trip_in_every_version() {
    for v in VERSIONS {
        let f = frame(17, 1.5);
        let d = natnet::encode::frame(&f, v);
        match decode(&d, v).unwrap() {
            Packet::Frame(g) => assert_eq!(g, f, "NatNet {v}"),
            other => panic!("NatNet {v}: {other:?}"),
        }
        let m = model();
        match decode(&natnet::encode::modeldef(&m, v), v).unwrap() {
            Packet::ModelDef(g) => assert_eq!(g, m, "NatNet {v}"),
            other => panic!("NatNet {v}: {other:?}"),
        }
    }
    let info = ServerInfo {
        app_name: "Motive".into(),
        app_version: Version([3, 1, 0, 0]),
        natnet_version: Version::V4_1,
        high_res_clock_hz: Some(10_000_000),
        data_port: Some(1511),
        multicast: Some(true),
        multicast_group: Some([239, 255, 42, 99]),
    };
    assert_eq!(decode(&natnet::encode::server_info(&info), Version::default()).unwrap(), Packet::ServerInfo(info));
}

#[test]
fn a_frame_read_with_the_wrong_layout_is_an_error_not_garbage() {
    // 4.1 adds section sizes: a 4.1 frame read as 3.1 must not decode into the same data.
    let d = natnet::encode::frame(&frame(3, 0.0), Version::V4_1);
    assert_ne!(decode(&d, Version::V3_1).ok(), Some(Packet::Frame(frame(3, 0.0))));
}

#[test]
fn truncated_oversized_and_random_datagrams_are_errors() {
    for v in VERSIONS {
        let full = natnet::encode::frame(&frame(1, 0.5), v);
        // The trailing end-of-data tag is optional (servers differ), so cuts start before it.
        for cut in 0..full.len() - 4 {
            // Cut, with the header's size left alone (a short datagram), and with it fixed up.
            assert!(decode(&full[..cut], v).is_err(), "NatNet {v}: cut at {cut}");
            if cut >= 4 {
                let mut fixed = full[..cut].to_vec();
                fixed[2..4].copy_from_slice(&((cut - 4) as u16).to_le_bytes());
                assert!(decode(&fixed, v).is_err(), "NatNet {v}: consistent header, cut at {cut}");
            }
        }
    }
    assert!(matches!(decode(&vec![7u8; MAX_PACKET + 100], Version::V4_1), Err(NatNetError::Oversized(_))));
    let mut rng = Rng::seed(5);
    for k in 0..20_000 {
        let len = (rng.next_u64() % 400) as usize;
        let mut d: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
        if d.len() >= 4 && k % 2 == 0 {
            // Plausible headers: a frame id and a matching size, garbage inside.
            d[0..2].copy_from_slice(&[FRAMEOFDATA as u8, 0]);
            let size = ((d.len() - 4) as u16).to_le_bytes();
            d[2..4].copy_from_slice(&size);
        }
        let _ = decode(&d, VERSIONS[k % VERSIONS.len()]);
    }
}

#[test]
fn old_and_future_servers_are_refused_by_name() {
    let d = natnet::encode::frame(&frame(1, 0.0), Version::V3_0);
    let e = decode(&d, Version([2, 10, 0, 0])).unwrap_err();
    assert!(e.to_string().contains("NatNet 2.10.0.0 is not supported"), "{e}");
    assert!(decode(&d, Version([5, 0, 0, 0])).is_err());
}

#[test]
fn y_up_frames_become_z_up_roles() {
    let cfg = lure::config::load::<MocapConfig>(None, &[]).unwrap().value;
    assert_eq!(cfg.up_axis, UpAxis::Y);
    let mapper = Mapper::new(&model(), &cfg);
    let f = mapper.frame(&frame(1, 0.0));
    let r = roles(&f, &cfg);
    // Motive (x, y, z) -> ours (x, -z, y).
    let rod = r.rod.unwrap();
    assert!(
        (rod.tip_m[0] - 1.0).abs() < 1e-5 && (rod.tip_m[1] - 0.5).abs() < 1e-5 && (rod.tip_m[2] - 0.4).abs() < 1e-5
    );
    assert_eq!(rod.goal_m[2], 0.0);
    let h = r.human.unwrap();
    assert!(h.tracked);
    // Left shoulder at Motive z = +0.19 -> our y = -0.19; shoulders 1.42 m up.
    assert!((h.left_shoulder_m[2] - 1.42).abs() < 1e-5 && (h.left_shoulder_m[1] + 0.19).abs() < 1e-5);
    // Left is -y here, so the person faces -x.
    assert!((h.yaw_rad.abs() - std::f32::consts::PI).abs() < 1e-4, "{}", h.yaw_rad);
    assert_eq!(r.obstacles.len(), 1, "the mapping's box is tracked; its tires are not");
    assert!(r.lost.contains(&"tire1".to_string()));
}

#[test]
fn local_bones_are_composed_up_the_parent_chain() {
    let cfg = MocapConfig { bone_coordinates: BoneCoordinates::Local, up_axis: UpAxis::Z, ..MocapConfig::default() };
    let mapper = Mapper::new(&model(), &cfg);
    let mut f = frame(1, 0.0);
    // Each bone 0.1 m along x from its parent; the hip at (1, 0, 1).
    for (k, b) in f.skeletons[0].bones.iter_mut().enumerate() {
        b.position_m = if k == 0 { [1.0, 0.0, 1.0] } else { [0.1, 0.0, 0.0] };
    }
    let m = mapper.frame(&f);
    let bones = &m.skeletons["Skeleton_001"];
    assert!((bones["LHand"].world_from_body.translation.x - 1.3).abs() < 1e-5);
    assert!((bones["RUArm"].world_from_body.translation.x - 1.1).abs() < 1e-5);
}

/// A NatNet server in unicast mode on loopback: answers CONNECT and REQUEST_MODELDEF, then streams
/// frames at 120 Hz to the client, with a garbage datagram now and then.
struct Loopback {
    port: u16,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<u32>>,
}

impl Loopback {
    fn start(version: Version) -> Self {
        Self::streaming_for(version, Duration::MAX)
    }

    /// Streams for `stream` after the client connected, then goes silent (a stopped Motive).
    fn streaming_for(version: Version, stream: Duration) -> Self {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket.set_read_timeout(Some(Duration::from_millis(2))).unwrap();
        let port = socket.local_addr().unwrap().port();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut client = None;
            let mut buf = [0u8; 2048];
            let mut n = 0;
            let t0 = Instant::now();
            let mut next = Instant::now();
            while !flag.load(Ordering::Relaxed) {
                if let Ok((len, from)) = socket.recv_from(&mut buf) {
                    let id = u16::from_le_bytes([buf[0], buf[1]]);
                    let _ = len;
                    if id == CONNECT {
                        let info = ServerInfo {
                            app_name: "Motive (lure loopback)".into(),
                            app_version: Version([3, 1, 0, 0]),
                            natnet_version: version,
                            ..ServerInfo::default()
                        };
                        socket.send_to(&natnet::encode::server_info(&info), from).unwrap();
                    } else if id == REQUEST_MODELDEF {
                        socket.send_to(&natnet::encode::modeldef(&model(), version), from).unwrap();
                        client = Some(from);
                    }
                }
                if let Some(c) = client
                    && Instant::now() >= next
                    && t0.elapsed() < stream
                {
                    next += Duration::from_micros(8333);
                    n += 1;
                    let t = t0.elapsed().as_secs_f32();
                    socket.send_to(&natnet::encode::frame(&frame(n as i32, t), version), c).unwrap();
                    if n % 50 == 0 {
                        socket.send_to(&[7, 0, 200, 0, 1, 2, 3], c).unwrap();
                    }
                }
            }
            n
        });
        Self { port, stop, thread: Some(thread) }
    }

    fn finish(mut self) -> u32 {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.take().map(|t| t.join().unwrap()).unwrap_or(0)
    }
}

#[test]
fn collect_records_what_a_natnet_server_sends() {
    for version in [Version::V3_1, Version::V4_1] {
        let server = Loopback::start(version);
        let verbal_port = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("live.mcap");
        let child = Command::new(env!("CARGO_BIN_EXE_lure"))
            .args(["collect", "--mocap", &format!("natnet://127.0.0.1:{}", server.port), "--natnet-mode", "unicast"])
            .args(["--verbal", &format!("udp://127.0.0.1:{verbal_port}"), "--scenario", "go-there", "--subject", "7"])
            .args(["--duration", "2.5", "--out", out.to_str().unwrap()])
            .current_dir(repo())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Commands as a speech recogniser would send them.
        std::thread::sleep(Duration::from_millis(1200));
        let talk = UdpSocket::bind("127.0.0.1:0").unwrap();
        talk.send_to(b"go there\n", ("127.0.0.1", verbal_port)).unwrap();
        std::thread::sleep(Duration::from_millis(300));
        talk.send_to(b"stop\n", ("127.0.0.1", verbal_port)).unwrap();
        let o = child.wait_with_output().unwrap();
        let sent = server.finish();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "NatNet {version}: {err}");
        assert!(err.contains("malformed"), "{err}");
        let s = lure::log::read_session(&out).unwrap();
        assert!(sent > 100, "server sent {sent} frames");
        // 10 Hz for ~2.5 s.
        assert!((18..=30).contains(&s.human.len()), "{} human messages", s.human.len());
        let texts: Vec<&str> = s.verbal.iter().map(|(_, v)| v.text.as_str()).collect();
        assert_eq!(texts, ["go there", "stop"]);
        // The keypoints are those sent, in our frame: Motive (x, y, z) -> (x, -z, y).
        let (_, h) = &s.human[s.human.len() / 2];
        assert!((h.left_shoulder_m[0] - 2.0).abs() < 1e-4 && (h.left_shoulder_m[1] + 0.19).abs() < 1e-4);
        assert!((h.right_elbow_m[2] - 1.13).abs() < 1e-4 && (h.right_elbow_m[1] - 0.2).abs() < 1e-4);
        assert!(s.robot.len() >= 18 && s.rod.len() >= 18);
        assert_eq!(s.info.subject, "7");
        let scene = lure::scene::reconstruct(&s).unwrap();
        assert_eq!(scene.episodes.len(), 1);
        assert_eq!(scene.episodes[0].scenario.name(), "go-there");
    }
}

#[test]
fn collect_without_a_server_times_out_with_a_clear_error() {
    let port = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_lure"))
        .args(["collect", "--mocap", &format!("natnet://127.0.0.1:{port}"), "--natnet-mode", "unicast"])
        .args(["--verbal", "none", "--set", "mocap.connect_timeout_s=0.5", "--out"])
        .arg(dir.path().join("x.mcap"))
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no answer from the NatNet server") && err.contains("SERVERINFO"), "{err}");
}

/// A NatNet server the test drives frame by frame: the handshake on a thread, then the test sends.
fn connected(version: Version) -> (lure::mocap::client::NatNetClient, UdpSocket, std::net::SocketAddr) {
    let server = UdpSocket::bind("127.0.0.1:0").unwrap();
    server.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
    let port = server.local_addr().unwrap().port();
    let answer = server.try_clone().unwrap();
    let handshake = std::thread::spawn(move || {
        let mut buf = [0u8; 2048];
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            let Ok((_, from)) = answer.recv_from(&mut buf) else { continue };
            let id = u16::from_le_bytes([buf[0], buf[1]]);
            if id == CONNECT {
                let info = ServerInfo { natnet_version: version, ..ServerInfo::default() };
                answer.send_to(&natnet::encode::server_info(&info), from).unwrap();
            } else if id == REQUEST_MODELDEF {
                answer.send_to(&natnet::encode::modeldef(&model(), version), from).unwrap();
                return from;
            }
        }
        panic!("no client");
    });
    let url = format!("natnet://127.0.0.1:{port}");
    let client =
        lure::mocap::client::NatNetClient::connect(&url, lure::mocap::client::Mode::Unicast, &MocapConfig::default())
            .unwrap();
    (client, server, handshake.join().unwrap())
}

/// Frame numbers the client hands out within `wait`.
fn received(client: &mut lure::mocap::client::NatNetClient, wait: Duration) -> Vec<i32> {
    use lure::mocap::MocapSource;
    let mut out = Vec::new();
    let deadline = Instant::now() + wait;
    while let Some(f) = client.next_frame(deadline.saturating_duration_since(Instant::now())).unwrap() {
        out.push(f.frame_number);
    }
    out
}

/// One bad datagram must not freeze a session: a frame from another host (a spoofed sender on another
/// loopback address) is dropped, a frame numbered 2^31-1 from the server itself costs only that frame, and a
/// Motive restart (numbers from 0 again) re-synchronises within a few frames.
#[test]
fn spoofed_far_and_restarted_frames_do_not_freeze_the_stream() {
    use lure::mocap::MocapSource;
    let (mut client, server, to) = connected(Version::V4_1);
    let send = |s: &UdpSocket, n: i32| {
        s.send_to(&natnet::encode::frame(&frame(n, n as f32 / 120.0), Version::V4_1), to).unwrap()
    };
    let spoofer = UdpSocket::bind("127.0.0.2:0").expect("Linux routes all of 127.0.0.0/8 to loopback");
    for n in 1..=20 {
        send(&server, n);
    }
    // A spoofed frame far ahead, from another address, and one numbered 2^31-1 from the server itself.
    send(&spoofer, 1_000_000);
    send(&server, i32::MAX);
    for n in 21..=40 {
        send(&server, n);
        if n % 5 == 0 {
            send(&spoofer, n + 100);
        }
    }
    let got = received(&mut client, Duration::from_millis(300));
    assert_eq!(got, (1..=40).collect::<Vec<_>>(), "every real frame, in order, and nothing else");
    let s = client.stats();
    assert_eq!((s.foreign, s.unconfirmed, s.resyncs), (5, 1, 0), "{s:?}");
    // Motive restarts: its numbers start again at 1; the stream follows within a few frames.
    for n in 1..=10 {
        send(&server, n);
    }
    let got = received(&mut client, Duration::from_millis(300));
    assert_eq!(got, (1..=10).collect::<Vec<_>>(), "the frames held while the new numbering was confirmed too");
    assert_eq!(client.stats().resyncs, 1);
}

/// Fuzzing through the client: valid frames interleaved with mutated ones (flipped bits, mutated frame
/// numbers, cuts, garbage), ten mutated datagrams to one valid frame; then the stream goes on clean. Nothing
/// panics, most valid frames come through the storm (a damaged datagram that still decodes, with its number
/// intact, stands in for its frame), and afterwards every valid frame does: the stream never freezes.
/// `LURE_FUZZ_DATAGRAMS` sets the number of mutated datagrams (default 3000).
#[test]
fn mutated_datagrams_interleaved_with_valid_frames_do_not_freeze_the_stream() {
    let mutated: usize = std::env::var("LURE_FUZZ_DATAGRAMS").ok().and_then(|v| v.parse().ok()).unwrap_or(3000);
    for version in [Version::V3_1, Version::V4_1] {
        let (mut client, server, to) = connected(version);
        let mut rng = Rng::seed(11);
        let t0 = Instant::now();
        let per = 10;
        let valid = (mutated / per).max(1) as i32;
        let mut got = Vec::new();
        let encode = |n: i32| natnet::encode::frame(&frame(n, n as f32 / 120.0), version);
        for n in 1..=valid {
            let good = encode(n);
            for _ in 0..per {
                let mut d = good.clone();
                match rng.next_u64() % 5 {
                    // Flipped bits anywhere (the frame number and timestamp too).
                    0 | 1 => {
                        for _ in 0..1 + rng.next_u64() % 4 {
                            let i = (rng.next_u64() as usize) % d.len();
                            d[i] ^= 1 << (rng.next_u64() % 8);
                        }
                    }
                    // A mutated frame number (bytes 4..8 of a FRAMEOFDATA), the rest intact.
                    2 => {
                        let m = rng.next_u64() as i32;
                        d[4..8].copy_from_slice(&m.to_le_bytes());
                    }
                    // Cut short.
                    3 => d.truncate((rng.next_u64() as usize) % d.len()),
                    // Garbage of the same length.
                    _ => d.iter_mut().for_each(|b| *b = rng.next_u64() as u8),
                }
                server.send_to(&d, to).unwrap();
            }
            server.send_to(&good, to).unwrap();
            // Drained as we go, so no socket buffer overflows.
            if n % 20 == 0 {
                got.extend(received(&mut client, Duration::from_millis(2)));
            }
        }
        got.extend(received(&mut client, Duration::from_millis(200)));
        let through: std::collections::BTreeSet<i32> =
            got.iter().copied().filter(|n| (1..=valid).contains(n)).collect();
        // Then the stream goes on clean: every frame comes out.
        for n in valid + 1..=valid + 50 {
            server.send_to(&encode(n), to).unwrap();
        }
        let after = received(&mut client, Duration::from_millis(300));
        let stats = lure::mocap::MocapSource::stats(&client);
        eprintln!(
            "NatNet {version}: {mutated} mutated datagrams, {valid} valid frames interleaved, {} of them through, in {:.2} s; then {} of 50; {stats:?}",
            through.len(),
            t0.elapsed().as_secs_f64(),
            after.iter().filter(|n| **n > valid).count()
        );
        assert_eq!(
            after.iter().copied().filter(|n| *n > valid).collect::<Vec<_>>(),
            (valid + 1..=valid + 50).collect::<Vec<_>>(),
            "NatNet {version}: the stream froze"
        );
        assert!(
            through.len() as f64 >= 0.8 * f64::from(valid),
            "NatNet {version}: {} of {valid} valid frames through",
            through.len()
        );
    }
}

fn collect_live(server: &Loopback, extra: &[&str], out: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lure"))
        .args(["collect", "--mocap", &format!("natnet://127.0.0.1:{}", server.port), "--natnet-mode", "unicast"])
        .args(["--verbal", "none", "--scenario", "go-there", "--out", out.to_str().unwrap()])
        .args(extra)
        .current_dir(repo())
        .output()
        .unwrap()
}

/// A stream that stops is logged as not tracked within `stale_after_s`, with an event saying so; live logs
/// carry Motive's timestamp beside the receive time; a session with no verbal input is a valid log.
#[test]
fn a_stopped_stream_is_logged_as_not_tracked() {
    let server = Loopback::streaming_for(Version::V4_1, Duration::from_millis(1000));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("stops.mcap");
    let o = collect_live(&server, &["--duration", "2.5"], &out);
    server.finish();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = lure::log::read_session(&out).unwrap();
    let tracked_at: Vec<(f64, bool)> = s.human.iter().map(|(t, h)| (*t as f64 * 1e-9, h.tracked)).collect();
    // The stream ran about 1 s after the handshake: tracked then, not tracked from ~0.2 s after it stopped.
    assert!(tracked_at.iter().any(|(_, k)| *k), "{tracked_at:?}");
    let last_tracked = tracked_at.iter().filter(|(_, k)| *k).map(|(t, _)| *t).fold(0.0, f64::max);
    assert!(tracked_at.iter().filter(|(t, _)| *t > last_tracked).all(|(_, k)| !k), "{tracked_at:?}");
    assert!(tracked_at.last().is_some_and(|(t, k)| !k && *t > last_tracked + 0.5), "{tracked_at:?}");
    assert!(s.rod.iter().filter(|(t, _)| *t as f64 * 1e-9 > last_tracked).all(|(_, r)| !r.tracked));
    // No robot state is logged from a stale pose.
    assert!(s.robot.iter().all(|(t, _)| *t as f64 * 1e-9 <= last_tracked + 0.15));
    let count = |topic: &str| s.report.topics.get(topic).map_or(0, |t| t.count);
    assert!(count(lure::log::topics::EVENTS) >= 2, "stream stale and stopped events");
    assert!(count(lure::log::topics::MOCAP_FRAME) >= 5);
    // Nobody spoke: a valid log without episodes.
    assert!(s.verbal.is_empty());
    let o = Command::new(env!("CARGO_BIN_EXE_lure")).args(["inspect", out.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 episodes (no verbal commands)"));
}

/// Motive streams y up; a mapping that says z puts the person's pelvis at the floor: a warning naming the
/// setting, or with `--strict` an error, the log still readable.
#[test]
fn a_wrong_up_axis_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let server = Loopback::start(Version::V4_1);
    let out = dir.path().join("warn.mcap");
    let o = collect_live(&server, &["--duration", "1", "--set", "mocap.up_axis=\"z\""], &out);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    assert!(err.contains("warning: mocap set-up") && err.contains("mocap.up_axis"), "{err}");
    let out = dir.path().join("strict.mcap");
    let o = collect_live(&server, &["--duration", "1", "--strict", "--set", "mocap.up_axis=\"z\""], &out);
    server.finish();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--strict") && err.contains("mocap.up_axis"), "{err}");
    lure::log::read_session(&out).expect("what was recorded before the error is kept");
}

/// Durations and rates that do not fit are refused naming the flag or key, never a panic.
#[test]
fn extreme_durations_and_rates_are_refused() {
    for args in [
        vec!["--duration", "inf"],
        vec!["--duration", "1e300"],
        vec!["--duration=-5"],
        vec!["--duration", "nan"],
        vec!["--set", "mocap.connect_timeout_s=1e30"],
        vec!["--set", "mocap.keepalive_s=1e30"],
        vec!["--set", "mocap.record_hz=1e-30"],
        vec!["--set", "mocap.stale_after_s=-1"],
        vec!["--set", "mocap.verbal.allow=[\"localhost\"]"],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_lure"))
            .args(["collect", "--mocap", "natnet://127.0.0.1:9", "--verbal", "none", "--out", "/nonexistent/x.mcap"])
            .args(&args)
            .current_dir(repo())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        let key = if args[0] == "--set" {
            args[1].split('=').next().unwrap().rsplit('.').next().unwrap().to_string()
        } else {
            "duration".into()
        };
        assert!(err.contains(&key) && !err.contains("panicked"), "{args:?}: {err}");
    }
}
