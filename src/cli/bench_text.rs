//! `lure bench text`: text encoders side by side. For each `--encoder`: load time, embedding throughput,
//! and how well it tells the commands apart on `data/paraphrases.toml` (the share of paraphrases nearest
//! their own command's text, and nearest another paraphrase of their command); with `--wordings FILE`, also
//! how many of those wordings grounding understands as their command (`interaction::grounding`).

use crate::interaction::grounding::{Grounding, grounded_share};
use crate::interaction::paraphrase::Paraphrases;
use crate::interaction::text::{EncoderSpec, separation};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct TextArgs {
    /// Encoders to compare (repeatable): `minilm`, `e5:DIR`, `bert:DIR`.
    #[arg(long = "encoder", value_name = "SPEC", default_values_t = vec![EncoderSpec::MiniLm])]
    pub encoders: Vec<EncoderSpec>,
    /// Wordings to ground (paraphrases.toml's format, e.g. data/wordings-heldout.toml): the share understood as
    /// their own command by the deploy config's `[grounding]`, and the ones that are not.
    #[arg(long, value_name = "FILE")]
    pub wordings: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: TextArgs) -> anyhow::Result<ExitCode> {
    let p = Paraphrases::load(None)?;
    let wordings = a.wordings.as_deref().map(|f| Paraphrases::load(Some(f))).transpose()?;
    let rules = crate::config::load::<crate::config::DeployConfig>(None, &[])?.value.grounding;
    let mut rows = Vec::new();
    for spec in &a.encoders {
        let t0 = Instant::now();
        let enc = spec.load()?;
        let load_s = t0.elapsed().as_secs_f64();
        // Throughput over the separation's own embedding of every command and paraphrase.
        let t1 = Instant::now();
        let s = separation(enc.as_ref(), &p)?;
        let per_s = (s.texts + p.commands().len()) as f64 / t1.elapsed().as_secs_f64().max(1e-9);
        let grounded = match &wordings {
            Some(w) => {
                let g = Grounding::new(enc.as_ref(), &p)?;
                let r = grounded_share(&g, enc.as_ref(), w, &rules)?;
                json!({ "wordings": r.wordings, "rules": rules, "understood_right": r.right, "misses": r.misses })
            }
            None => serde_json::Value::Null,
        };
        rows.push(json!({
            "encoder": spec.to_string(),
            "identity": enc.identity(),
            "dim": enc.dim(),
            "load_s": load_s,
            "texts_per_s": per_s,
            "paraphrases": s.texts,
            "nearest_command": s.nearest_command,
            "nearest_paraphrase": s.nearest_paraphrase,
            "grounding": grounded,
        }));
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(ExitCode::SUCCESS);
    }
    outln!("| encoder | dim | load s | texts/s | nearest command | nearest paraphrase | wordings understood |");
    outln!("|---|---|---|---|---|---|---|");
    for r in &rows {
        outln!(
            "| {} | {} | {:.2} | {:.0} | {:.3} | {:.3} | {} |",
            r["identity"].as_str().unwrap_or_default(),
            r["dim"],
            r["load_s"].as_f64().unwrap_or_default(),
            r["texts_per_s"].as_f64().unwrap_or_default(),
            r["nearest_command"].as_f64().unwrap_or_default(),
            r["nearest_paraphrase"].as_f64().unwrap_or_default(),
            r["grounding"]["understood_right"].as_f64().map_or("-".to_string(), |x| format!("{x:.3}")),
        );
    }
    for r in rows.iter().filter(|r| !r["grounding"].is_null()) {
        let misses = r["grounding"]["misses"].as_array().map_or(&[][..], Vec::as_slice);
        outln!(
            "\n{}: {} of {} wordings not understood as their command:",
            r["identity"],
            misses.len(),
            r["grounding"]["wordings"]
        );
        for m in misses {
            outln!(
                "  \"{}\" ({}) -> {} ({:.2})",
                m["said"].as_str().unwrap_or_default(),
                m["meant"].as_str().unwrap_or_default(),
                m["understood"].as_str().unwrap_or("not understood"),
                m["similarity"].as_f64().unwrap_or_default()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
