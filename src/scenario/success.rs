//! The paper's success criteria (V-C), on a robot's base trajectory against a reference (the recorded
//! rod-led trajectory, or the path the rod handler meant):
//!
//! - go-there, come-here, follow-me: the final position within 1 m of the reference's final position;
//! - come-around: the robot passes the box through the lateral corridor the reference took (beside the
//!   box, on the same side), never over it;
//! - jump-over: within 0.2 m of the three points at -0.5, 0 and +0.5 m along the box's forward direction;
//! - zigzag: within 0.2 m of every midpoint between consecutive tires (taken in the order the reference
//!   visits them), the base never over a tire and no foot on one;
//! - stop (ours: the paper scores six scenarios and has no criterion for stop, which closes the others'
//!   episodes; it is left out of the paper's average, `crate::eval::nav`): the final position within
//!   0.5 m of the stop point (the reference's last point, where the rod was lowered).

use super::Scenario;
use crate::config::ObstacleConfig;
use crate::geom::Vec3;
use std::borrow::Cow;

/// A criterion's verdict and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub success: bool,
    pub detail: String,
    /// On a failure, each way the run failed; empty on a success.
    pub kinds: Vec<FailureKind>,
}

/// Declares [`FailureKind`] from one table: each variant with its key and meaning, and `ALL` in table order.
macro_rules! failure_kinds {
    ($($kind:ident => $key:literal, $meaning:literal;)+) => {
        /// One way a run fails its scenario's criterion. Written out (JSON, tables) by its [`key`](Self::key).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum FailureKind {
            $($kind,)+
        }

        impl FailureKind {
            /// Every kind, in the order the tables list them.
            pub const ALL: &[FailureKind] = &[$(FailureKind::$kind,)+];

            /// The short key: in `failure_kinds` and `kinds` of `lure eval nav --json`, and in the report.
            pub fn key(self) -> &'static str {
                match self {
                    $(FailureKind::$kind => $key,)+
                }
            }

            /// What the kind means (the report's legend).
            pub fn meaning(self) -> &'static str {
                match self {
                    $(FailureKind::$kind => $meaning,)+
                }
            }
        }
    };
}

failure_kinds! {
    EndBeyond1m => "end_beyond_1m", "go-there, come-here, follow-me: the final position over 1 m from the reference's";
    MovedPastStop => "moved_past_stop", "stop: the robot ended over 0.5 m past the stop point";
    WrongSide => "wrong_side", "come-around: passed the box on the side the reference did not take";
    OverTheBox => "over_the_box", "come-around: crossed the box's mid-plane within its width";
    NeverPassedBox => "never_passed_box", "come-around: never crossed the box's mid-plane";
    MissedPointBefore => "missed_point_before", "jump-over: over 0.2 m from the point 0.5 m before the box's centre";
    MissedPointOn => "missed_point_on", "jump-over: over 0.2 m from the box's centre";
    MissedPointAfter => "missed_point_after", "jump-over: over 0.2 m from the point 0.5 m past the box's centre";
    MissedMidpoint => "missed_midpoint", "zigzag: over 0.2 m from a midpoint between consecutive tires";
    BaseOverTire => "base_over_tire", "zigzag: the base passed over a tire";
    SteppedOnTire => "stepped_on_tire", "zigzag: a foot touched a tire";
    EmptyTrajectory => "empty_trajectory", "the run has no trajectory";
    SceneMismatch => "scene_mismatch",
        "the scene lacks what its scenario is judged by (a box, two tires, a crossing reference)";
}

impl std::fmt::Display for FailureKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key())
    }
}

impl serde::Serialize for FailureKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.key())
    }
}

impl<'de> serde::Deserialize<'de> for FailureKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let key = String::deserialize(d)?;
        FailureKind::ALL
            .iter()
            .copied()
            .find(|k| k.key() == key)
            .ok_or_else(|| serde::de::Error::custom(format!("`{key}` is not a failure kind")))
    }
}

/// `v` on the ground plane.
fn xy(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, 0.0)
}

