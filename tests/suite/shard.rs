//! Sharded evaluation: `lure eval nav --shard I/N` in separate processes, `lure report merge` of the parts,
//! against one whole `lure eval nav --json` run.

use super::util::{lure, ok, repo};
use std::process::Command;

/// Synthetic sessions of `scenarios`, three episodes each, under `dir`/sessions.
fn sessions(dir: &std::path::Path, scenarios: &[&str]) -> String {
    let d = dir.join("sessions").to_str().unwrap().to_string();
    for scenario in scenarios {
        ok(&lure(&["collect", "--synthetic", "--scenario", scenario, "--episodes", "3", "--quiet", "--out", &d]));
    }
    d
}

/// The Ray cluster the Ray tests run on: `LURE_RAY_URL` (the head's dashboard; `.ci/run` starts one on
/// loopback and sets `LURE_REQUIRE_RAY`); without one they are skipped, saying so, unless it is required.
fn ray_url() -> Option<String> {
    match std::env::var("LURE_RAY_URL") {
        Ok(u) => Some(u),
        Err(_) => {
            assert!(std::env::var_os("LURE_REQUIRE_RAY").is_none(), "LURE_REQUIRE_RAY is set but LURE_RAY_URL is not");
            eprintln!("skipped: no Ray cluster (set LURE_RAY_URL=http://HEAD:8265)");
            None
        }
    }
}

/// The report without `wall_s`, the one field that differs.
fn without_wall(text: &str) -> String {
    text.lines().filter(|l| !l.trim_start().starts_with("\"wall_s\"")).collect::<Vec<_>>().join("\n")
}

#[test]
fn three_shards_merge_into_the_whole_evaluation_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let d = &sessions(dir.path(), &["come-here", "zigzag"]);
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

/// The pid of a running `lure eval nav ... --shard {shard}` (Linux: /proc).
fn shard_pid(shard: &str) -> Option<u32> {
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else { continue };
        let args: Vec<String> = cmd.split(|b| *b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
        let is_lure = args.first().is_some_and(|a| a.ends_with("/lure"));
        if is_lure && args.windows(2).any(|w| w[0] == "--shard" && w[1] == shard) {
            return Some(pid);
        }
    }
    None
}

/// `lure eval nav --ray URL --shards 2` on a running Ray cluster (`LURE_RAY_URL`, e.g. http://127.0.0.1:8265;
/// `.ci/run` starts one on loopback): one shard's process is killed mid-run, Ray reports its job failed, the
/// shard is resubmitted, and the merged report is still the whole evaluation's.
#[test]
fn ray_shards_survive_a_killed_worker_and_merge_into_the_whole() {
    let Some(url) = ray_url() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = &sessions(dir.path(), &["come-here", "zigzag"]);
    let eval =
        ["eval", "nav", "--policy", "expert", "--data", d, "--robots", "4", "--set", "nav.eval_scales=[0.9,1.0]"];
    let whole = lure(&[&eval[..], &["--json"]].concat());
    ok(&whole);
    let child = Command::new(env!("CARGO_BIN_EXE_lure"))
        .args([&eval[..], &["--json", "--ray", &url, "--shards", "2", "--retries", "2"]].concat())
        .current_dir(repo())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Kill shard 1's process as soon as it runs.
    let t0 = std::time::Instant::now();
    let killed = loop {
        if let Some(pid) = shard_pid("1/2") {
            break Command::new("kill").args(["-9", &pid.to_string()]).status().unwrap().success();
        }
        assert!(t0.elapsed().as_secs() < 120, "shard 1/2 never started");
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert!(killed);
    let o = child.wait_with_output().unwrap();
    let err = ok(&o);
    assert!(err.contains("shard-1-of-2: Failed, retrying as"), "{err}");
    let (w, r) = (String::from_utf8(whole.stdout).unwrap(), String::from_utf8(o.stdout).unwrap());
    assert_eq!(without_wall(&r), without_wall(&w), "{err}");
}

/// `lure train nav --ray URL --shards 2` (`LURE_RAY_URL`): each round's rollouts as two Ray jobs, the
/// learner aggregating their rows, gives the policy and the aggregate an unsharded run gives, to the bit.
#[test]
fn ray_sharded_dagger_rounds_train_the_same_policy() {
    let Some(url) = ray_url() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = &sessions(dir.path(), &["come-here", "go-there"]);
    let small = ["--set", "nav.dagger_iterations=2", "--set", "nav.epochs=10", "--set", "nav.hidden=[32]"];
    let (a, b) = (dir.path().join("whole.safetensors"), dir.path().join("sharded.safetensors"));
    let train = ["train", "nav", "--method", "lure", "--data", d, "--set", "nav.robots_per_episode=2"];
    ok(&lure(&[&train[..], &small, &["--out", a.to_str().unwrap()]].concat()));
    let err =
        ok(&lure(&[&train[..], &small, &["--out", b.to_str().unwrap(), "--ray", &url, "--shards", "2"]].concat()));
    assert!(err.contains("round-1-share-1-of-2: Succeeded") && err.contains("round 2/2"), "{err}");
    let side = |p: &std::path::Path| std::fs::read(format!("{}.data.safetensors", p.display())).unwrap();
    assert!(side(&a) == side(&b), "the aggregated rows differ");
    let (ta, tb) = (
        candle_core::safetensors::load(&a, &candle_core::Device::Cpu).unwrap(),
        candle_core::safetensors::load(&b, &candle_core::Device::Cpu).unwrap(),
    );
    assert_eq!(ta.len(), tb.len());
    for (k, t) in &ta {
        let flat = |t: &candle_core::Tensor| {
            t.flatten_all().unwrap().to_dtype(candle_core::DType::F32).unwrap().to_vec1::<f32>().unwrap()
        };
        assert_eq!(flat(t), flat(&tb[k]), "tensor {k}");
    }
    // The round's policy and parts beside --out are gone.
    let left: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(left.iter().all(|f| !f.contains(".round-")), "{left:?}");
}
