//! Sharded evaluation: `lure eval nav --shard I/N` in separate processes, `lure report merge` of the parts,
//! against one whole `lure eval nav --json` run.

use super::util::repo;
use std::process::{Command, Output};

fn lure(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lure")).args(args).current_dir(repo()).output().unwrap()
}

fn ok(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    err
}

/// The report without `wall_s`, the one field that differs.
fn without_wall(text: &str) -> String {
    text.lines().filter(|l| !l.trim_start().starts_with("\"wall_s\"")).collect::<Vec<_>>().join("\n")
}

#[test]
fn three_shards_merge_into_the_whole_evaluation_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("sessions");
    let d = data.to_str().unwrap();
    for scenario in ["come-here", "zigzag"] {
        ok(&lure(&["collect", "--synthetic", "--scenario", scenario, "--episodes", "3", "--quiet", "--out", d]));
    }
    let eval =
        ["eval", "nav", "--policy", "expert", "--data", d, "--robots", "2", "--set", "nav.eval_scales=[0.9,1.0]"];
    let whole = lure(&[&eval[..], &["--json"]].concat());
    ok(&whole);
    let whole = String::from_utf8(whole.stdout).unwrap();
    let mut parts = Vec::new();
    for i in 0..3 {
        let part = dir.path().join(format!("part{i}.json"));
        let err =
            ok(&lure(&[&eval[..], &["--shard", &format!("{i}/3"), "--partial", part.to_str().unwrap()]].concat()));
        assert!(err.contains(&format!("shard {i}/3: ")), "{err}");
        parts.push(part.to_str().unwrap().to_string());
    }
    // Given in any order.
    let merged = dir.path().join("merged.json");
    let args = ["report", "merge", &parts[2], &parts[0], &parts[1], "--out", merged.to_str().unwrap()];
    ok(&lure(&args));
    let merged = std::fs::read_to_string(&merged).unwrap();
    assert!(whole.contains("\"wall_s\"") && merged.contains("\"failures\""));
    assert_eq!(without_wall(&merged), without_wall(&whole));
    // A missing part, or a part of another evaluation, is refused by name.
    let o = lure(&["report", "merge", &parts[0], &parts[1]]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("shards missing: 2/3"));
    let other = dir.path().join("other.json");
    let mut args = eval.to_vec();
    args[7] = "1";
    ok(&lure(&[&args[..], &["--shard", "2/3", "--partial", other.to_str().unwrap()]].concat()));
    let o = lure(&["report", "merge", &parts[0], &parts[1], other.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("other.json") && err.contains("not the evaluation"), "{err}");
}