/// The smallest ground-plane distance from the trajectory (its points and the segments between them) to `p`.
fn closest(traj: &[Vec3], p: Vec3) -> f32 {
    let p = xy(p);
    let mut best = traj.first().map_or(f32::INFINITY, |q| xy(*q).distance(p));
    for w in traj.windows(2) {
        let (a, b) = (xy(w[0]), xy(w[1]));
        let d = b - a;
        let t = if d.length_squared() > 1e-12 { ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
        best = best.min((a + d * t).distance(p));
    }
    best
}

/// The box a scenario is about: the first non-distractor box.
fn the_box(obstacles: &[(ObstacleConfig, bool)]) -> Option<([f32; 2], [f32; 3], f32)> {
    obstacles.iter().find_map(|(o, distractor)| match o {
        ObstacleConfig::Box { position_m, size_m, yaw_rad } if !distractor => Some((*position_m, *size_m, *yaw_rad)),
        _ => None,
    })
}

/// A point in the box's frame (x along its depth, y along its width).
fn in_box(p: Vec3, center: [f32; 2], yaw: f32) -> (f32, f32) {
    let (dx, dy) = (p.x - center[0], p.y - center[1]);
    let (s, c) = yaw.sin_cos();
    (c * dx + s * dy, -s * dx + c * dy)
}

/// Where (box-frame lateral offset) a trajectory crosses the box's mid-plane, and in which direction.
fn crossing(traj: &[Vec3], center: [f32; 2], yaw: f32) -> Option<(f32, f32)> {
    traj.windows(2).find_map(|w| {
        let (a, b) = (in_box(w[0], center, yaw), in_box(w[1], center, yaw));
        if (a.0 < 0.0) != (b.0 < 0.0) {
            let t = a.0 / (a.0 - b.0);
            Some((a.1 + t * (b.1 - a.1), (b.0 - a.0).signum()))
        } else {
            None
        }
    })
}

/// What a scenario's run is judged against: the reference trajectory, or for stop the point where the robot was
/// meant to halt, the rod's last goal (the handler lowers the rod where the robot is when the person says stop).
pub fn success_reference<'a>(scenario: Scenario, trajectory: &'a [Vec3], last_goal: Option<Vec3>) -> Cow<'a, [Vec3]> {
    match (scenario, last_goal) {
        (Scenario::Stop, Some(g)) => Cow::Owned(vec![g]),
        _ => Cow::Borrowed(trajectory),
    }
}

