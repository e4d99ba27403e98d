//! A course run drawn from above: the tires and the box, the start, and each lap's true path in its own
//! colour (solid for a lap done, dashed for one that was not), with every command's verdict listed.

use super::judge::Track;
use super::{CourseReport, Layout};
use crate::eval::run_plot::{PX_PER_M, escape, footprint, obstacles_svg};
use std::fmt::Write as _;

const COLOURS: [&str; 6] = ["#1e88e5", "#43a047", "#fb8c00", "#8e24aa", "#00897b", "#e53935"];
const MARGIN_M: f32 = 0.8;
const TITLE_PX: f32 = 40.0;
const LINE_PX: f32 = 16.0;

/// The run as an SVG document.
pub fn svg(layout: &Layout, report: &CourseReport, track: &Track) -> String {
    let obstacles: Vec<_> = layout.obstacles().into_iter().map(|o| (o, false)).collect();
    let mut pts: Vec<[f32; 2]> = obstacles.iter().flat_map(|(o, _)| footprint(o)).collect();
    pts.push([0.0, 0.0]);
    for l in &report.per_lap {
        pts.extend(track.position[track.window(l.from_s, l.to_s)].iter().map(|p| [p.x, p.y]));
    }
    let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
    for v in pts.iter().filter(|v| v[0].is_finite() && v[1].is_finite()) {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let (x0, y1) = (lo[0] - MARGIN_M, hi[1] + MARGIN_M);
    let w = ((hi[0] - lo[0] + 2.0 * MARGIN_M) * PX_PER_M).max(560.0);
    let plot_h = (hi[1] - lo[1] + 2.0 * MARGIN_M) * PX_PER_M;
    let legend_h = LINE_PX * (report.per_lap.len() as f32 + 1.0);
    let h = TITLE_PX + plot_h + legend_h;
    let px = |x: f32, y: f32| ((x - x0) * PX_PER_M, (y1 - y) * PX_PER_M + TITLE_PX);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/>"#
    );
    let _ = write!(
        s,
        r#"<text x="6" y="16" font-weight="bold">The course: {} of {} laps in a row ({} done)</text><text x="6" y="32">zigzag, stop, jump over, go there back to the start, stop; the robot's true path per lap</text>"#,
        report.laps_in_a_row, report.laps, report.laps_completed
    );
    s.push_str(&obstacles_svg(&obstacles, &px));
    let (sx, sy) = px(0.0, 0.0);
    let _ = write!(
        s,
        r#"<rect x="{:.1}" y="{:.1}" width="12" height="12" fill="none" stroke="black" stroke-width="2"/><text x="{:.1}" y="{:.1}">start</text>"#,
        sx - 6.0,
        sy - 6.0,
        sx + 9.0,
        sy + 18.0
    );
    for (i, l) in report.per_lap.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let d: String = track.position[track.window(l.from_s, l.to_s)]
            .iter()
            .map(|p| {
                let (a, b) = px(p.x, p.y);
                format!("{a:.1},{b:.1} ")
            })
            .collect();
        let dash = if l.success { "" } else { r#" stroke-dasharray="6 4""# };
        let _ = write!(s, r#"<polyline points="{d}" fill="none" stroke="{colour}" stroke-width="1.6"{dash}/>"#);
        let verdicts: Vec<String> =
            l.segments.iter().map(|g| format!("{} {}", g.scenario, if g.success { "ok" } else { "FAILED" })).collect();
        let _ = write!(
            s,
            r#"<text x="6" y="{:.0}" fill="{colour}">lap {}: {} ({})</text>"#,
            TITLE_PX + plot_h + LINE_PX * (i as f32 + 1.0),
            l.lap,
            if l.success { "done" } else { "not done" },
            escape(&verdicts.join(", "))
        );
    }
    s.push_str("</svg>\n");
    s
}
