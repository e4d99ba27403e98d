//! `lure bench speech`: the speech path on recordings the project makes (espeak-ng, sox), per noise
//! condition; see `interaction::speech::bench`.

use crate::config::{self, Overrides, SpeechConfig};
use crate::interaction::grounding::Grounding;
use crate::interaction::paraphrase::Paraphrases;
use crate::interaction::speech::{Recogniser, bench};
use crate::interaction::text::MiniLm;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct SpeechBenchArgs {
    /// Paraphrases recorded per command (each command has 20).
    #[arg(long, default_value_t = 20)]
    pub per_command: usize,
    /// Signal-to-noise ratios of the noisy conditions, dB (a clean condition is always run).
    #[arg(long, value_delimiter = ',', default_values_t = [20.0, 10.0, 5.0])]
    pub snr_db: Vec<f32>,
    /// Seconds of silence, and of noise alone (at the loudest condition's level), listened to for phantom
    /// commands.
    #[arg(long, default_value_t = 120.0)]
    pub quiet_s: f32,
    /// Speech config file [default: configs/speech.toml, else the embedded copy].
    #[arg(long = "speech-config", value_name = "FILE")]
    pub speech_config: Option<std::path::PathBuf>,
    /// Override a config value: `speech.asr.window_s=10`.
    #[arg(long = "set", value_name = "CONFIG.KEY=VALUE")]
    pub sets: Vec<String>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: SpeechBenchArgs) -> anyhow::Result<ExitCode> {
    let sets = Overrides::parse(&a.sets, &["speech"])?;
    let cfg = config::load::<SpeechConfig>(a.speech_config.as_deref(), &sets.of("speech"))?.value;
    let mut r = Recogniser::load(&cfg)?;
    let p = Paraphrases::load(None)?;
    let enc = MiniLm::new()?;
    let g = Grounding::new(&enc, &p)?;
    let dir = std::env::temp_dir().join(format!("lure-bench-speech-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let result = measure(&a, &cfg, &mut r, &p, &enc, &g, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn measure(
    a: &SpeechBenchArgs,
    cfg: &SpeechConfig,
    r: &mut Recogniser,
    p: &Paraphrases,
    enc: &MiniLm,
    g: &Grounding,
    dir: &std::path::Path,
) -> anyhow::Result<ExitCode> {
    eprintln!("recording {} paraphrases per command with espeak-ng ...", a.per_command);
    let spoken = bench::record(p, a.per_command, dir)?;
    let (x, at) = bench::stream(&spoken);
    let noise = bench::pink_noise(60.0, dir)?;
    let mut reports = vec![bench::score(r, enc, g, "clean", &x, &at, &spoken)?];
    for snr in &a.snr_db {
        let noisy = bench::mix(&x, &at, &noise, *snr);
        reports.push(bench::score(r, enc, g, &format!("{snr} dB"), &noisy, &at, &spoken)?);
    }
    // Minutes with nothing said: silence, then noise alone at the loudest condition's level.
    let n = (a.quiet_s * 16000.0) as usize;
    let quiet = vec![0.0f32; n];
    reports.push(bench::score(r, enc, g, "silence", &quiet, &[], &[])?);
    let loudest = a.snr_db.iter().copied().fold(f32::INFINITY, f32::min);
    let gain = bench::noise_gain(&x, &at, loudest);
    let noise_only: Vec<f32> = (0..n).map(|i| gain * noise[i % noise.len()]).collect();
    reports.push(bench::score(r, enc, g, &format!("noise alone ({loudest} dB level)"), &noise_only, &[], &[])?);
    if a.json {
        let v = serde_json::json!({
            "spoken": spoken.len(),
            "voices": bench::VOICES,
            "speeds_wpm": bench::SPEEDS,
            "window_s": cfg.asr.window_s,
            "min_silence_s": cfg.vad.min_silence_s,
            "models": r.describe(),
            "conditions": reports,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        outln!("{} commands spoken ({})", spoken.len(), r.describe());
        outln!(
            "{:<28} {:>7} {:>8} {:>6} {:>7} {:>6} {:>7} {:>9} {:>9} {:>6}",
            "condition",
            "spoken",
            "segments",
            "heard",
            "phantom",
            "WER",
            "right",
            "p50 ms",
            "p99 ms",
            "RTF"
        );
        for c in &reports {
            outln!(
                "{:<28} {:>7} {:>8} {:>6} {:>7} {:>6.3} {:>7.3} {:>9.0} {:>9.0} {:>6.3}",
                c.condition,
                c.spoken,
                c.segments,
                c.heard,
                c.phantom,
                c.word_error_rate,
                c.right_command,
                c.latency_p50_ms,
                c.latency_p99_ms,
                c.real_time_factor
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
