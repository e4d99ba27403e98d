//! The paper's tables beside ours: Table I (adaptation to novel users, V-D) and Table II (the modality
//! ablation, V-E), as Markdown from `lure eval nav --json` reports, with the paper's figures as it prints them.

use serde_json::Value;
use std::fmt::Write as _;

/// The paper's six scenarios, in its tables' order.
pub const SCENARIOS: [&str; 6] = ["go-there", "come-here", "follow-me", "come-around", "jump-over", "zigzag"];

/// Table I: per scenario and novel subject (#1-#3), [success before, after, navigation error before, after (m)].
pub const TABLE_I: [[[f64; 4]; 3]; 6] = [
    [[0.66, 0.87, 0.71, 0.53], [0.86, 0.99, 0.57, 0.51], [0.68, 1.00, 0.72, 0.54]],
    [[0.90, 1.00, 0.39, 0.28], [1.00, 1.00, 0.38, 0.18], [1.00, 1.00, 0.26, 0.22]],
    [[0.88, 1.00, 0.68, 0.36], [0.81, 0.90, 0.50, 0.30], [1.00, 1.00, 0.39, 0.23]],
    [[0.37, 0.95, 1.13, 0.41], [0.95, 0.95, 0.65, 0.43], [0.10, 1.00, 2.20, 0.89]],
    [[0.87, 0.95, 1.08, 0.53], [0.73, 0.95, 0.70, 0.55], [0.48, 0.92, 1.11, 0.45]],
    [[0.76, 0.95, 0.99, 0.36], [0.50, 0.70, 1.45, 0.73], [0.60, 1.00, 1.04, 0.36]],
];

/// Table I's averages in the paper's text: success before and after per subject.
pub const TABLE_I_AVERAGES: [[f64; 2]; 3] = [[0.7400, 0.9533], [0.8083, 0.9150], [0.6433, 0.9867]];

/// Table II: per scenario, success [both, verbal only, gesture only] and navigation error (m), the same.
pub const TABLE_II: [([f64; 3], [f64; 3]); 6] = [
    ([0.85, 0.35, 0.15], [0.52, 1.15, 1.79]),
    ([0.91, 0.01, 0.15], [0.40, 1.74, 1.09]),
    ([0.98, 0.16, 0.28], [0.29, 1.98, 1.24]),
    ([0.90, 0.02, 0.22], [0.54, 2.26, 1.85]),
    ([0.83, 0.67, 0.23], [0.49, 1.03, 1.64]),
    ([0.96, 0.00, 0.16], [0.35, 1.93, 1.26]),
];

/// One scenario's (success, navigation error) in a report, if evaluated.
fn cell(report: &Value, scenario: &str) -> Option<(f64, f64)> {
    let s = &report["scenarios"][scenario];
    Some((s["success_rate"].as_f64()?, s["navigation_error_m"].as_f64()?))
}

fn average(report: &Value) -> Option<(f64, f64)> {
    Some((report["success_rate"].as_f64()?, report["navigation_error_m"].as_f64()?))
}

fn num(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.2}"))
}

/// The report of `split` in a `lure eval nav --json` output.
pub fn split<'a>(eval: &'a Value, split: &str) -> Option<&'a Value> {
    eval["reports"].as_array()?.iter().find(|r| r["split"] == split)
}

/// A novel subject's evaluations before and after adaptation.
pub struct Adaptation<'a> {
    pub subject: &'a str,
    pub before: &'a Value,
    pub after: &'a Value,
}

