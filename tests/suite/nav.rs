//! The navigation module end to end on a few synthetic sessions: training by LURE and BC lowers the
//! validation loss, the evaluation prints the contract's JSON and writes its report, and a policy is
//! refused when its inputs differ.

use super::util::{lure, ok};
use std::path::Path;

fn sessions(dir: &Path) -> String {
    let data = dir.join("sessions");
    let d = data.to_str().unwrap().to_string();
    for scenario in ["come-here", "go-there"] {
        ok(&lure(&["collect", "--synthetic", "--scenario", scenario, "--episodes", "5", "--quiet", "--out", &d]));
    }
    d
}

/// Per round (0: untrained), the validation loss `key` of a trained policy.
fn val_losses(policy: &Path, key: &str) -> Vec<f64> {
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{}.json", policy.display())).unwrap()).unwrap();
    meta["record"]["rounds"].as_array().unwrap().iter().map(|r| r[key].as_f64().unwrap()).collect()
}

#[test]
fn training_lowers_the_validation_loss_and_evaluation_reports() {
    let dir = tempfile::tempdir().unwrap();
    let data = sessions(dir.path());
    let lure_p = dir.path().join("lure.safetensors");
    let bc_p = dir.path().join("bc.safetensors");
    let small = [
        "--set",
        "nav.dagger_iterations=3",
        "--set",
        "nav.epochs=30",
        "--set",
        "nav.hidden=[64]",
        "--set",
        "nav.robots_per_episode=2",
    ];
    let mut args = vec!["train", "nav", "--method", "lure", "--data", &data, "--out", lure_p.to_str().unwrap()];
    args.extend(small);
    let err = ok(&lure(&args));
    assert!(err.contains("round 3/3"), "{err}");
    // DAgger's objective: the policy against the local expert on the states it visits itself, in held-out
    // episodes.
    let v = val_losses(&lure_p, "on_policy_val_loss");
    assert_eq!(v.len(), 4, "untrained + 3 rounds");
    assert!(v[3] < v[0], "LURE on-policy validation loss {v:?} must fall below the untrained policy's");
    let mut args = vec!["train", "nav", "--method", "bc", "--data", &data, "--out", bc_p.to_str().unwrap()];
    args.extend(small);
    ok(&lure(&args));
    // BC refits the same demonstrations each round: every fitted round must be well under the untrained
    // policy, and the last under the first (from one round to the next it may wobble as the fit overfits
    // these ten episodes; with the command clock: 0.220, 0.130, 0.110, 0.105 m^2).
    let v = val_losses(&bc_p, "val_loss");
    assert!(v[1..].iter().all(|l| *l < 0.7 * v[0]) && v[3] < v[1], "BC validation loss {v:?} must fall");
    // GAIL never regresses onto a label: its discriminator's verdict alone must bring its goals toward the
    // held-out demonstrations', and keep them within reach (max_goal_m; an unbounded generator ran off to
    // ~20 m, 480 m^2, on these sessions). Adversarial, it oscillates: on these sessions, 5 rounds went 0.17,
    // 0.84, 0.39, 1.49, 0.11, 0.13 m^2 (with the tracker shipped before: 0.18 -> 0.05), both robots in one
    // scene; with a scene each (the default since), 0.21, 0.61, 0.89, 0.52, 0.26, 0.33: five rounds do not
    // settle it, so this check keeps the one scene it was sized on.
    let gail_p = dir.path().join("gail.safetensors");
    let mut args = vec!["train", "nav", "--method", "gail", "--data", &data, "--out", gail_p.to_str().unwrap()];
    args.extend(["--set", "nav.dagger_iterations=5", "--set", "nav.epochs=30", "--set", "nav.hidden=[64]"]);
    args.extend(["--set", "nav.robots_per_episode=2", "--set", "nav.scenes_per_episode=1"]);
    ok(&lure(&args));
    let v = val_losses(&gail_p, "val_loss");
    assert_eq!(v.len(), 6, "untrained + 5 rounds: {v:?}");
    assert!(v.iter().all(|l| *l < 9.0), "GAIL's goals must stay within reach: validation loss {v:?} m^2");
    assert!(v[5] < v[0], "GAIL validation loss {v:?} must fall below the untrained policy's");

    let report = dir.path().join("report");
    let plots = dir.path().join("plots");
    let o = lure(&[
        "eval",
        "nav",
        "--policy",
        lure_p.to_str().unwrap(),
        "--data",
        &data,
        "--robots",
        "1",
        "--json",
        "--set",
        "nav.eval_scales=[1.0]",
        "--report",
        report.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
    ]);
    ok(&o);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let r = &j["reports"][0];
    assert_eq!(r["method"], "lure");
    for k in ["success_rate", "navigation_error_m", "navigation_mse_m2"] {
        assert!(r[k].is_number(), "{k}: {r}");
    }
    // The average is the paper's, over every scenario but stop; `with_stop` averages them all.
    let scenarios = r["scenarios"].as_object().unwrap();
    let mean = |keep: &dyn Fn(&str) -> bool| {
        let v: Vec<f64> =
            scenarios.iter().filter(|(k, _)| keep(k)).map(|(_, s)| s["success_rate"].as_f64().unwrap()).collect();
        (v.iter().sum::<f64>() / v.len() as f64, v.len())
    };
    let (paper, n) = mean(&|k| k != "stop");
    assert!((r["success_rate"].as_f64().unwrap() - paper).abs() < 1e-5, "{r}");
    assert_eq!(r["average_scenarios"].as_array().unwrap().len(), n);
    let (all, n) = mean(&|_| true);
    assert!((r["with_stop"]["success_rate"].as_f64().unwrap() - all).abs() < 1e-5, "{r}");
    assert_eq!(r["with_stop"]["scenarios"].as_array().unwrap().len(), n);
    for s in ["come-here", "go-there"] {
        let sc = &r["scenarios"][s];
        assert!(sc["success_rate"].is_number() && sc["navigation_error_m"].is_number());
        // One scale: its success is the scenario's; every failed run is listed with the criterion's verdict.
        let rate = sc["success_rate"].as_f64().unwrap();
        assert_eq!(sc["success_by_scale"]["1"].as_f64(), Some(rate), "{sc}");
        let failures = sc["failures"].as_array().unwrap();
        let runs = sc["runs"].as_f64().unwrap();
        assert!((failures.len() as f64 - runs * (1.0 - rate)).abs() < 1e-3, "{sc}");
        assert!(failures.iter().all(|f| f["detail"].as_str().is_some_and(|d| d.contains("final position"))), "{sc}");
        // ... and tallied by kind: these scenarios fail in one way only.
        assert!(failures.iter().all(|f| f["kinds"] == serde_json::json!(["end_beyond_1m"])), "{sc}");
        let tally = sc["failure_kinds"].as_object().unwrap();
        assert_eq!(tally.get("end_beyond_1m").and_then(|n| n.as_u64()).unwrap_or(0), failures.len() as u64, "{sc}");
        assert!(tally.len() <= 1, "{sc}");
    }
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(md.contains("| come-here |") && md.contains("0.9715"), "{md}");
    assert!(md.contains("| average (the paper's: all but stop) |") && md.contains("| average with stop |"), "{md}");
    let failed: usize =
        r["scenarios"].as_object().unwrap().values().map(|s| s["failures"].as_array().unwrap().len()).sum();
    assert_eq!(md.contains("### Why runs failed (training episodes)"), failed > 0, "{md}");
    let fig = std::fs::read_to_string(report.join("fig6.svg")).unwrap();
    assert!(fig.starts_with("<svg"));
    // Fig. 6's last group is the paper's average, one bar per method and panel.
    let average = format!("lure average: {:.3}", r["success_rate"].as_f64().unwrap());
    assert!(fig.contains(&average), "{average} not in {fig}");
    // One picture per run, under method / split / scenario, with the run's verdict.
    let training = plots.join("lure").join("training");
    let mut pictures = 0;
    for s in r["scenarios"].as_object().unwrap().keys() {
        for f in std::fs::read_dir(training.join(s)).unwrap() {
            let svg = std::fs::read_to_string(f.unwrap().path()).unwrap();
            assert!(svg.starts_with("<svg") && (svg.contains("success: ") || svg.contains("failure: ")));
            pictures += 1;
        }
    }
    assert_eq!(pictures, r["episodes"].as_u64().unwrap() as usize, "one scale, one robot: a picture per episode");

    // One scenario alone: the same runs as in the whole evaluation; a name that is no scenario is refused.
    let args = ["eval", "nav", "--policy", lure_p.to_str().unwrap(), "--data", &data, "--robots", "1", "--json"];
    let o = lure(&[&args[..], &["--set", "nav.eval_scales=[1.0]", "--scenario", "go-there"]].concat());
    ok(&o);
    let one: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let one = &one["reports"][0];
    assert_eq!(one["scenarios"].as_object().unwrap().keys().collect::<Vec<_>>(), ["go-there"], "{one}");
    assert_eq!(one["scenarios"]["go-there"], r["scenarios"]["go-there"]);
    assert_eq!(one["episodes"], one["scenarios"]["go-there"]["runs"], "one scale, one robot: a run per episode");
    // Grounding (on by default, as in `lure deploy`) understands every recorded command as itself.
    let g = &r["verbal"]["grounding"];
    assert!(g["inputs"].as_u64().unwrap() > 0 && g["right"] == g["inputs"], "{g}");
    // Reworded with wordings training never sees: each grounded, right, wrong or not understood; without
    // grounding the policy hears the words themselves.
    let reworded =
        ["--wordings", "data/wordings-heldout.toml", "--set", "nav.eval_scales=[1.0]", "--scenario", "go-there"];
    let o = lure(&[&args[..], &reworded[..]].concat());
    ok(&o);
    let w: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let v = &w["reports"][0]["verbal"];
    assert!(v["wordings"].as_str().unwrap().ends_with("wordings-heldout.toml") && v["reworded"].as_u64().unwrap() > 0);
    let n = |k: &str| v["grounding"][k].as_u64().unwrap();
    assert_eq!(n("right") + n("wrong") + n("not_understood"), n("inputs"), "{v}");
    let o = lure(&[&args[..], &reworded[..], &["--no-grounding"]].concat());
    ok(&o);
    let w: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(w["reports"][0]["verbal"]["grounding"].is_null());
    let o = lure(&[&args[..], &["--wordings", "no-such-wordings.toml"]].concat());
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("no-such-wordings.toml"));
    let o = lure(&[&args[..], &["--scenario", "swim"]].concat());
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("'swim'") && err.contains("--scenario") && err.contains("jump-over"), "{err}");

    // The modality ablation: one modality alone, named in the report; not into a Fig. 6 report.
    let o = lure(
        &[&args[..], &["--set", "nav.eval_scales=[1.0]", "--scenario", "go-there", "--modalities", "verbal"]].concat(),
    );
    ok(&o);
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(m["reports"][0]["modalities"], "verbal");
    assert_eq!(r["modalities"], "both");
    let o = lure(&[&args[..], &["--modalities", "gesture", "--report", report.to_str().unwrap()]].concat());
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--report"));

    // Fine-tuning (new-user adaptation) starts from the base's weights and continues its rounds.
    let ft = dir.path().join("ft.safetensors");
    let mut args2 = vec!["train", "nav", "--method", "lure", "--data", &data, "--init", lure_p.to_str().unwrap()];
    args2.extend(["--out", ft.to_str().unwrap(), "--set", "nav.dagger_iterations=1"]);
    args2.extend(&small[2..]);
    let err = ok(&lure(&args2));
    assert!(err.contains("round 4/4"), "{err}");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{}.json", ft.display())).unwrap()).unwrap();
    let rounds: Vec<u64> =
        meta["record"]["rounds"].as_array().unwrap().iter().map(|r| r["round"].as_u64().unwrap()).collect();
    assert_eq!(rounds, [3, 4]);
    assert!(meta["record"]["init"].as_str().unwrap().ends_with("lure.safetensors"));
    // Its round 3 is the base itself, on the same validation episodes.
    let (base, tuned) = (val_losses(&lure_p, "val_loss"), val_losses(&ft, "val_loss"));
    assert!((base[3] - tuned[0]).abs() < 1e-6, "{base:?} {tuned:?}");

    // A policy trained with another encoder is refused, naming the field.
    let meta_path = format!("{}.json", lure_p.display());
    let meta = std::fs::read_to_string(&meta_path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&meta).unwrap();
    v["layout"]["encoder"] = "intfloat/e5-base-v2".into();
    std::fs::write(&meta_path, serde_json::to_string(&v).unwrap()).unwrap();
    let o = lure(&["eval", "nav", "--policy", lure_p.to_str().unwrap(), "--data", &data, "--robots", "1"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("layout.encoder") && err.contains("e5-base"), "{err}");
}

