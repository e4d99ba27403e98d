//! One evaluation run drawn from above (`lure eval nav --plots DIR`): the obstacles (distractors dashed),
//! the trajectory the run is judged against, the robot's path from its start (a dot) to its end (a
//! cross), and the criterion's verdict as the title. Plain SVG, one file per run.

use crate::config::ObstacleConfig;
use crate::geom::Vec3;
use std::fmt::Write as _;

/// Pixels per metre.
pub(crate) const PX_PER_M: f32 = 60.0;
/// Space around the drawn extent, m.
const MARGIN_M: f32 = 0.6;
/// Room for the title, px.
const TITLE_PX: f32 = 44.0;

/// What a run's picture shows.
pub struct RunPicture<'a> {
    pub title: &'a str,
    pub verdict: &'a str,
    pub success: bool,
    pub obstacles: &'a [(ObstacleConfig, bool)],
    pub reference: &'a [Vec3],
    pub path: &'a [Vec3],
}

/// Ground-plane points an obstacle covers (its footprint's corners, or its circle's extreme points).
pub(crate) fn footprint(o: &ObstacleConfig) -> Vec<[f32; 2]> {
    match o {
        ObstacleConfig::Box { position_m: c, size_m: s, yaw_rad } => {
            let (sn, cs) = yaw_rad.sin_cos();
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .iter()
                .map(|(a, b)| {
                    let (x, y) = (0.5 * s[0] * a, 0.5 * s[1] * b);
                    [c[0] + cs * x - sn * y, c[1] + sn * x + cs * y]
                })
                .collect()
        }
        ObstacleConfig::Tire { position_m: c, outer_radius_m: r, .. }
        | ObstacleConfig::Cylinder { position_m: c, radius_m: r, .. } => {
            vec![[c[0] - r, c[1] - r], [c[0] + r, c[1] + r]]
        }
    }
}