/// Table I, ours (per subject: success before -> after, error before -> after) beside the paper's, for one
/// split of the subjects' episodes.
pub fn table_one(rows: &[Adaptation], split_name: &str) -> String {
    let mut md = String::new();
    let subjects: Vec<String> = rows.iter().map(|r| format!("subject {}", r.subject)).collect();
    let _ = writeln!(
        md,
        "| scenario | {} |",
        subjects.iter().map(|s| format!("{s}: success | {s}: error m")).collect::<Vec<_>>().join(" | ")
    );
    let _ = writeln!(md, "|---|{}", "---|---|".repeat(rows.len()));
    fn pick<'a>(r: &Adaptation<'a>, split_name: &str) -> (Option<&'a Value>, Option<&'a Value>) {
        (split(r.before, split_name), split(r.after, split_name))
    }
    for (k, sc) in SCENARIOS.iter().enumerate() {
        let mut line = format!("| {sc} |");
        for (i, r) in rows.iter().enumerate() {
            let (b, a) = pick(r, split_name);
            let (b, a) = (b.and_then(|b| cell(b, sc)), a.and_then(|a| cell(a, sc)));
            let paper = TABLE_I[k].get(i);
            let p = |j: usize| paper.map_or(String::new(), |p| format!(" (paper {:.2} -> {:.2})", p[j], p[j + 1]));
            let _ = write!(
                line,
                " {} -> {}{} | {} -> {}{} |",
                num(b.map(|x| x.0)),
                num(a.map(|x| x.0)),
                p(0),
                num(b.map(|x| x.1)),
                num(a.map(|x| x.1)),
                p(2)
            );
        }
        let _ = writeln!(md, "{line}");
    }
    let mut line = "| **average** |".to_string();
    for (i, r) in rows.iter().enumerate() {
        let (b, a) = pick(r, split_name);
        let (b, a) = (b.and_then(average), a.and_then(average));
        let p = TABLE_I_AVERAGES.get(i).map_or(String::new(), |p| format!(" (paper {:.2} -> {:.2})", p[0], p[1]));
        let _ = write!(
            line,
            " **{} -> {}**{p} | {} -> {} |",
            num(b.map(|x| x.0)),
            num(a.map(|x| x.0)),
            num(b.map(|x| x.1)),
            num(a.map(|x| x.1))
        );
    }
    let _ = writeln!(md, "{line}");
    md
}

