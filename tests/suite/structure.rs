//! The modules' floors (DESIGN "Floors"): a module may use only modules on its own floor or below, the
//! `use crate::` graph between top-level modules has no cycle, and nothing imports `cli`.
//!
//! The floors, lowest first:
//!
//! | floor | modules | what they are |
//! |---|---|---|
//! | 0 | config, geom, rng | typed configs, frames, seeded randomness |
//! | 1 | scenario, robot, nn | the seven scenarios and their success criteria, the robot model, networks |
//! | 2 | sim | the rapier world and the resolved set-up |
//! | 3 | locomotion | planner, trackers, the closed loop, PPO |
//! | 4 | log, scene, mocap, interaction | logs, scene reconstruction and scaling, NatNet, gesture and text |
//! | 5 | nav, human, live | the navigation module, the synthetic person, the real-time session loop |
//! | 6 | eval, deploy | the evaluation protocols and reports; the runtime next to the robot |
//! | 7 | cli | the command line (imported by nothing but `main.rs`) |

use super::util::repo;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

const FLOORS: &[&[&str]] = &[
    &["config", "geom", "rng", "cluster"],
    &["scenario", "robot", "nn"],
    &["sim"],
    &["locomotion"],
    &["log", "scene", "mocap", "interaction"],
    &["nav", "human", "live"],
    &["eval", "deploy"],
    &["cli"],
];

fn floor_of(module: &str) -> Option<usize> {
    FLOORS.iter().position(|f| f.contains(&module))
}

/// Every `crate::NAME` a file's code (not its comments) names.
fn crate_refs(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(at) = rest.find("crate::") {
            rest = &rest[at + "crate::".len()..];
            if let Some(inner) = rest.strip_prefix('{') {
                // `use crate::{a, b::c}`: every name at the top of the braces (on this line).
                let inside = inner.split('}').next().unwrap_or("");
                for part in inside.split(',') {
                    let name: String = part.trim().chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                    if !name.is_empty() {
                        out.insert(name);
                    }
                }
            } else {
                let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                if !name.is_empty() {
                    out.insert(name);
                }
            }
        }
    }
    out
}

fn walk(dir: &Path, files: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            walk(&p, files);
        } else if p.extension().is_some_and(|x| x == "rs") {
            files.push(p);
        }
    }
}

/// module -> (module it uses -> the files that do).
fn edges() -> BTreeMap<String, BTreeMap<String, BTreeSet<String>>> {
    let src = repo().join("src");
    let mut files = Vec::new();
    walk(&src, &mut files);
    let mut out: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        let top = rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_string();
        if top == "main" || top == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        for r in crate_refs(&text) {
            if r != top {
                out.entry(top.clone()).or_default().entry(r).or_default().insert(rel.display().to_string());
            }
        }
    }
    out
}

#[test]
fn every_module_has_a_floor_and_uses_only_its_floor_or_below() {
    let edges = edges();
    let mut bad = Vec::new();
    for (from, tos) in &edges {
        let Some(f) = floor_of(from) else {
            bad.push(format!("module `{from}` has no floor: add it to FLOORS (and DESIGN)"));
            continue;
        };
        for (to, files) in tos {
            match floor_of(to) {
                None => bad.push(format!("`{from}` uses `{to}`, which has no floor")),
                Some(t) if t > f => bad.push(format!("`{from}` (floor {f}) uses `{to}` (floor {t}) in {files:?}")),
                _ => {}
            }
        }
    }
    assert!(bad.is_empty(), "floor violations:\n{}", bad.join("\n"));
}

#[test]
fn nothing_imports_cli() {
    let users: Vec<String> =
        edges().iter().filter_map(|(from, tos)| tos.get("cli").map(|files| format!("`{from}` in {files:?}"))).collect();
    assert!(users.is_empty(), "cli is imported by {}", users.join(", "));
}

#[test]
fn the_modules_form_no_cycle() {
    let edges = edges();
    // Depth-first search for a back edge, reporting the cycle.
    fn visit(
        m: &str,
        edges: &BTreeMap<String, BTreeMap<String, BTreeSet<String>>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = stack.iter().position(|s| s == m) {
            let mut cycle = stack[at..].to_vec();
            cycle.push(m.to_string());
            return Some(cycle);
        }
        if done.contains(m) {
            return None;
        }
        stack.push(m.to_string());
        for to in edges.get(m).map(|t| t.keys().cloned().collect::<Vec<_>>()).unwrap_or_default() {
            if let Some(c) = visit(&to, edges, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for m in edges.keys() {
        if let Some(cycle) = visit(m, &edges, &mut Vec::new(), &mut done) {
            panic!("import cycle: {}", cycle.join(" -> "));
        }
    }
}

#[test]
fn the_reader_sees_every_form_of_use() {
    let refs = crate_refs("use crate::{geom::Vec3, sim};\nlet x = crate::nav::f(); // crate::cli::run\n");
    assert_eq!(refs.into_iter().collect::<Vec<_>>(), ["geom", "nav", "sim"]);
}
