//! The navigation report (`lure eval nav --report DIR`): every `<method>.json` in DIR as markdown tables
//! (per scenario and average, training and held-out episodes) beside the paper's figures, and a bar
//! chart like the paper's Fig. 6 (`fig6.svg`: success rate and navigation error per scenario and method).

use crate::scenario::Scenario;
use anyhow::Context;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

const ORDER: [&str; 5] = ["bc", "gail", "dagger", "lure", "expert"];
const COLORS: [&str; 5] = ["#9e9e9e", "#8d6e63", "#42a5f5", "#e53935", "#66bb6a"];

/// The paper's figures (V-B, V-C): what it states in its text.
pub const PAPER: &str = "The paper (Fig. 6, text of V-C): LURE's average success 0.9715; data aggregation (DAgger) \
improves success by 18.6% over BC and progressive goal cueing by a further 13.7%; GAIL's success is 29.32% below \
BC's; DAgger's navigation error is 24.6% under BC's and LURE's 15.2% under DAgger's. Per-scenario bars are only in \
its figure.";

/// The rows of the two averages: the paper's (its six scenarios, all but stop) and every scenario's.
const AVERAGE: &str = "average (the paper's: all but stop)";
const WITH_STOP: &str = "average with stop";

/// (method, split) -> report JSON.
fn load(dir: &Path) -> anyhow::Result<BTreeMap<(usize, String), Value>> {
    let mut out = BTreeMap::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let p = entry?.path();
        if p.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
        let Ok(v) = serde_json::from_str::<Value>(&text) else { continue };
        for r in v["reports"].as_array().into_iter().flatten() {
            let method = r["method"].as_str().unwrap_or("?").to_string();
            let rank = ORDER.iter().position(|m| *m == method).unwrap_or(ORDER.len());
            let split = r["split"].as_str().unwrap_or("?").to_string();
            out.insert((rank, format!("{method}\u{0}{split}")), r.clone());
        }
    }
    Ok(out)
}

fn f(v: &Value) -> Option<f64> {
    v.as_f64()
}

/// Writes `report.md` and `fig6.svg` in `dir` from the results there.
pub fn write(dir: &Path) -> anyhow::Result<()> {
    let all = load(dir)?;
    let mut md = String::from("# Navigation: success rate and navigation error per scenario\n\n");
    let _ = writeln!(
        md,
        "`lure eval nav` (paper V-C): each episode from its recorded start, at every terrain scale, with cueing off. \
Navigation error: the distance to the recorded trajectory per frame averaged over the episode, in metres (the \
paper calls it MSE but reports metres); its mean square (m^2) in brackets. The average is the paper's, over its six \
scenarios (Fig. 6): stop, which closes the other scenarios' episodes, is scored on its own and averaged in only on \
the row below it.\n"
    );
    for split in ["training", "held-out"] {
        let rows: Vec<(&str, &Value)> = all
            .iter()
            .filter_map(|((_, key), v)| {
                let (m, s) = key.split_once('\u{0}')?;
                (s == split).then_some((m, v))
            })
            .collect();
        if rows.is_empty() {
            continue;
        }
        let _ = writeln!(md, "## {split} episodes\n");
        let mut head = String::from("| scenario |");
        let mut rule = String::from("|---|");
        for (m, _) in &rows {
            let _ = write!(head, " {m} success | {m} error m |");
            rule.push_str("---|---|");
        }
        let _ = writeln!(md, "{head}\n{rule}");
        // The paper's average is the report's own keys; the one with stop is under `with_stop`.
        let averages = [(AVERAGE, None), (WITH_STOP, Some("with_stop"))];
        for sc in Scenario::ALL.iter().map(|s| s.name()).chain(averages.iter().map(|(label, _)| *label)) {
            let mut line = format!("| {sc} |");
            let mut any = false;
            for (_, v) in &rows {
                let r = match averages.iter().find(|(label, _)| *label == sc) {
                    Some((_, None)) => v,
                    Some((_, Some(key))) => &v[*key],
                    None => &v["scenarios"][sc],
                };
                let (s, e, e2) = (f(&r["success_rate"]), f(&r["navigation_error_m"]), f(&r["navigation_mse_m2"]));
                match (s, e) {
                    (Some(s), Some(e)) => {
                        any = true;
                        let _ = write!(line, " {s:.3} | {e:.3} ({:.3}) |", e2.unwrap_or(0.0));
                    }
                    _ => line.push_str(" - | - |"),
                }
            }
            if any {
                let _ = writeln!(md, "{line}");
            }
        }
        md.push('\n');
        failure_table(&mut md, split, &rows);
    }
    let _ = writeln!(md, "{PAPER}\n\n![Fig. 6](fig6.svg)");
    let path = dir.join("report.md");
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))?;
    let path = dir.join("fig6.svg");
    std::fs::write(&path, svg(&all)).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Why runs failed, per scenario and method: the failed runs out of all and their `failure_kinds` (a run may
/// fail in several ways), then what each kind that occurs means. Nothing when no run failed.
fn failure_table(md: &mut String, split: &str, rows: &[(&str, &Value)]) {
    let mut lines = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for sc in Scenario::ALL.map(Scenario::name) {
        for (m, v) in rows {
            let r = &v["scenarios"][sc];
            let failed = r["failures"].as_array().map_or(0, Vec::len);
            let Some(kinds) = r["failure_kinds"].as_object().filter(|_| failed > 0) else { continue };
            let runs = r["runs"].as_u64().unwrap_or(0);
            let text: Vec<String> = kinds.iter().map(|(k, n)| format!("{k} {n}")).collect();
            seen.extend(kinds.keys().cloned());
            lines.push(format!("| {sc} | {m} | {failed} of {runs} | {} |", text.join(", ")));
        }
    }
    if lines.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "### Why runs failed ({split} episodes)\n\n| scenario | method | failed runs | kinds |\n|---|---|---|---|"
    );
    for l in lines {
        let _ = writeln!(md, "{l}");
    }
    md.push('\n');
    for k in crate::scenario::FailureKind::ALL.iter().filter(|k| seen.contains(k.key())) {
        let _ = writeln!(md, "- `{k}`: {}", k.meaning());
    }
    md.push('\n');
}