/// Table II, ours beside the paper's: per scenario, success and navigation error with both modalities,
/// speech alone and gesture alone, for one split.
pub fn table_two(both: &Value, verbal: &Value, gesture: &Value, split_name: &str) -> String {
    let mut md = String::from(
        "| scenario | success: both | verbal | gesture | error m: both | verbal | gesture | paper: success both / verbal / gesture | paper: error |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let reports = [both, verbal, gesture].map(|e| split(e, split_name));
    for (k, sc) in SCENARIOS.iter().enumerate() {
        let c: Vec<Option<(f64, f64)>> = reports.iter().map(|r| r.and_then(|r| cell(r, sc))).collect();
        let (ps, pe) = TABLE_II[k];
        let _ = writeln!(
            md,
            "| {sc} | {} | {} | {} | {} | {} | {} | {:.2} / {:.2} / {:.2} | {:.2} / {:.2} / {:.2} |",
            num(c[0].map(|x| x.0)),
            num(c[1].map(|x| x.0)),
            num(c[2].map(|x| x.0)),
            num(c[0].map(|x| x.1)),
            num(c[1].map(|x| x.1)),
            num(c[2].map(|x| x.1)),
            ps[0],
            ps[1],
            ps[2],
            pe[0],
            pe[1],
            pe[2]
        );
    }
    let a: Vec<Option<(f64, f64)>> = reports.iter().map(|r| r.and_then(average)).collect();
    let mean = |t: usize, j: usize| {
        TABLE_II.iter().map(|r| if t == 0 { r.0[j] } else { r.1[j] }).sum::<f64>() / TABLE_II.len() as f64
    };
    let _ = writeln!(
        md,
        "| **average** | {} | {} | {} | {} | {} | {} | {:.2} / {:.2} / {:.2} | {:.2} / {:.2} / {:.2} |",
        num(a[0].map(|x| x.0)),
        num(a[1].map(|x| x.0)),
        num(a[2].map(|x| x.0)),
        num(a[0].map(|x| x.1)),
        num(a[1].map(|x| x.1)),
        num(a[2].map(|x| x.1)),
        mean(0, 0),
        mean(0, 1),
        mean(0, 2),
        mean(1, 0),
        mean(1, 1),
        mean(1, 2)
    );
    md
}

/// Whether both modalities beat either alone on success in every scenario (the paper's finding), and the
/// scenarios where they do not.
pub fn both_beats_either(both: &Value, verbal: &Value, gesture: &Value, split_name: &str) -> Vec<String> {
    let r = [both, verbal, gesture].map(|e| split(e, split_name));
    SCENARIOS
        .iter()
        .filter(|sc| {
            let c: Vec<Option<f64>> = r.iter().map(|x| x.and_then(|x| cell(x, sc)).map(|v| v.0)).collect();
            !matches!((c[0], c[1], c[2]), (Some(b), Some(v), Some(g)) if b > v && b > g)
        })
        .map(|s| s.to_string())
        .collect()
}

/// A grouped bar chart (values in [0, 1]) as SVG: one group per label, one bar per series in each.
pub fn bars_svg(title: &str, series: &[&str], groups: &[(String, Vec<Option<f64>>)]) -> String {
    bars_svg_to(title, series, groups, 1.0)
}

/// [`bars_svg`] with values in [0, `max`].
pub fn bars_svg_to(title: &str, series: &[&str], groups: &[(String, Vec<Option<f64>>)], max: f64) -> String {
    let max = if max.is_finite() && max > 0.0 { max } else { 1.0 };
    const COLORS: [&str; 6] = ["#e53935", "#42a5f5", "#66bb6a", "#9e9e9e", "#8d6e63", "#ffb300"];
    let (bar, gap, h, top, left) = (14.0, 18.0, 200.0, 40.0, 40.0);
    let group_w = bar * series.len() as f64 + gap;
    let width = left + group_w * groups.len() as f64 + 20.0;
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{:.0}\" font-family=\"sans-serif\" font-size=\"11\">\n\
         <text x=\"{left}\" y=\"16\" font-size=\"13\">{title}</text>\n",
        top + h + 70.0
    );
    for k in 0..=4 {
        let y = top + h - h * k as f64 / 4.0;
        let _ = writeln!(
            svg,
            "<line x1=\"{left}\" x2=\"{:.0}\" y1=\"{y:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"4\" y=\"{:.1}\">{:.2}</text>",
            width - 10.0,
            y + 4.0,
            max * k as f64 / 4.0
        );
    }
    for (g, (label, values)) in groups.iter().enumerate() {
        let x0 = left + g as f64 * group_w;
        for (k, v) in values.iter().enumerate() {
            let Some(v) = v else { continue };
            let bh = h * (v / max).clamp(0.0, 1.0);
            let _ = writeln!(
                svg,
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{bar}\" height=\"{bh:.1}\" fill=\"{}\"><title>{label}, {}: {v:.3}</title></rect>",
                x0 + bar * k as f64,
                top + h - bh,
                COLORS[k % COLORS.len()],
                series[k]
            );
        }
        let _ = writeln!(svg, "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\">{label}</text>", x0, top + h + 14.0);
    }
    for (k, name) in series.iter().enumerate() {
        let (x, y) = (left + 150.0 * (k % 3) as f64, top + h + 34.0 + 14.0 * (k / 3) as f64);
        let _ = writeln!(
            svg,
            "<rect x=\"{x}\" y=\"{:.1}\" width=\"10\" height=\"10\" fill=\"{}\"/><text x=\"{:.1}\" y=\"{y:.1}\">{name}</text>",
            y - 9.0,
            COLORS[k % COLORS.len()],
            x + 14.0
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// Table I as bars: per new subject, success before and after, ours and the paper's.
pub fn table_one_svg(rows: &[Adaptation], split_name: &str) -> String {
    let groups: Vec<(String, Vec<Option<f64>>)> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let ours = |e: &Value| split(e, split_name).and_then(average).map(|x| x.0);
            let paper = TABLE_I_AVERAGES.get(i);
            (
                format!("subject {}", r.subject),
                vec![ours(r.before), ours(r.after), paper.map(|p| p[0]), paper.map(|p| p[1])],
            )
        })
        .collect();
    bars_svg(
        &format!("Table I: success on new users before and after adaptation ({split_name} sessions)"),
        &["ours, before", "ours, after", "paper, before", "paper, after"],
        &groups,
    )
}

/// Table II as bars: per scenario, success with both modalities, speech alone, gesture alone.
pub fn table_two_svg(both: &Value, verbal: &Value, gesture: &Value, split_name: &str) -> String {
    let reports = [both, verbal, gesture].map(|e| split(e, split_name));
    let groups: Vec<(String, Vec<Option<f64>>)> = SCENARIOS
        .iter()
        .enumerate()
        .map(|(k, sc)| {
            let mut v: Vec<Option<f64>> = reports.iter().map(|r| r.and_then(|r| cell(r, sc)).map(|x| x.0)).collect();
            v.extend(TABLE_II[k].0.iter().map(|p| Some(*p)));
            (sc.to_string(), v)
        })
        .collect();
    bars_svg(
        &format!("Table II: success by modality ({split_name} sessions)"),
        &["ours, both", "ours, verbal", "ours, gesture", "paper, both", "paper, verbal", "paper, gesture"],
        &groups,
    )
}

/// Fig. 6 as the paper's text states it (V-C): LURE's average success, and each method against another,
/// success and navigation error (positive: higher).
pub const FIG_6_TEXT: &str = "LURE 0.9715 average success; LURE 13.7 % above DAgger on success and 15.2 % under it on \
navigation error; DAgger 18.6 % above BC on success and 24.6 % under it on error; GAIL 29.3 % under BC on success";

/// Fig. 6, ours: per scenario and method, success and navigation error on one split, the paper's
/// statements below.
pub fn fig_six(methods: &[(&str, &Value)], split_name: &str) -> String {
    let mut md = String::from("| scenario |");
    for (m, _) in methods {
        let _ = write!(md, " {m}: success | error m |");
    }
    md.push_str("\n|---|");
    md.push_str(&"---|---|".repeat(methods.len()));
    md.push('\n');
    let reports: Vec<Option<&Value>> = methods.iter().map(|(_, e)| split(e, split_name)).collect();
    for sc in SCENARIOS {
        let _ = write!(md, "| {sc} |");
        for r in &reports {
            let c = r.and_then(|r| cell(r, sc));
            let _ = write!(md, " {} | {} |", num(c.map(|x| x.0)), num(c.map(|x| x.1)));
        }
        md.push('\n');
    }
    md.push_str("| **average** |");
    for r in &reports {
        let c = r.and_then(average);
        let _ = write!(md, " **{}** | **{}** |", num(c.map(|x| x.0)), num(c.map(|x| x.1)));
    }
    md.push('\n');
    md
}

/// Fig. 6 as bars: per scenario, each method's success.
pub fn fig_six_svg(methods: &[(&str, &Value)], split_name: &str) -> String {
    let reports: Vec<Option<&Value>> = methods.iter().map(|(_, e)| split(e, split_name)).collect();
    let mut groups: Vec<(String, Vec<Option<f64>>)> = SCENARIOS
        .iter()
        .map(|sc| (sc.to_string(), reports.iter().map(|r| r.and_then(|r| cell(r, sc)).map(|x| x.0)).collect()))
        .collect();
    groups.push(("average".into(), reports.iter().map(|r| r.and_then(average).map(|x| x.0)).collect()));
    let names: Vec<&str> = methods.iter().map(|(m, _)| *m).collect();
    bars_svg(&format!("Fig. 6: success by method ({split_name} sessions)"), &names, &groups)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(success: f64) -> Value {
        let scenarios: serde_json::Map<String, Value> = SCENARIOS
            .iter()
            .map(|s| (s.to_string(), serde_json::json!({"success_rate": success, "navigation_error_m": 1.0 - success})))
            .collect();
        serde_json::json!({"reports": [{"split": "training", "scenarios": scenarios, "success_rate": success,
            "navigation_error_m": 1.0 - success}]})
    }

    #[test]
    fn the_paper_s_averages_are_its_tables_means() {
        for (i, avg) in TABLE_I_AVERAGES.iter().enumerate() {
            let before = TABLE_I.iter().map(|r| r[i][0]).sum::<f64>() / 6.0;
            let after = TABLE_I.iter().map(|r| r[i][1]).sum::<f64>() / 6.0;
            assert!((before - avg[0]).abs() < 0.005 && (after - avg[1]).abs() < 0.005, "subject {i}: {before} {after}");
        }
        // V-E: gesture only averages 19.83 %; speech only's error 1.6817 m, both's 0.4317 m.
        let g = TABLE_II.iter().map(|r| r.0[2]).sum::<f64>() / 6.0;
        let (ev, eb) =
            (TABLE_II.iter().map(|r| r.1[1]).sum::<f64>() / 6.0, TABLE_II.iter().map(|r| r.1[0]).sum::<f64>() / 6.0);
        assert!((g - 0.1983).abs() < 1e-3 && (ev - 1.6817).abs() < 1e-3 && (eb - 0.4317).abs() < 1e-3);
    }

    #[test]
    fn tables_put_ours_beside_the_paper_s() {
        let (b, a) = (eval(0.5), eval(0.9));
        let t = table_one(&[Adaptation { subject: "2", before: &b, after: &a }], "training");
        assert!(
            t.contains("| go-there | 0.50 -> 0.90 (paper 0.66 -> 0.87) | 0.50 -> 0.10 (paper 0.71 -> 0.53) |"),
            "{t}"
        );
        assert!(t.contains("**0.50 -> 0.90** (paper 0.74 -> 0.95)"), "{t}");
        let t2 = table_two(&a, &b, &eval(0.2), "training");
        assert!(t2.contains("| zigzag | 0.90 | 0.50 | 0.20 |"), "{t2}");
        assert!(both_beats_either(&a, &b, &eval(0.2), "training").is_empty());
        assert_eq!(both_beats_either(&b, &a, &eval(0.2), "training").len(), 6);
        let svg = table_one_svg(&[Adaptation { subject: "2", before: &b, after: &a }], "training");
        assert!(
            svg.starts_with("<svg")
                && svg.contains("subject 2, ours, after: 0.900")
                && svg.contains("paper, before: 0.740"),
            "{svg}"
        );
        let svg = table_two_svg(&a, &b, &eval(0.2), "training");
        assert!(svg.contains("zigzag, ours, gesture: 0.200") && svg.contains("zigzag, paper, verbal: 0.000"), "{svg}");
        let (l, d) = (eval(0.95), eval(0.9));
        let f = fig_six(&[("lure", &l), ("dagger", &d)], "training");
        assert!(f.contains("| zigzag | 0.95 | 0.05 | 0.90 | 0.10 |") && f.contains("**0.95** | **0.05**"), "{f}");
        let svg = fig_six_svg(&[("lure", &l), ("dagger", &d)], "training");
        assert!(svg.contains("average, dagger: 0.900"), "{svg}");
        // Minutes on a 0-10 axis: 5 is half the 200 px plot.
        let svg = bars_svg_to("t", &["a"], &[("g".into(), vec![Some(5.0)])], 10.0);
        assert!(svg.contains("height=\"100.0\"") && svg.contains(">10.00</text>"), "{svg}");
    }
}