fn weights(p: &Path) -> Vec<(String, Vec<f32>)> {
    let mut t: Vec<_> = candle_core::safetensors::load(p, &candle_core::Device::Cpu)
        .unwrap()
        .into_iter()
        .map(|(k, v)| (k, v.flatten_all().unwrap().to_vec1::<f32>().unwrap()))
        .collect();
    t.sort_by(|a, b| a.0.cmp(&b.0));
    t
}

#[test]
fn a_resumed_run_ends_where_an_uninterrupted_one_does() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("s");
    let d = data.to_str().unwrap();
    ok(&lure(&["collect", "--synthetic", "--scenario", "come-here", "--episodes", "2", "--quiet", "--out", d]));
    let small = ["--set", "nav.epochs=3", "--set", "nav.hidden=[32]", "--set", "nav.robots_per_episode=1"];
    let run = |out: &Path, rounds: &str, resume: bool| {
        let mut args = vec!["train", "nav", "--method", "dagger", "--data", d, "--out", out.to_str().unwrap()];
        args.extend(small);
        let r = format!("nav.dagger_iterations={rounds}");
        args.extend(["--set", &r]);
        if resume {
            args.push("--resume");
        }
        lure(&args)
    };
    let straight = dir.path().join("straight.safetensors");
    ok(&run(&straight, "2", false));
    let resumed = dir.path().join("resumed.safetensors");
    ok(&run(&resumed, "1", false));
    let err = ok(&run(&resumed, "2", true));
    assert!(err.contains("round 2/2") && !err.contains("round 1/2"), "{err}");
    assert_eq!(weights(&resumed), weights(&straight), "resumed weights differ from the uninterrupted run's");
    let rounds = |p: &Path| -> Vec<(serde_json::Value, serde_json::Value)> {
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(format!("{}.json", p.display())).unwrap()).unwrap();
        meta["record"]["rounds"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| (r["rows"].clone(), r["train_loss"].clone()))
            .collect()
    };
    assert_eq!(rounds(&resumed).len(), 3, "untrained + 2 rounds");
    assert_eq!(rounds(&resumed), rounds(&straight));
    // Another config, another method, or nothing to resume: clear errors.
    let mut args = vec!["train", "nav", "--method", "dagger", "--data", d, "--out", resumed.to_str().unwrap()];
    args.extend(["--set", "nav.epochs=4", "--set", "nav.hidden=[32]", "--set", "nav.robots_per_episode=1", "--resume"]);
    let o = lure(&args);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("another navigation config"));
    let o = lure(&["train", "nav", "--method", "lure", "--data", d, "--out", resumed.to_str().unwrap(), "--resume"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("not `lure`"));
    let none = dir.path().join("none.safetensors");
    let o = lure(&["train", "nav", "--data", d, "--out", none.to_str().unwrap(), "--resume"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("none.safetensors"));
}

#[test]
fn missing_data_and_policies_are_clear_errors() {
    let o = lure(&["train", "nav", "--data", "no/such/dir", "--out", "/tmp/x.safetensors"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("lure collect --synthetic --dataset"));
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("s");
    ok(&lure(&["collect", "--synthetic", "--scenario", "stop", "--episodes", "1", "--out", data.to_str().unwrap()]));
    let o = lure(&["eval", "nav", "--policy", "no_such.safetensors", "--data", data.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no_such.safetensors.json"));
}

/// `lure report paper` at its smallest (one "novel" subject, one scale, one fine-tuning round, no ablation):
/// Fig. 5 and Table I with the paper's figures beside ours and the commands that made them; a rerun reuses
/// every result.
#[test]
fn report_paper_makes_table_one_and_reuses_its_results() {
    let dir = tempfile::tempdir().unwrap();
    let data = sessions(dir.path());
    let base = dir.path().join("base.safetensors");
    let small = ["--set", "nav.epochs=20", "--set", "nav.hidden=[32]", "--set", "nav.robots_per_episode=2"];
    let mut args = vec!["train", "nav", "--method", "bc", "--data", &data, "--out", base.to_str().unwrap()];
    args.extend(["--set", "nav.dagger_iterations=1"]);
    args.extend(small);
    ok(&lure(&args));
    let out = dir.path().join("paper");
    let report = [
        "report",
        "paper",
        "--data",
        &data,
        "--out",
        out.to_str().unwrap(),
        "--base",
        base.to_str().unwrap(),
        "--novel-subject",
        "1",
        "--no-ablation",
        "--no-course",
        "--method",
        "lure",
        "--method",
        "bc",
        "--robots",
        "1",
        "--set",
        "nav.eval_scales=[1.0]",
        "--set",
        "nav.dagger_iterations=1",
        "--set",
        "nav.epochs=20",
        "--set",
        "nav.robots_per_episode=2",
    ];
    let err = ok(&lure(&report));
    assert!(err.contains("running lure train nav --method lure") && !err.contains("reusing"), "{err}");
    let md = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(md.contains("## Fig. 5: the data set") && md.contains("| come-here | 0."), "{md}");
    assert!(md.contains("## Table I") && md.contains("(paper 0.66 -> 0.87)") && md.contains("--init"), "{md}");
    assert!(!md.contains("## Table II") && !md.contains("course"));
    // Fig. 6: the base as LURE, BC trained into methods/; each figure also as bars.
    assert!(md.contains("## Fig. 6") && md.contains("| lure: success | error m | bc: success |"), "{md}");
    assert!(out.join("methods/bc.safetensors").exists());
    for svg in ["fig5.svg", "fig6.svg", "table1.svg"] {
        assert!(std::fs::read_to_string(out.join(svg)).unwrap().starts_with("<svg"), "{svg}");
    }
    let after: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("adaptation/after-s1.json")).unwrap()).unwrap();
    assert_eq!(after["reports"][0]["method"], "lure");
    let err = ok(&lure(&report));
    assert!(!err.contains("running") && err.matches("reusing").count() == 7, "{err}");
    assert_eq!(std::fs::read_to_string(out.join("README.md")).unwrap(), md);
}
