//! `lure bench speech`: recordings the project makes itself (espeak-ng speaking every command's
//! paraphrases in several voices and speeds, sox's pink noise mixed in at a signal-to-noise ratio), run
//! through the recogniser as a session would be (one stream per condition, the commands 0.6-2 s apart),
//! and scored: segments found against spoken, word error rate, the share of commands understood as the
//! command said, end-of-speech to text latency, the real-time factor, and phantom commands in minutes of
//! silence and of noise alone.

use super::{Recogniser, audio};
use crate::config::GroundingConfig;
use crate::interaction::encoder::TextEncoder;
use crate::interaction::grounding::Grounding;
use crate::interaction::paraphrase::Paraphrases;
use anyhow::Context;
use std::path::Path;
use std::process::Command;

/// The voices and speeds the recordings cycle through (espeak-ng's names, words per minute).
pub const VOICES: [&str; 4] = ["en-us", "en-gb", "en-us+f3", "en-gb-x-rp+m3"];
pub const SPEEDS: [u32; 3] = [130, 160, 190];

/// One spoken command.
#[derive(Debug, Clone)]
pub struct Spoken {
    pub text: String,
    pub command: String,
    pub samples: Vec<f32>,
}

fn tool(name: &str) -> anyhow::Result<()> {
    let ok = Command::new(name).arg("--version").output().is_ok_and(|o| o.status.success());
    anyhow::ensure!(
        ok,
        "`{name}` not found: lure bench speech records with espeak-ng and sox (apt-get install espeak-ng sox)"
    );
    Ok(())
}

/// espeak-ng saying `text`, at 16 kHz.
fn say(text: &str, voice: &str, wpm: u32, dir: &Path) -> anyhow::Result<Vec<f32>> {
    let wav = dir.join("say.wav");
    let o = Command::new("espeak-ng")
        .args(["-v", voice, "-s", &wpm.to_string(), "-w"])
        .arg(&wav)
        .arg(text)
        .output()
        .context("running espeak-ng")?;
    anyhow::ensure!(o.status.success(), "espeak-ng -v {voice}: {}", String::from_utf8_lossy(&o.stderr));
    audio::read_wav_16k(&wav)
}

/// The recordings: every paraphrase of every command (at most `per_command` each), voice and speed cycled.
pub fn record(p: &Paraphrases, per_command: usize, dir: &Path) -> anyhow::Result<Vec<Spoken>> {
    tool("espeak-ng")?;
    let mut out = Vec::new();
    let mut k = 0;
    for c in p.commands() {
        for text in p.of(c).into_iter().take(per_command) {
            let (voice, wpm) = (VOICES[k % VOICES.len()], SPEEDS[(k / VOICES.len()) % SPEEDS.len()]);
            k += 1;
            out.push(Spoken { text: text.to_string(), command: c.clone(), samples: say(text, voice, wpm, dir)? });
        }
    }
    Ok(out)
}

/// `seconds` of sox's pink noise at 16 kHz, unit RMS.
pub fn pink_noise(seconds: f32, dir: &Path) -> anyhow::Result<Vec<f32>> {
    tool("sox")?;
    let wav = dir.join("noise.wav");
    let o = Command::new("sox")
        .args(["-R", "-n", "-r", "16000", "-c", "1", "-b", "16"])
        .arg(&wav)
        .args(["synth", &seconds.to_string(), "pinknoise", "vol", "0.5"])
        .output()
        .context("running sox")?;
    anyhow::ensure!(o.status.success(), "sox: {}", String::from_utf8_lossy(&o.stderr));
    let x = audio::read_wav_16k(&wav)?;
    let rms = (x.iter().map(|v| v * v).sum::<f32>() / x.len().max(1) as f32).sqrt().max(1e-9);
    Ok(x.into_iter().map(|v| v / rms).collect())
}

/// A session stream: the recordings with gaps between (0.6 to 2 s, cycled), and where each was said.
pub fn stream(spoken: &[Spoken]) -> (Vec<f32>, Vec<(usize, usize)>) {
    const GAPS: [f32; 4] = [1.5, 0.6, 2.0, 1.0];
    let mut x = vec![0.0; 16000];
    let mut at = Vec::new();
    for (k, s) in spoken.iter().enumerate() {
        // The spoken part without espeak's leading and trailing silence.
        let active: Vec<usize> = s.samples.iter().enumerate().filter(|(_, v)| v.abs() > 0.01).map(|(i, _)| i).collect();
        let (a, b) = (active.first().copied().unwrap_or(0), active.last().map_or(0, |e| e + 1));
        at.push((x.len() + a, x.len() + b));
        x.extend_from_slice(&s.samples);
        x.extend(std::iter::repeat_n(0.0, (GAPS[k % GAPS.len()] * 16000.0) as usize));
    }
    x.extend(std::iter::repeat_n(0.0, 16000));
    (x, at)
}

