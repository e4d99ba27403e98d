//! `lure demo`: the whole pipeline at small scale on the embedded default, in minutes: synthetic luring
//! sessions, the navigation policy trained by BC, GAIL, DAgger and LURE, the paper's evaluation of each, the
//! table printed and the report (markdown, JSON, bar chart) written; then the shipped policy evaluated on the
//! same episodes, and driven live by `lure deploy --robot sim` from a NatNet person saying "come here".

use super::{Cli, run_with};
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where everything goes: sessions/, policies/, report/.
    #[arg(long, default_value = "target/demo")]
    pub out: PathBuf,
    /// Synthetic episodes per scenario.
    #[arg(long, default_value_t = 6)]
    pub episodes: usize,
    /// DAgger rounds.
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Robots per training episode in a DAgger round (configs/nav.toml: 6).
    #[arg(long, default_value_t = 2)]
    pub train_robots: usize,
    /// Robots per episode and scale in the evaluation.
    #[arg(long, default_value_t = 2)]
    pub robots: usize,
    /// The robots' tracker: a file, or `trot` [default: the shipped learned tracker].
    #[arg(long)]
    pub tracker: Option<String>,
}

fn step(args: &[&str]) -> anyhow::Result<()> {
    eprintln!("\n$ lure {}", args.join(" "));
    let cli = Cli::try_parse_from(std::iter::once("lure").chain(args.iter().copied()))?;
    let code = run_with(cli)?;
    anyhow::ensure!(code == ExitCode::SUCCESS, "`lure {}` failed", args.join(" "));
    Ok(())
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let t0 = Instant::now();
    let out = a.out.display().to_string();
    let sessions = format!("{out}/sessions");
    let episodes = a.episodes.to_string();
    step(&[
        "collect",
        "--synthetic",
        "--scenario",
        "all",
        "--subject",
        "1",
        "--episodes",
        &episodes,
        "--quiet",
        "--out",
        &sessions,
    ])?;
    let rounds = format!("nav.dagger_iterations={}", a.rounds);
    let train_robots = format!("nav.robots_per_episode={}", a.train_robots);
    let robots = a.robots.to_string();
    let mut tracker: Vec<&str> = Vec::new();
    if let Some(t) = &a.tracker {
        tracker = vec!["--tracker", t];
    }
    for method in ["bc", "gail", "dagger", "lure"] {
        let policy = format!("{out}/policies/{method}.safetensors");
        let mut args = vec![
            "train",
            "nav",
            "--method",
            method,
            "--data",
            &sessions,
            "--out",
            &policy,
            "--set",
            &rounds,
            "--set",
            &train_robots,
        ];
        args.extend(&tracker);
        step(&args)?;
        let report = format!("{out}/report");
        let mut args = vec![
            "eval",
            "nav",
            "--policy",
            &policy,
            "--data",
            &sessions,
            "--robots",
            &robots,
            "--report",
            &report,
            "--set",
            "nav.eval_scales=[0.9, 1.0, 1.1]",
        ];
        args.extend(&tracker);
        step(&args)?;
    }
    // The shipped policy, trained at full scale (8 rounds, 6 robots per episode, the whole default data set), on
    // the same episodes: what the pipeline reaches beyond this demo's minutes.
    let shipped_report = format!("{out}/report-shipped");
    let mut args = vec![
        "eval",
        "nav",
        "--policy",
        "shipped",
        "--data",
        &sessions,
        "--robots",
        &robots,
        "--report",
        &shipped_report,
        "--set",
        "nav.eval_scales=[0.9, 1.0, 1.1]",
    ];
    args.extend(&tracker);
    step(&args)?;
    // `lure deploy --robot sim`, the shipped policy driven live: the project's NatNet server streams a person
    // standing 3.5 m ahead, arms down, and "come here" arrives over UDP once the robot has stood up.
    let person = crate::geom::Vec3::new(3.5, 0.3, 0.0);
    let server = crate::mocap::server::Server::start(
        crate::human::NatNetPerson {
            position: person,
            yaw: (-person.y).atan2(-person.x),
            gesture: crate::human::Gesture::Neutral,
            style: crate::human::Style::for_subject("1"),
            stream_s: f32::MAX,
            robot_at: crate::geom::Vec3::new(0.0, 0.0, 0.3),
        },
        120.0,
        crate::mocap::natnet::Version::V4_1,
    )?;
    let verbal_port = std::net::UdpSocket::bind("127.0.0.1:0")?.local_addr()?.port();
    let speaker = std::thread::spawn(move || -> std::io::Result<()> {
        std::thread::sleep(std::time::Duration::from_millis(3500));
        std::net::UdpSocket::bind("127.0.0.1:0")?.send_to(b"come here\n", ("127.0.0.1", verbal_port))?;
        Ok(())
    });
    let (url, verbal, run_log) = (server.url(), format!("udp://127.0.0.1:{verbal_port}"), format!("{out}/deploy.mcap"));
    let mut args = vec!["deploy", "--robot", "sim", "--mocap", &url, "--natnet-mode", "unicast", "--verbal", &verbal];
    args.extend(["--duration", "10", "--out", &run_log]);
    args.extend(&tracker);
    step(&args)?;
    let _ = speaker.join();
    drop(server);
    let come_here = person * ((person.length() - 0.7) / person.length());
    let ended = crate::log::read_session(std::path::Path::new(&run_log))?
        .robot
        .last()
        .map(|(_, s)| crate::geom::Vec3::new(s.position_m[0], s.position_m[1], 0.0));
    eprintln!(
        "\ndemo done in {:.0} s: sessions in {sessions}, policies in {out}/policies, report in {out}/report/report.md",
        t0.elapsed().as_secs_f64()
    );
    if let Ok(md) = std::fs::read_to_string(format!("{out}/report/report.md")) {
        outln!("{md}");
    }
    // Which is which: the small runs, the shipped policy, the paper.
    let success = |path: String| -> Option<(f64, f64)> {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()?;
        let r = v["reports"].as_array()?.iter().find(|r| r["split"] == "training")?;
        Some((r["success_rate"].as_f64()?, r["navigation_error_m"].as_f64()?))
    };
    outln!("## This demo's small runs beside the shipped policy and the paper\n");
    outln!(
        "Success is the paper's six-scenario average on this demo's {} episodes per scenario (terrain x0.9-1.1, {} \
         robots). The small runs train for {} rounds with {} robots per episode on these episodes alone, in minutes: \
         at this scale their order and level are not the paper's. The shipped policy was trained by `lure train nav` \
         at full scale on the default data set (these episodes are part of it); `assets/policies/nav.md` has its \
         figures under the paper's protocol.\n",
        a.episodes,
        a.robots,
        a.rounds,
        a.train_robots
    );
    outln!("| policy | success | navigation error m | paper |");
    outln!("|---|---|---|---|");
    // The paper states LURE's average and the others relative to one another (V-C).
    let paper = [
        ("bc", "DAgger 18.6 % above it"),
        ("gail", "29.3 % below BC"),
        ("dagger", "LURE 13.7 % above it"),
        ("lure", "0.9715"),
    ];
    for (m, p) in paper {
        let (s, e) = success(format!("{out}/report/{m}.json")).unwrap_or((f64::NAN, f64::NAN));
        outln!("| {m}, this demo | {s:.3} | {e:.3} | {p} |");
    }
    let (s, e) = success(format!("{shipped_report}/lure.json")).unwrap_or((f64::NAN, f64::NAN));
    outln!("| lure, shipped (full scale) | {s:.3} | {e:.3} | 0.9715 |");
    if let Some(p) = ended {
        outln!(
            "\n`lure deploy --robot sim` with the shipped policy, a person 3.5 m ahead saying \"come here\" (log: {run_log}): \
             the robot ended {:.2} m from the come-here point (estimated position; the criterion: within 1 m).",
            (p - come_here).length()
        );
    }
    Ok(ExitCode::SUCCESS)
}
