//! `lure inspect PATH [--json]`: what is in a log or a directory of logs: topics, message counts and
//! rates, gaps, anything odd, and per scenario the total time and episode count (paper Fig. 5).

use crate::log::{self, Session};
use crate::scene;
use serde::Serialize;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// An .mcap log, or a directory searched recursively for them.
    pub path: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Default, Serialize)]
struct ScenarioTotals {
    time_s: f64,
    episodes: usize,
}

fn find_logs(path: &Path) -> anyhow::Result<Vec<PathBuf>> {
    anyhow::ensure!(path.exists(), "{}: no such file or directory", path.display());
    Ok(log::find_logs(path)?)
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let files = find_logs(&args.path)?;
    anyhow::ensure!(!files.is_empty(), "{}: no .mcap logs found", args.path.display());
    let mut sessions = Vec::new();
    let mut failures = Vec::new();
    let mut scenarios: BTreeMap<String, ScenarioTotals> = BTreeMap::new();
    for f in &files {
        match log::read_session(f) {
            Ok(s) => {
                let sc = match scene::reconstruct(&s) {
                    Ok(sc) => sc,
                    Err(e) => {
                        failures.push((f.clone(), format!("{e:#}")));
                        continue;
                    }
                };
                for e in &sc.episodes {
                    let t = scenarios.entry(e.scenario.name().to_string()).or_default();
                    t.time_s += e.duration_s();
                    t.episodes += 1;
                }
                sessions.push((s, sc.episodes.len()));
            }
            Err(e) => failures.push((f.clone(), e.to_string())),
        }
    }
    if args.json {
        let out = json!({
            "sessions": sessions.iter().map(|(s, n)| session_json(s, *n)).collect::<Vec<_>>(),
            "scenarios": scenarios,
            "failed": failures.iter().map(|(p, e)| json!({"path": p, "error": e})).collect::<Vec<_>>(),
        });
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        for (s, n) in &sessions {
            print_session(s, *n)?;
        }
        if !scenarios.is_empty() {
            outln!("\n{:<14} {:>10} {:>9}", "scenario", "time (s)", "episodes");
            for (name, t) in &scenarios {
                outln!("{:<14} {:>10.1} {:>9}", name, t.time_s, t.episodes);
            }
        }
        for (p, e) in &failures {
            eprintln!("error: {}: {e}", p.display());
        }
    }
    Ok(if failures.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(2) })
}

fn session_json(s: &Session, episodes: usize) -> serde_json::Value {
    let (a, b) = s.span_ns();
    json!({
        "path": s.path, "subject": s.info.subject, "source": s.info.source, "scenarios": s.info.scenarios,
        "schema_version": s.info.schema_version, "duration_s": (b - a) as f64 * 1e-9, "episodes": episodes,
        "truncated": s.report.truncated, "warnings": s.report.warnings,
        "topics": s.report.topics.iter().map(|(k, t)| (k.clone(), json!({
            "count": t.count, "rate_hz": t.rate_hz(), "max_gap_s": t.max_gap_ns as f64 * 1e-9, "gaps": t.gaps,
            "duplicates": t.duplicates, "out_of_order": t.out_of_order, "decode_errors": t.decode_errors,
        }))).collect::<serde_json::Map<_, _>>(),
    })
}

fn print_session(s: &Session, episodes: usize) -> std::io::Result<()> {
    let (a, b) = s.span_ns();
    // Episodes are split at verbal commands: a session in which nobody spoke has none.
    let why = if episodes > 0 {
        ""
    } else if s.info.scenarios.is_empty() && s.markers.is_empty() {
        " (no scenario: a run, not a demonstration)"
    } else if s.verbal.is_empty() {
        " (no verbal commands)"
    } else {
        ""
    };
    outln!(
        "{}: subject {}, {:?}, {:.1} s, {} episodes{why}, schema v{}",
        s.path.display(),
        s.info.subject,
        s.info.source,
        (b - a) as f64 * 1e-9,
        episodes,
        s.info.schema_version
    );
    outln!(
        "  {:<20} {:>8} {:>9} {:>10} {:>5} {:>5} {:>5} {:>5}",
        "topic",
        "count",
        "rate Hz",
        "max gap s",
        "gaps",
        "dup",
        "ooo",
        "bad"
    );
    for (topic, t) in &s.report.topics {
        if t.count == 0 && t.decode_errors == 0 {
            continue;
        }
        outln!(
            "  {:<20} {:>8} {:>9.1} {:>10.3} {:>5} {:>5} {:>5} {:>5}",
            topic,
            t.count,
            t.rate_hz(),
            t.max_gap_ns as f64 * 1e-9,
            t.gaps,
            t.duplicates,
            t.out_of_order,
            t.decode_errors
        );
    }
    for w in &s.report.warnings {
        outln!("  warning: {w}");
    }
    Ok(())
}