/// The gain on unit-RMS noise that puts it `snr_db` below the speech's power (over the spoken parts).
pub fn noise_gain(x: &[f32], at: &[(usize, usize)], snr_db: f32) -> f32 {
    let (mut p, mut n) = (0.0f64, 0usize);
    for (a, b) in at {
        p += x[*a..*b].iter().map(|v| f64::from(v * v)).sum::<f64>();
        n += b - a;
    }
    (p / n.max(1) as f64).sqrt() as f32 * 10f32.powf(-snr_db / 20.0)
}

/// Noise added at `snr_db` below the speech's power.
pub fn mix(x: &[f32], at: &[(usize, usize)], noise: &[f32], snr_db: f32) -> Vec<f32> {
    let gain = noise_gain(x, at, snr_db);
    x.iter().enumerate().map(|(i, v)| v + gain * noise[i % noise.len()]).collect()
}

/// Words, lower-cased, without punctuation.
pub fn words(s: &str) -> Vec<String> {
    s.split_whitespace()
        .map(|w| w.chars().filter(|c| c.is_alphanumeric() || *c == '\'').collect::<String>().to_lowercase())
        .filter(|w| !w.is_empty())
        .collect()
}

/// Word-level edit distance.
pub fn edit_distance(a: &[String], b: &[String]) -> usize {
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, x) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, y) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(x != y)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// One condition's scores.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ConditionReport {
    pub condition: String,
    pub spoken: usize,
    pub segments: u64,
    /// Spoken commands with an utterance heard over them.
    pub heard: usize,
    /// Utterances heard where nothing was said.
    pub phantom: usize,
    pub word_error_rate: f32,
    /// Spoken commands whose transcript is nearest a paraphrase of the command said.
    pub right_command: f32,
    pub latency_p50_ms: f64,
    pub latency_p99_ms: f64,
    pub real_time_factor: f64,
    /// The commands not understood as said: what was said, heard, and understood.
    pub misses: Vec<[String; 3]>,
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Runs one stream through a fresh recogniser state and scores it.
pub fn score(
    r: &mut Recogniser,
    enc: &dyn TextEncoder,
    g: &Grounding,
    name: &str,
    x: &[f32],
    at: &[(usize, usize)],
    spoken: &[Spoken],
) -> anyhow::Result<ConditionReport> {
    r.reset();
    let seg0 = r.counts.segments;
    let mut heard = Vec::new();
    let mut compute = 0.0;
    let mut latencies = Vec::new();
    for (k, chunk) in x.chunks(super::vad::CHUNK).enumerate() {
        let t = std::time::Instant::now();
        let got = r.push(chunk)?;
        compute += t.elapsed().as_secs_f64();
        // The segment closed with this chunk: its text comes `transcribe_s` later.
        let closed_s = ((k + 1) * super::vad::CHUNK) as f64 / 16000.0;
        for u in got {
            heard.push((u.clone(), closed_s + u.transcribe_s));
        }
    }
    for u in r.finish()? {
        let closed_s = x.len() as f64 / 16000.0;
        heard.push((u.clone(), closed_s + u.transcribe_s));
    }
    let (mut errors, mut ref_words, mut right, mut found) = (0usize, 0usize, 0usize, 0usize);
    let mut misses = Vec::new();
    let mut used = vec![false; heard.len()];
    for ((a, b), s) in at.iter().zip(spoken) {
        let (a_s, b_s) = (*a as f64 / 16000.0, *b as f64 / 16000.0);
        // The utterances overlapping what was said (a close pair may be heard as one).
        let mine: Vec<usize> =
            (0..heard.len()).filter(|&i| heard[i].0.start_s < b_s && heard[i].0.end_s > a_s).collect();
        let text: String = mine.iter().map(|&i| heard[i].0.text.as_str()).collect::<Vec<_>>().join(" ");
        let reference = words(&s.text);
        errors += edit_distance(&words(&text), &reference);
        ref_words += reference.len();
        if let Some(&i) = mine.first() {
            found += 1;
            latencies.push((heard[i].1 - b_s) * 1e3);
            // The nearest command by deploy's rules, whatever the floor of meaning.
            let rules = GroundingConfig { floor: f32::NEG_INFINITY, ..GroundingConfig::default() };
            let u = g.understand(enc, &text, &rules)?;
            if u.nearest == s.command {
                right += 1;
            } else {
                misses.push([s.text.clone(), text.clone(), u.nearest]);
            }
        } else {
            misses.push([s.text.clone(), String::new(), String::new()]);
        }
        for i in mine {
            used[i] = true;
        }
    }
    Ok(ConditionReport {
        condition: name.to_string(),
        spoken: spoken.len(),
        segments: r.counts.segments - seg0,
        heard: found,
        phantom: used.iter().filter(|u| !**u).count(),
        word_error_rate: errors as f32 / ref_words.max(1) as f32,
        right_command: right as f32 / spoken.len().max(1) as f32,
        latency_p50_ms: quantile(&mut latencies.clone(), 0.5),
        latency_p99_ms: quantile(&mut latencies, 0.99),
        real_time_factor: compute / (x.len() as f64 / 16000.0),
        misses,
    })
}
