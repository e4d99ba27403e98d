//! `lure transcribe FILE.wav`: a recording through the speech path (Silero VAD, Whisper), one line per
//! utterance, to check a recording or a model.

use crate::config::{self, Overrides, SpeechConfig};
use crate::interaction::speech::{Recogniser, transcribe_file};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The recording (WAV: PCM or float, any rate and channels; resampled to 16 kHz mono).
    pub wav: PathBuf,
    /// Speech config file [default: configs/speech.toml, else the embedded copy].
    #[arg(long = "speech-config", value_name = "FILE")]
    pub speech_config: Option<PathBuf>,
    /// Override a config value: `speech.vad.threshold=0.6`, `speech.whisper_model="models/base.en"`.
    #[arg(long = "set", value_name = "CONFIG.KEY=VALUE")]
    pub sets: Vec<String>,
    /// Print JSON lines.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let sets = Overrides::parse(&a.sets, &["speech"])?;
    let cfg = config::load::<SpeechConfig>(a.speech_config.as_deref(), &sets.of("speech"))?.value;
    let mut r = Recogniser::load(&cfg)?;
    let started = std::time::Instant::now();
    let heard = transcribe_file(&mut r, &a.wav)?;
    let wall = started.elapsed().as_secs_f64();
    for u in &heard {
        if a.json {
            outln!(
                "{}",
                serde_json::json!({"text": u.text, "start_s": u.start_s, "end_s": u.end_s,
                    "confidence": u.confidence, "no_speech_prob": u.no_speech_prob, "transcribe_s": u.transcribe_s})
            );
        } else {
            outln!("{:7.2} - {:7.2} s  {:.2}  {}", u.start_s, u.end_s, u.confidence, u.text);
        }
    }
    eprintln!(
        "{}: {} segments, {} heard, {} rejected as not speech, in {wall:.2} s ({})",
        a.wav.display(),
        r.counts.segments,
        heard.len(),
        r.counts.rejected,
        r.describe()
    );
    Ok(ExitCode::SUCCESS)
}
