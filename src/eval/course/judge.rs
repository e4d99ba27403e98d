//! Each command of a course run judged on the run's log by its scenario's criterion
//! ([`crate::scenario::success`]), over the robot's true path from the command to the next one: zigzag
//! through the tires' midpoints, never over a tire or on one; stop within 0.5 m of where the robot was told;
//! jump over through the three points across the box; go there ending within 1 m of the start. A lap is
//! done when all its commands are.

use super::Layout;
use super::person::Segment;
use crate::config::ObstacleConfig;
use crate::geom::Vec3;
use crate::scenario::{Scenario, success};
use anyhow::Context;
use serde::Serialize;
use std::path::Path;

/// The robot's true path through the run (the simulator's), from deploy's `/lure/deploy` messages.
#[derive(Debug, Clone, Default)]
pub struct Track {
    /// Log time, s.
    pub t_s: Vec<f64>,
    pub position: Vec<Vec3>,
    pub touching: Vec<bool>,
}

impl Track {
    /// The samples in [from, to).
    pub fn window(&self, from: f64, to: f64) -> std::ops::Range<usize> {
        let a = self.t_s.partition_point(|t| *t < from);
        let b = self.t_s.partition_point(|t| *t < to);
        a..b.max(a)
    }
}

/// Reads the track of a `lure deploy --robot sim` log.
pub fn read_track(log: &Path) -> anyhow::Result<Track> {
    let bytes = std::fs::read(log).with_context(|| format!("reading {}", log.display()))?;
    let mut track = Track::default();
    let stream = mcap::MessageStream::new(&bytes).with_context(|| format!("{}: not an MCAP file", log.display()))?;
    for m in stream {
        let m = m.with_context(|| format!("{}: a broken record", log.display()))?;
        if m.channel.topic != crate::log::topics::DEPLOY {
            continue;
        }
        let tick: crate::log::DeployTickMsg = serde_json::from_slice(&m.data)
            .with_context(|| format!("{}: a {} message that is not a deploy tick", log.display(), m.channel.topic))?;
        let Some(p) = tick.true_position_m else {
            anyhow::bail!("{}: no true positions (not a run of `lure deploy --robot sim`)", log.display());
        };
        track.t_s.push(m.log_time as f64 * 1e-9);
        track.position.push(Vec3::from_array(p));
        track.touching.push(tick.touching_obstacle.unwrap_or(false));
    }
    anyhow::ensure!(!track.t_s.is_empty(), "{}: no deploy ticks", log.display());
    Ok(track)
}