/// Two panels of grouped bars (training episodes): success rate and navigation error.
fn svg(all: &BTreeMap<(usize, String), Value>) -> String {
    let rows: Vec<(&str, &Value)> = all
        .iter()
        .filter_map(|((_, key), v)| {
            let (m, s) = key.split_once('\u{0}')?;
            (s == "training").then_some((m, v))
        })
        .collect();
    // The scenarios evaluated, then the paper's average (the report's own keys), as the last group.
    let mut scen: Vec<&str> = Scenario::ALL
        .map(Scenario::name)
        .into_iter()
        .filter(|s| rows.iter().any(|(_, v)| v["scenarios"][*s].is_object()))
        .collect();
    scen.push("average");
    let value = |v: &Value, sc: &str, key: &str| if sc == "average" { f(&v[key]) } else { f(&v["scenarios"][sc][key]) };
    let (w, h, top, left, panel_h) = (900.0, 560.0, 40.0, 60.0, 200.0);
    let group_w = (w - left - 20.0) / scen.len().max(1) as f64;
    let bar_w = group_w * 0.8 / rows.len().max(1) as f64;
    let max_err = rows
        .iter()
        .flat_map(|(_, v)| scen.iter().filter_map(|s| value(v, s, "navigation_error_m")))
        .fold(0.1f64, f64::max);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
    );
    for (p, (title, key, scale)) in
        [("Success rate", "success_rate", 1.0), ("Navigation error (m)", "navigation_error_m", max_err)]
            .iter()
            .enumerate()
    {
        let y0 = top + p as f64 * (panel_h + 60.0);
        let _ = write!(s, r#"<text x="{left}" y="{}" font-weight="bold">{title}</text>"#, y0 - 10.0);
        let base = y0 + panel_h;
        let _ = write!(s, r#"<line x1="{left}" y1="{base}" x2="{}" y2="{base}" stroke="black"/>"#, w - 20.0);
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{:.2}</text><text x="{}" y="{base}" text-anchor="end">0</text>"#,
            left - 5.0,
            y0 + 4.0,
            scale,
            left - 5.0
        );
        for (g, sc) in scen.iter().enumerate() {
            let gx = left + g as f64 * group_w + group_w * 0.1;
            for (m, (name, v)) in rows.iter().enumerate() {
                let val = value(v, sc, key).unwrap_or(0.0);
                let bh = (val / scale).clamp(0.0, 1.0) * panel_h;
                let color = COLORS[ORDER.iter().position(|o| o == name).unwrap_or(0).min(COLORS.len() - 1)];
                let _ = write!(
                    s,
                    r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{color}"><title>{name} {sc}: {val:.3}</title></rect>"#,
                    gx + m as f64 * bar_w,
                    base - bh,
                    bar_w * 0.95,
                    bh
                );
            }
            let _ = write!(
                s,
                r#"<text x="{:.1}" y="{}" text-anchor="middle">{sc}</text>"#,
                gx + group_w * 0.4,
                base + 15.0
            );
        }
    }
    for (m, (name, _)) in rows.iter().enumerate() {
        let color = COLORS[ORDER.iter().position(|o| o == name).unwrap_or(0).min(COLORS.len() - 1)];
        let x = left + m as f64 * 110.0;
        let _ = write!(
            s,
            r#"<rect x="{x}" y="{}" width="12" height="12" fill="{color}"/><text x="{}" y="{}">{name}</text>"#,
            h - 25.0,
            x + 16.0,
            h - 14.0
        );
    }
    s.push_str("</svg>\n");
    s
}
