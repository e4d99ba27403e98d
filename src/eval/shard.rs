//! Evaluations split across processes or machines (`lure eval nav --shard I/N`) and merged back
//! (`lure report merge`): each shard runs every N-th job (an episode at a terrain scale, its robots in one
//! world, seeded by the episode and the scale, not by the shard) and writes a [`Partial`]; the merge checks
//! that the parts come from the same evaluation and cover every job once, then sums the jobs in their order,
//! so that the merged report is the one an unsharded run writes (all but `wall_s`, the time it took).

use super::nav::{JobResult, NavReport, ReportMeta, Shard, aggregate};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One split's share.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartialSplit {
    pub meta: ReportMeta,
    /// The evaluation's jobs in all, and a digest of their identities (episode names and scales), so
    /// that parts of different evaluations do not merge.
    pub jobs: usize,
    pub jobs_digest: String,
    pub results: Vec<JobResult>,
    pub wall_s: f64,
}

/// What `lure eval nav --shard I/N --partial FILE` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Partial {
    pub shard: Shard,
    /// The evaluation's seed (`nav.seed`).
    pub seed: u64,
    pub splits: Vec<PartialSplit>,
}

/// The file wrapper: `{"partial": ...}`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PartialFile {
    pub partial: Partial,
}

/// A digest of the jobs' identities (FNV-1a over episode names and scales), in hex.
pub fn jobs_digest(jobs: &[(String, f32)]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (name, scale) in jobs {
        for b in name.bytes().chain(scale.to_bits().to_le_bytes()).chain([0xff]) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// Reads a part; a file that is not one is an error naming it.
pub fn read(path: &Path) -> anyhow::Result<Partial> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
    parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// A part from text: the JSON itself, or the last line of it that is one (a job's log).
pub fn parse(text: &str) -> anyhow::Result<Partial> {
    if let Ok(f) = serde_json::from_str::<PartialFile>(text) {
        return Ok(f.partial);
    }
    text.lines()
        .rev()
        .find_map(|l| serde_json::from_str::<PartialFile>(l.trim()).ok())
        .map(|f| f.partial)
        .ok_or_else(|| anyhow::anyhow!("not a partial report of `lure eval nav --shard` (no {{\"partial\": ...}})"))
}

/// Merges the parts of one evaluation into its reports (one per split, in the parts' order).
pub fn merge(parts: &[(String, Partial)]) -> anyhow::Result<Vec<NavReport>> {
    let Some((first_name, first)) = parts.first() else { anyhow::bail!("no parts to merge") };
    let count = first.shard.count;
    anyhow::ensure!((1..=100_000).contains(&count), "{first_name}: a split into {count} shards (1 to 100000)");
    let mut seen = vec![false; count];
    for (name, p) in parts {
        anyhow::ensure!(
            p.shard.count == count,
            "{name}: shard {} of another split than {first_name}'s {}",
            p.shard,
            first.shard
        );
        anyhow::ensure!(
            p.shard.count > 0 && p.shard.index < p.shard.count,
            "{name}: shard {} is not one of {} (I/N with I < N)",
            p.shard,
            p.shard.count
        );
        anyhow::ensure!(p.seed == first.seed, "{name}: seed {} where {first_name} has {}", p.seed, first.seed);
        anyhow::ensure!(!seen[p.shard.index], "{name}: shard {} is given twice", p.shard);
        seen[p.shard.index] = true;
        anyhow::ensure!(
            p.splits.len() == first.splits.len(),
            "{name}: {} splits where {first_name} has {}",
            p.splits.len(),
            first.splits.len()
        );
        for (s, f) in p.splits.iter().zip(&first.splits) {
            anyhow::ensure!(
                s.meta == f.meta && s.jobs == f.jobs && s.jobs_digest == f.jobs_digest,
                "{name}: the {} split is not the evaluation {first_name}'s is (policy, data, robots, scales, \
                 wordings or modalities differ)",
                s.meta.split
            );
        }
    }
    let missing: Vec<String> = (0..count).filter(|i| !seen[*i]).map(|i| format!("{i}/{count}")).collect();
    anyhow::ensure!(missing.is_empty(), "shards missing: {}", missing.join(", "));
    let mut reports = Vec::new();
    for (k, f) in first.splits.iter().enumerate() {
        let mut results: Vec<JobResult> = parts.iter().flat_map(|(_, p)| p.splits[k].results.iter().cloned()).collect();
        results.sort_by_key(|r| r.job);
        let ok = results.len() == f.jobs && results.iter().enumerate().all(|(i, r)| r.job == i);
        anyhow::ensure!(ok, "the {} split's parts do not hold each of its {} jobs once", f.meta.split, f.jobs);
        let wall_s = parts.iter().map(|(_, p)| p.splits[k].wall_s).fold(0.0, f64::max);
        reports.push(NavReport::new(f.meta.clone(), aggregate(&results), wall_s));
    }
    Ok(reports)
}

/// The shard from the environment: Slurm's array (`SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN`, of
/// `SLURM_ARRAY_TASK_COUNT`) or a Kubernetes indexed Job (`JOB_COMPLETION_INDEX` of `LURE_SHARDS`, which its
/// manifest sets to the Job's `completions`).
pub fn from_env(get: impl Fn(&str) -> Option<String>) -> anyhow::Result<Shard> {
    let num = |k: &str| -> anyhow::Result<Option<usize>> {
        get(k).map(|v| v.trim().parse::<usize>().map_err(|_| anyhow::anyhow!("{k}={v}: not a count"))).transpose()
    };
    let shard = if let (Some(id), Some(n)) = (num("SLURM_ARRAY_TASK_ID")?, num("SLURM_ARRAY_TASK_COUNT")?) {
        let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        anyhow::ensure!(id >= min, "SLURM_ARRAY_TASK_ID={id} is under SLURM_ARRAY_TASK_MIN={min}");
        format!("{}/{n}", id - min)
    } else if let Some(i) = num("JOB_COMPLETION_INDEX")? {
        let n = num("LURE_SHARDS")?.ok_or_else(|| {
            anyhow::anyhow!("JOB_COMPLETION_INDEX is set but LURE_SHARDS (the Job's completions) is not")
        })?;
        format!("{i}/{n}")
    } else {
        anyhow::bail!(
            "--shard-from-env: neither SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT nor JOB_COMPLETION_INDEX and \
             LURE_SHARDS are set"
        );
    };
    shard.parse().map_err(|e: String| anyhow::anyhow!("--shard-from-env: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::nav::Run;
    use std::collections::HashMap;

    fn job(j: usize, ok: bool) -> JobResult {
        let run = Run { ok, detail: format!("job {j}"), kinds: Vec::new(), error_m: 0.1 * j as f32, error2_m2: 0.0 };
        JobResult {
            job: j,
            scenario: "zigzag".into(),
            episode: j / 2,
            episode_name: format!("e{}", j / 2),
            scale: 1.0,
            runs: vec![run],
        }
    }

    fn meta() -> ReportMeta {
        ReportMeta {
            policy: "p".into(),
            method: "lure".into(),
            split: "training".into(),
            episodes: 3,
            robots: 1,
            scales: vec![0.9, 1.0],
            verbal: Default::default(),
            modalities: Default::default(),
        }
    }

    fn part(i: usize, n: usize) -> Partial {
        let results = (0..6).filter(|j| j % n == i).map(|j| job(j, j != 3)).collect();
        Partial {
            shard: Shard { index: i, count: n },
            seed: 1,
            splits: vec![PartialSplit { meta: meta(), jobs: 6, jobs_digest: "d".into(), results, wall_s: i as f64 }],
        }
    }

    #[test]
    fn parts_merge_into_the_whole_and_bad_sets_are_refused() {
        let whole = merge(&[("all".into(), part(0, 1))]).unwrap();
        let parts: Vec<(String, Partial)> = [2, 0, 1].iter().map(|i| (format!("p{i}"), part(*i, 3))).collect();
        let merged = merge(&parts).unwrap();
        let strip = |r: &[NavReport]| {
            let mut v = serde_json::to_value(r).unwrap();
            v[0]["wall_s"] = 0.into();
            v
        };
        assert_eq!(strip(&merged), strip(&whole));
        assert_eq!(merged[0].scenarios["zigzag"].failures.len(), 1);
        let e = merge(&parts[..2]).unwrap_err().to_string();
        assert!(e.contains("shards missing: 1/3"), "{e}");
        let e = merge(&[parts[0].clone(), parts[0].clone()]).unwrap_err().to_string();
        assert!(e.contains("given twice"), "{e}");
        // A part's shard comes from a file: one out of range is refused, not a panic.
        let mut odd = parts[0].clone();
        odd.1.shard = Shard { index: 7, count: 3 };
        assert!(merge(&[odd]).unwrap_err().to_string().contains("is not one of 3"));
        let mut other = parts[1].clone();
        other.1.splits[0].meta.robots = 20;
        let e = merge(&[parts[0].clone(), other, parts[2].clone()]).unwrap_err().to_string();
        assert!(e.contains("p0") && e.contains("not the evaluation"), "{e}");
        // A part read back from its JSON, or from a log whose last JSON line it is.
        let text = serde_json::to_string(&PartialFile { partial: part(1, 3) }).unwrap();
        assert_eq!(parse(&text).unwrap(), part(1, 3));
        assert_eq!(parse(&format!("starting\n{text}\ndone in 3 s\n")).unwrap(), part(1, 3));
        assert!(parse("nothing here").is_err());
    }

    #[test]
    fn shards_parse_and_come_from_slurm_or_kubernetes() {
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { index: 1, count: 4 }));
        for bad in ["4/4", "1", "a/b", "0/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let env = |pairs: &[(&str, &str)]| {
            let m: HashMap<String, String> = pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
            move |k: &str| m.get(k).cloned()
        };
        let slurm =
            env(&[("SLURM_ARRAY_TASK_ID", "5"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_MIN", "3")]);
        assert_eq!(from_env(slurm).unwrap(), Shard { index: 2, count: 4 });
        assert_eq!(
            from_env(env(&[("JOB_COMPLETION_INDEX", "0"), ("LURE_SHARDS", "2")])).unwrap(),
            Shard { index: 0, count: 2 }
        );
        assert!(from_env(env(&[("JOB_COMPLETION_INDEX", "0")])).unwrap_err().to_string().contains("LURE_SHARDS"));
        assert!(from_env(env(&[])).is_err());
    }
}