/// One command's verdict.
#[derive(Debug, Clone, Serialize)]
pub struct SegmentResult {
    pub scenario: Scenario,
    pub said_at_s: f64,
    pub success: bool,
    pub detail: String,
    pub timed_out: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct LapResult {
    pub lap: u32,
    pub success: bool,
    pub segments: Vec<SegmentResult>,
    /// The lap's span on the log's clock, s.
    pub from_s: f64,
    pub to_s: f64,
}

/// Judges every command of the run; laps in order, each with its commands.
pub fn judge(layout: &Layout, segments: &[Segment], track: &Track) -> Vec<LapResult> {
    let end = track.t_s.last().copied().unwrap_or(0.0) + 1.0;
    let mut laps: Vec<LapResult> = Vec::new();
    for (i, seg) in segments.iter().enumerate() {
        let to = segments.get(i + 1).map_or(end, |n| n.said_at_s);
        let r = track.window(seg.said_at_s, to);
        let path = &track.position[r.clone()];
        let touched = track.touching[r].iter().any(|t| *t);
        let outcome = match seg.scenario {
            Scenario::Zigzag => {
                let tires: Vec<(ObstacleConfig, bool)> = layout.tires.iter().map(|t| (t.clone(), false)).collect();
                success(Scenario::Zigzag, &tires, path, path, touched)
            }
            Scenario::JumpOver => {
                let b = layout.the_box.position();
                let (b, f) = (Vec3::new(b[0], b[1], 0.0), layout.box_forward);
                let reference = [b - f * 1.4, b + f * 1.4];
                success(Scenario::JumpOver, &[(layout.the_box.clone(), false)], &reference, path, touched)
            }
            Scenario::GoThere => {
                let t = seg.target_m.unwrap_or([0.0, 0.0]);
                success(Scenario::GoThere, &[], &[Vec3::new(t[0], t[1], 0.0)], path, touched)
            }
            _ => {
                let at = Vec3::new(seg.robot_at_m[0], seg.robot_at_m[1], 0.0);
                success(Scenario::Stop, &[], &[at], path, touched)
            }
        };
        let result = SegmentResult {
            scenario: seg.scenario,
            said_at_s: seg.said_at_s,
            success: outcome.success,
            detail: outcome.detail,
            timed_out: seg.timed_out,
        };
        match laps.last_mut() {
            Some(l) if l.lap == seg.lap => {
                l.success &= result.success;
                l.to_s = to;
                l.segments.push(result);
            }
            _ => laps.push(LapResult {
                lap: seg.lap,
                success: result.success,
                segments: vec![result],
                from_s: seg.said_at_s,
                to_s: to,
            }),
        }
    }
    // A lap cut short (the run ended first) is not done.
    let per_lap = layout.lap().len();
    for l in &mut laps {
        l.success &= l.segments.len() == per_lap;
    }
    laps
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::CourseConfig;

    fn seg(lap: u32, scenario: Scenario, t: f64, at: [f32; 2]) -> Segment {
        let target_m = (scenario == Scenario::GoThere).then_some([0.0, 0.0]);
        Segment { lap, scenario, words: String::new(), said_at_s: t, robot_at_m: at, target_m, timed_out: false }
    }

    /// A lap driven along a made-up path: weaving through the tires' gaps, stopping, over the box, back.
    #[test]
    fn a_lap_is_judged_command_by_command() {
        let square =
            CourseConfig { return_via_m: Vec::new(), box_m: [9.3, 0.0], box_yaw_rad: 0.0, ..Default::default() };
        let layout = Layout::new(&square);
        let mut pts = vec![];
        // Weave: through (3.1, 0) and (5.3, 0), beside the tires.
        for (x, y) in [(0.0, 0.0), (2.0, 0.85), (3.1, 0.0), (4.2, -0.85), (5.3, 0.0), (6.4, 0.85), (7.3, 0.0)] {
            pts.push(Vec3::new(x, y, 0.3));
        }
        let stop = pts.len();
        pts.push(Vec3::new(7.5, 0.0, 0.3));
        let jump = pts.len();
        for x in [7.9, 8.8, 9.3, 9.8, 10.7] {
            pts.push(Vec3::new(x, 0.0, 0.3));
        }
        let stop1 = pts.len();
        pts.push(Vec3::new(10.8, 0.0, 0.3));
        let back = pts.len();
        for (x, y) in [(8.0, 1.5), (4.0, 1.5), (0.5, 0.3)] {
            pts.push(Vec3::new(x, y, 0.3));
        }
        let stop2 = pts.len();
        pts.push(Vec3::new(0.4, 0.2, 0.3));
        // Densify so every criterion's closest-point test has samples.
        let mut track = Track::default();
        let mut t = 0.0;
        let mut times = vec![];
        for w in pts.windows(2) {
            times.push(t);
            for k in 0..20 {
                track.t_s.push(t);
                track.position.push(w[0].lerp(w[1], k as f32 / 20.0));
                track.touching.push(false);
                t += 0.05;
            }
        }
        times.push(t);
        let segs = vec![
            seg(1, Scenario::Zigzag, 0.0, [0.0, 0.0]),
            seg(1, Scenario::Stop, times[stop - 1], [7.3, 0.0]),
            seg(1, Scenario::JumpOver, times[jump - 1], [7.5, 0.0]),
            seg(1, Scenario::Stop, times[stop1 - 1], [10.7, 0.0]),
            seg(1, Scenario::GoThere, times[back - 1], [10.8, 0.0]),
            seg(1, Scenario::Stop, times[stop2 - 1], [0.5, 0.3]),
        ];
        let laps = judge(&layout, &segs, &track);
        assert_eq!(laps.len(), 1);
        for s in &laps[0].segments {
            assert!(s.success, "{s:?}");
        }
        assert!(laps[0].success);
        // The same lap with a foot on a tire fails its zigzag, and the lap with it.
        let mut trodden = track.clone();
        trodden.touching[30] = true;
        let laps = judge(&layout, &segs, &trodden);
        assert!(!laps[0].segments[0].success && !laps[0].success);
        // A lap cut short is not done.
        let laps = judge(&layout, &segs[..3], &track);
        assert!(!laps[0].success);
    }
}