/// The run as an SVG document.
pub fn svg(p: &RunPicture) -> String {
    let mut pts: Vec<[f32; 2]> = p.reference.iter().chain(p.path).map(|v| [v.x, v.y]).collect();
    for (o, _) in p.obstacles {
        pts.extend(footprint(o));
    }
    let finite = |v: &[f32; 2]| v[0].is_finite() && v[1].is_finite();
    let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
    for v in pts.iter().filter(|v| finite(v)) {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    if lo[0] > hi[0] {
        (lo, hi) = ([0.0; 2], [1.0; 2]);
    }
    let (x0, y1) = (lo[0] - MARGIN_M, hi[1] + MARGIN_M);
    let w = (hi[0] - lo[0] + 2.0 * MARGIN_M) * PX_PER_M;
    let h = (hi[1] - lo[1] + 2.0 * MARGIN_M) * PX_PER_M + TITLE_PX;
    // World (x right, y up) to picture (y down, below the title).
    let px = |x: f32, y: f32| ((x - x0) * PX_PER_M, (y1 - y) * PX_PER_M + TITLE_PX);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/>"#
    );
    let color = if p.success { "#2e7d32" } else { "#c62828" };
    let _ = write!(
        s,
        r#"<text x="6" y="16" font-weight="bold">{}</text><text x="6" y="34" fill="{color}">{}: {}</text>"#,
        escape(p.title),
        if p.success { "success" } else { "failure" },
        escape(p.verdict)
    );
    s.push_str(&obstacles_svg(p.obstacles, &px));
    let line = |pts: &[Vec3], stroke: &str, width: f32| {
        let d: String = pts
            .iter()
            .filter(|v| v.x.is_finite() && v.y.is_finite())
            .map(|v| {
                let (a, b) = px(v.x, v.y);
                format!("{a:.1},{b:.1} ")
            })
            .collect();
        format!(r#"<polyline points="{d}" fill="none" stroke="{stroke}" stroke-width="{width}"/>"#)
    };
    s.push_str(&line(p.reference, "#1e88e5", 2.0));
    s.push_str(&line(p.path, color, 2.0));
    if let (Some(a), Some(b)) = (p.path.first(), p.path.last()) {
        let (ax, ay) = px(a.x, a.y);
        let (bx, by) = px(b.x, b.y);
        let _ = write!(
            s,
            r#"<circle cx="{ax:.1}" cy="{ay:.1}" r="4" fill="black"/><path d="M{} {} L{} {} M{} {} L{} {}" stroke="black" stroke-width="2"/>"#,
            bx - 5.0,
            by - 5.0,
            bx + 5.0,
            by + 5.0,
            bx - 5.0,
            by + 5.0,
            bx + 5.0,
            by - 5.0
        );
    }
    let _ = write!(
        s,
        r##"<text x="6" y="{:.0}" fill="#1e88e5">recorded</text><text x="76" y="{:.0}" fill="{color}">robot</text>"##,
        h - 6.0,
        h - 6.0
    );
    s.push_str("</svg>\n");
    s
}

/// The obstacles drawn from above (distractors dashed), `px` mapping the ground to the picture.
pub(crate) fn obstacles_svg(obstacles: &[(ObstacleConfig, bool)], px: &dyn Fn(f32, f32) -> (f32, f32)) -> String {
    let mut s = String::new();
    for (o, distractor) in obstacles {
        let dash = if *distractor { r#" stroke-dasharray="4 3""# } else { "" };
        match o {
            ObstacleConfig::Box { .. } => {
                let corners: String = footprint(o)
                    .iter()
                    .map(|c| {
                        let (a, b) = px(c[0], c[1]);
                        format!("{a:.1},{b:.1} ")
                    })
                    .collect();
                let _ = write!(s, r##"<polygon points="{corners}" fill="#bdbdbd" stroke="#424242"{dash}/>"##);
            }
            ObstacleConfig::Tire { position_m: c, outer_radius_m: r, width_m, .. } => {
                let (a, b) = px(c[0], c[1]);
                let inner = (r - width_m).max(0.0) * PX_PER_M;
                let _ = write!(
                    s,
                    r##"<circle cx="{a:.1}" cy="{b:.1}" r="{:.1}" fill="#616161" stroke="#212121"{dash}/><circle cx="{a:.1}" cy="{b:.1}" r="{inner:.1}" fill="white"/>"##,
                    r * PX_PER_M
                );
            }
            ObstacleConfig::Cylinder { position_m: c, radius_m: r, .. } => {
                let (a, b) = px(c[0], c[1]);
                let _ = write!(
                    s,
                    r##"<circle cx="{a:.1}" cy="{b:.1}" r="{:.1}" fill="#bdbdbd" stroke="#424242"{dash}/>"##,
                    r * PX_PER_M
                );
            }
        }
    }
    s
}

/// Text safe inside an SVG element.
pub(crate) fn escape(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// A file name from an episode's name (`dir/s1-zigzag-000.mcap#0` -> `s1-zigzag-000-0`).
pub fn file_stem(episode: &str) -> String {
    let base = episode.rsplit(['/', '\\']).next().unwrap_or(episode);
    let base = base.replace(".mcap#", "-");
    base.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_is_drawn_inside_its_picture() {
        let obstacles = vec![
            (ObstacleConfig::Box { position_m: [2.0, 0.0], size_m: [0.3, 1.0, 0.2], yaw_rad: 0.3 }, false),
            (ObstacleConfig::Tire { position_m: [4.0, 1.0], outer_radius_m: 0.3, width_m: 0.12, height_m: 0.2 }, true),
        ];
        let reference: Vec<Vec3> = (0..50).map(|k| Vec3::new(k as f32 * 0.1, 0.5, 0.0)).collect();
        let path: Vec<Vec3> = (0..40).map(|k| Vec3::new(k as f32 * 0.1, -0.5, 0.0)).collect();
        let s = svg(&RunPicture {
            title: "s1-zigzag-000 x0.8 <robot 0>",
            verdict: "distances to the midpoints [0.61, 0.07]",
            success: false,
            obstacles: &obstacles,
            reference: &reference,
            path: &path,
        });
        assert!(s.starts_with("<svg") && s.ends_with("</svg>\n"));
        assert!(s.contains("&lt;robot 0&gt;") && s.contains("failure: distances"));
        assert_eq!(s.matches("<polyline").count(), 2);
        assert_eq!(s.matches("<polygon").count(), 1);
        assert!(s.contains("stroke-dasharray"), "the distractor tire is dashed");
        // Every drawn coordinate lies inside the picture.
        let size = |k: &str| -> f32 {
            let i = s.find(&format!("{k}=\"")).unwrap() + k.len() + 2;
            s[i..].split('"').next().unwrap().parse().unwrap()
        };
        let (w, h) = (size("width"), size("height"));
        let points = s.split("points=\"").skip(1).flat_map(|p| p.split('"').next().unwrap().split_whitespace());
        for xy in points {
            let (x, y) = xy.split_once(',').unwrap();
            let (x, y): (f32, f32) = (x.parse().unwrap(), y.parse().unwrap());
            assert!((0.0..=w).contains(&x) && (0.0..=h).contains(&y), "{xy} outside {w} x {h}");
        }
    }

    #[test]
    fn file_stems_are_plain() {
        assert_eq!(file_stem("data/sessions/s1/s1-zigzag-000.mcap#0"), "s1-zigzag-000-0");
        assert_eq!(file_stem("a b/c:d.mcap#12"), "c_d-12");
    }
}
