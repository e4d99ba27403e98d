//! `lure eval`: evaluation protocols. `lure eval tracker` runs the velocity tracker protocol
//! (`locomotion::eval`) and prints a table and, with `--json`, the figures.

use super::SetupArgs;
use crate::locomotion::eval::{BOX_APPROACH_MPS, BOX_SPEED_HEIGHT_M, EvalSetup, evaluate};
use crate::locomotion::policy::{PolicyTracker, TrackerChoice, shipped_tracker};
use crate::locomotion::{TrotController, TrotParams};
use anyhow::Context;
use std::process::ExitCode;
use std::time::Instant;

// The navigation arguments are larger than the tracker's; the enum is parsed once per run.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, clap::Subcommand)]
pub enum Eval {
    /// The velocity tracker protocol: command grid with pushes, standing drift, boxes, tires.
    Tracker(TrackerArgs),
    /// The navigation protocol (paper V-C): success and navigation error per scenario.
    Nav(super::eval_nav::NavEvalArgs),
    /// The multi-obstacle course (paper V-F): laps in a row through `lure deploy --robot sim`, a synthetic
    /// person commanding in real time over NatNet and UDP.
    Course(super::eval_course::CourseArgs),
}

#[derive(Debug, clap::Args)]
pub struct TrackerArgs {
    #[command(flatten)]
    pub setup: SetupArgs,
    /// The tracker: `shipped` (the shipped learned tracker), a learned one's file from `lure train tracker`
    /// (safetensors, with FILE.json beside it), or `trot` (the model-based trot controller). Its run-time
    /// options with `--set tracker.KEY=VALUE` (`prior_terrain_margin_m`, `prior_follow_terrain`,
    /// `prior_gap_narrowing_m`, `yaw_rate_integral_per_s`, `yaw_rate_integral_max_radps`; the trot controller
    /// takes the first three).
    #[arg(long, value_name = "FILE|trot|shipped", default_value = "shipped")]
    pub tracker: TrackerChoice,
    /// A learned tracker's file: the same as `--tracker FILE`.
    #[arg(long, value_name = "FILE", conflicts_with = "tracker")]
    pub policy: Option<std::path::PathBuf>,
    /// Robots per test.
    #[arg(long, default_value_t = 20)]
    pub robots: usize,
    /// Seed of the pushes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(e: Eval) -> anyhow::Result<ExitCode> {
    let a = match e {
        Eval::Tracker(a) => a,
        Eval::Nav(a) => return super::eval_nav::run(a),
        Eval::Course(a) => return super::eval_course::run(a),
    };
    anyhow::ensure!(a.robots > 0, "--robots must be at least 1");
    let sets = a.setup.overrides(&["robot", "sim", "scene", "tracker"])?;
    let setup = a.setup.load(&sets)?;
    let tracker_sets = sets.of("tracker");
    let choice = a.policy.clone().map_or(a.tracker.clone(), TrackerChoice::File);
    let learned = match choice {
        TrackerChoice::Trot => None,
        TrackerChoice::File(p) => Some(p),
        TrackerChoice::Shipped => Some(shipped_tracker().context("--tracker shipped: give --tracker FILE or trot")?),
    };
    let es = EvalSetup {
        sim: &setup.sim_cfg,
        robot: &setup.robot_cfg,
        model: setup.model.clone(),
        robots: a.robots,
        seed: a.seed,
    };
    let t0 = Instant::now();
    let report = match &learned {
        Some(p) => evaluate(&es, &PolicyTracker::load(p, &setup.sim_cfg, &setup.model, &tracker_sets)?),
        None => {
            // The trot controller takes the prior's run-time options (its terrain-aware swing and stance),
            // applied and checked as on a learned tracker's record.
            if let Some(set) = tracker_sets.iter().find(|s| s.trim_start().starts_with("yaw_rate_integral")) {
                anyhow::bail!(
                    "--set `tracker.{set}`: the trot controller has no yaw-rate integral (a learned tracker's)"
                );
            }
            let cfg = crate::locomotion::policy::with_run_time_sets(
                &crate::config::TrackerTrainConfig::default(),
                "--set tracker",
                &tracker_sets,
            )?;
            let params = TrotParams::prior(&cfg, &setup.sim_cfg);
            evaluate(&es, &TrotController::new(&setup.model, params))
        }
    };
    let wall_s = t0.elapsed().as_secs_f64();
    if a.json {
        let mut v = serde_json::to_value(&report)?;
        v["wall_s"] = serde_json::json!(wall_s);
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    outln!("tracker {} , {} robots per test, {:.1} s", report.tracker, report.robots, wall_s);
    outln!(
        "{:>8} {:>9} {:>12} {:>12} {:>14} {:>14} {:>6}",
        "v m/s",
        "w rad/s",
        "|dv| m/s",
        "|dw| rad/s",
        "|mean dv| m/s",
        "|mean dw| r/s",
        "falls"
    );
    for c in &report.grid {
        outln!(
            "{:>8.2} {:>9.2} {:>12.3} {:>12.3} {:>14.3} {:>14.3} {:>5.0}%",
            c.speed_mps,
            c.yaw_rate_radps,
            c.lin_vel_error_mps,
            c.yaw_rate_error_radps,
            c.lin_vel_bias_mps,
            c.yaw_rate_bias_radps,
            c.fall_rate * 100.0
        );
    }
    outln!(
        "mean velocity error {:.3} m/s, yaw-rate error {:.3} rad/s (of the mean velocity: {:.3} m/s, {:.3} rad/s), falls {:.1}%",
        report.lin_vel_error_mps,
        report.yaw_rate_error_radps,
        report.lin_vel_bias_mps,
        report.yaw_rate_bias_radps,
        report.fall_rate * 100.0
    );
    outln!("standing drift {:.3} m", report.stand_drift_m);
    let pc = |x: f32| x * 100.0;
    for (h, o) in &report.box_outcomes {
        outln!(
            "box {h} m cleared by {:.0}% (at {BOX_APPROACH_MPS} m/s; fell {:.0}%: backwards {:.0}%, forwards {:.0}%, \
             sideways {:.0}%, down {:.0}%; stopped short {:.0}%, on it {:.0}%; {:.2} m off line at its centre; \
             past it in {:.1} s, tilted up to {:.0} deg on the way)",
            pc(o.passed),
            pc(o.fell),
            pc(o.fell_backward),
            pc(o.fell_forward),
            pc(o.fell_sideways),
            pc(o.fell_collapsed),
            pc(o.short_of_it),
            pc(o.on_it),
            o.offset_at_centre_m,
            o.time_to_pass_s,
            o.max_tilt_passed_deg
        );
    }
    for (v, r) in &report.box_clear_rate_by_speed {
        outln!("box {BOX_SPEED_HEIGHT_M:.2} m at {v} m/s cleared by {:.0}%", r * 100.0);
    }
    for (key, o) in &report.box_outcomes_walking {
        let (h, v) = key.split_once('@').unwrap_or((key, "?"));
        outln!(
            "box {h} m at {v} m/s cleared by {:.0}% (fell {:.0}%; {:.2} m off line at its centre)",
            pc(o.passed),
            pc(o.fell),
            o.offset_at_centre_m
        );
    }
    let t = &report.tire_outcome;
    outln!(
        "tire gap passed by {:.0}% (a foot on a tire {:.0}%, fell {:.0}%, stopped short {:.0}%, between {:.0}%)",
        pc(t.passed),
        pc(t.failed),
        pc(t.fell),
        pc(t.short_of_it),
        pc(t.on_it)
    );
    Ok(ExitCode::SUCCESS)
}