/// Judges `traj` in `scenario` against `reference`. `obstacles` carry their distractor flag;
/// `stepped_on_obstacle`: a foot of the robot touched one during the run.
pub fn success(
    scenario: Scenario,
    obstacles: &[(ObstacleConfig, bool)],
    reference: &[Vec3],
    traj: &[Vec3],
    stepped_on_obstacle: bool,
) -> Outcome {
    // The verdict: `kinds` holds a failure's kinds, each with whether it applies (ignored on a success).
    use FailureKind::*;
    let out = |success: bool, detail: String, kinds: &[(FailureKind, bool)]| Outcome {
        success,
        detail,
        kinds: if success { Vec::new() } else { kinds.iter().filter(|(_, on)| *on).map(|(k, _)| *k).collect() },
    };
    let fail = |detail: &str, kind: FailureKind| out(false, detail.into(), &[(kind, true)]);
    let (Some(last), Some(ref_last)) = (traj.last(), reference.last()) else {
        return fail("empty trajectory", EmptyTrajectory);
    };
    match scenario {
        Scenario::GoThere | Scenario::ComeHere | Scenario::FollowMe => {
            let d = xy(*last).distance(xy(*ref_last));
            out(d <= 1.0, format!("final position {d:.2} m from the reference (<= 1 m)"), &[(EndBeyond1m, true)])
        }
        Scenario::Stop => {
            let d = xy(*last).distance(xy(*ref_last));
            out(d <= 0.5, format!("moved {d:.2} m past the stop point (<= 0.5 m)"), &[(MovedPastStop, true)])
        }
        Scenario::ComeAround => {
            let Some((c, size, yaw)) = the_box(obstacles) else { return fail("no box in the scene", SceneMismatch) };
            let Some((ref_y, _)) = crossing(reference, c, yaw) else {
                return fail("the reference never passes the box", SceneMismatch);
            };
            let Some((y, _)) = crossing(traj, c, yaw) else { return fail("never passed the box", NeverPassedBox) };
            let half = 0.5 * size[1];
            let (same_side, beside) = (y.signum() == ref_y.signum(), y.abs() >= half);
            let side = |v: f32| if v > 0.0 { "left (+y)" } else { "right (-y)" };
            out(
                same_side && beside,
                format!("passed at {y:+.2} m ({}), reference {} of a {:.2} m wide box", side(y), side(ref_y), size[1]),
                &[(OverTheBox, !beside), (WrongSide, beside && !same_side)],
            )
        }
        Scenario::JumpOver => {
            let Some((c, _, yaw)) = the_box(obstacles) else { return fail("no box in the scene", SceneMismatch) };
            // Forward: the direction the reference crosses the box in.
            let dir = crossing(reference, c, yaw).map_or(1.0, |(_, d)| d);
            let (s, co) = yaw.sin_cos();
            let dists: Vec<f32> = [-0.5f32, 0.0, 0.5]
                .iter()
                .map(|k| {
                    let along = k * dir;
                    closest(traj, Vec3::new(c[0] + co * along, c[1] + s * along, 0.0))
                })
                .collect();
            let ok = dists.iter().all(|d| *d <= 0.2);
            out(
                ok,
                format!("distances to the points at -0.5, 0, +0.5 m: {dists:.2?} (<= 0.2 m)"),
                &[
                    (MissedPointBefore, dists[0] > 0.2),
                    (MissedPointOn, dists[1] > 0.2),
                    (MissedPointAfter, dists[2] > 0.2),
                ],
            )
        }
        Scenario::Zigzag => {
            let tires: Vec<(f32, f32, f32)> = obstacles
                .iter()
                .filter_map(|(o, distractor)| match o {
                    ObstacleConfig::Tire { position_m, outer_radius_m, .. } if !distractor => {
                        Some((position_m[0], position_m[1], *outer_radius_m))
                    }
                    _ => None,
                })
                .collect();
            if tires.len() < 2 {
                return fail("fewer than two tires in the scene", SceneMismatch);
            }
            // Consecutive tires: ordered along the row (its longest extent).
            let mut order = tires.clone();
            let span = |f: fn(&(f32, f32, f32)) -> f32| {
                let v = tires.iter().map(f);
                v.clone().fold(f32::MIN, f32::max) - v.fold(f32::MAX, f32::min)
            };
            let (ex, ey) = (span(|t| t.0), span(|t| t.1));
            if ex >= ey {
                order.sort_by(|a, b| a.0.total_cmp(&b.0))
            } else {
                order.sort_by(|a, b| a.1.total_cmp(&b.1))
            }
            let dists: Vec<f32> = order
                .windows(2)
                .map(|w| closest(traj, Vec3::new(0.5 * (w[0].0 + w[1].0), 0.5 * (w[0].1 + w[1].1), 0.0)))
                .collect();
            let over_tire = traj.iter().any(|p| tires.iter().any(|t| (p.x - t.0).hypot(p.y - t.1) < t.2));
            let missed = dists.iter().any(|d| *d > 0.2);
            let ok = !missed && !over_tire && !stepped_on_obstacle;
            out(
                ok,
                format!(
                    "distances to the midpoints {dists:.2?} (<= 0.2 m){}{}",
                    if over_tire { ", base over a tire" } else { "" },
                    if stepped_on_obstacle { ", stepped on a tire" } else { "" }
                ),
                &[(MissedMidpoint, missed), (BaseOverTire, over_tire), (SteppedOnTire, stepped_on_obstacle)],
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(a: [f32; 2], b: [f32; 2], n: usize) -> Vec<Vec3> {
        (0..=n)
            .map(|k| {
                let t = k as f32 / n as f32;
                Vec3::new(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), 0.3)
            })
            .collect()
    }

    fn boxed() -> Vec<(ObstacleConfig, bool)> {
        vec![(ObstacleConfig::Box { position_m: [2.0, 0.0], size_m: [0.3, 1.0, 0.2], yaw_rad: 0.0 }, false)]
    }

    #[test]
    fn every_failure_kind_is_listed_once_with_a_distinct_key() {
        // `ALL` in declaration order covers every variant (the discriminants run 0..=last).
        for (i, k) in FailureKind::ALL.iter().enumerate() {
            assert_eq!(*k as usize, i, "{k}");
        }
        assert_eq!(FailureKind::ALL.len(), FailureKind::SceneMismatch as usize + 1);
        let keys: std::collections::BTreeSet<&str> = FailureKind::ALL.iter().map(|k| k.key()).collect();
        assert_eq!(keys.len(), FailureKind::ALL.len());
        assert!(FailureKind::ALL.iter().all(|k| !k.meaning().is_empty()));
        assert_eq!(serde_json::to_string(&FailureKind::EndBeyond1m).unwrap(), "\"end_beyond_1m\"");
        assert_eq!(success(Scenario::Stop, &[], &[Vec3::ZERO], &[], false).kinds, [FailureKind::EmptyTrajectory]);
    }

    #[test]
    fn final_position_within_one_metre() {
        let reference = line([0.0, 0.0], [3.0, 0.0], 10);
        assert!(success(Scenario::GoThere, &[], &reference, &line([0.0, 0.0], [3.5, 0.5], 10), false).success);
        let short = success(Scenario::GoThere, &[], &reference, &line([0.0, 0.0], [1.5, 0.0], 10), false);
        assert!(!short.success);
        assert_eq!(short.kinds, [FailureKind::EndBeyond1m]);
        assert!(success(Scenario::GoThere, &[], &reference, &reference, false).kinds.is_empty());
    }

    #[test]
    fn stop_halts_within_half_a_metre() {
        let stop_point = vec![Vec3::new(2.0, 0.0, 0.3)];
        assert!(success(Scenario::Stop, &[], &stop_point, &line([0.0, 0.0], [2.4, 0.0], 10), false).success);
        assert_eq!(
            success(Scenario::Stop, &[], &stop_point, &line([0.0, 0.0], [2.8, 0.0], 10), false).kinds,
            [FailureKind::MovedPastStop]
        );
    }

    #[test]
    fn come_around_needs_the_reference_side() {
        let left = [line([0.0, 0.0], [2.0, 0.9], 10), line([2.0, 0.9], [4.0, 0.0], 10)].concat();
        let right = [line([0.0, 0.0], [2.0, -0.9], 10), line([2.0, -0.9], [4.0, 0.0], 10)].concat();
        let over = line([0.0, 0.0], [4.0, 0.0], 20);
        assert!(success(Scenario::ComeAround, &boxed(), &left, &left, false).success);
        assert_eq!(success(Scenario::ComeAround, &boxed(), &left, &right, false).kinds, [FailureKind::WrongSide]);
        assert_eq!(success(Scenario::ComeAround, &boxed(), &left, &over, false).kinds, [FailureKind::OverTheBox]);
        let short = line([0.0, 0.0], [1.5, 0.0], 10);
        assert_eq!(success(Scenario::ComeAround, &boxed(), &left, &short, false).kinds, [FailureKind::NeverPassedBox]);
        assert_eq!(success(Scenario::ComeAround, &[], &left, &left, false).kinds, [FailureKind::SceneMismatch]);
    }

    #[test]
    fn jump_over_passes_three_points() {
        let over = line([0.0, 0.1], [4.0, 0.1], 40);
        let around = [line([0.0, 0.0], [2.0, 0.9], 10), line([2.0, 0.9], [4.0, 0.0], 10)].concat();
        assert!(success(Scenario::JumpOver, &boxed(), &over, &over, false).success);
        // Around the box (0.7-0.9 m beside it): far from all three.
        let kinds = [FailureKind::MissedPointBefore, FailureKind::MissedPointOn, FailureKind::MissedPointAfter];
        assert_eq!(success(Scenario::JumpOver, &boxed(), &over, &around, false).kinds, kinds);
        // Stopping in front of the box misses the far points.
        let short = success(Scenario::JumpOver, &boxed(), &over, &line([0.0, 0.0], [1.7, 0.0], 10), false);
        assert_eq!(short.kinds, [FailureKind::MissedPointOn, FailureKind::MissedPointAfter]);
    }

    #[test]
    fn zigzag_through_midpoints_not_over_tires() {
        let tire = |x: f32| {
            (ObstacleConfig::Tire { position_m: [x, 0.0], outer_radius_m: 0.3, width_m: 0.12, height_m: 0.2 }, false)
        };
        let tires = vec![tire(2.0), tire(3.4), tire(4.8)];
        let weave: Vec<Vec3> = [
            line([0.0, 0.0], [2.0, -0.6], 10),
            line([2.0, -0.6], [2.7, 0.0], 10),
            line([2.7, 0.0], [3.4, 0.6], 10),
            line([3.4, 0.6], [4.1, 0.0], 10),
            line([4.1, 0.0], [4.8, -0.6], 10),
        ]
        .concat();
        assert!(success(Scenario::Zigzag, &tires, &weave, &weave, false).success);
        // Straight along the row: through the midpoints, but over the tires.
        assert_eq!(
            success(Scenario::Zigzag, &tires, &weave, &line([0.0, 0.0], [5.0, 0.0], 50), false).kinds,
            [FailureKind::BaseOverTire]
        );
        // Through the midpoints, but a foot on a tire.
        assert_eq!(success(Scenario::Zigzag, &tires, &weave, &weave, true).kinds, [FailureKind::SteppedOnTire]);
        // Beside the row: misses the midpoints.
        let beside = success(Scenario::Zigzag, &tires, &weave, &line([0.0, 0.8], [5.0, 0.8], 50), true);
        assert_eq!(beside.kinds, [FailureKind::MissedMidpoint, FailureKind::SteppedOnTire]);
        assert_eq!(success(Scenario::Zigzag, &tires[..1], &weave, &weave, false).kinds, [FailureKind::SceneMismatch]);
    }
}
