//! `lure transcribe FILE.wav`: a recording through the speech path (Silero VAD, Whisper), one line per
//! utterance, to check a recording or a model; `--mic [DEVICE]` the same live from a microphone, and
//! `--devices` lists the input devices.

use crate::config::{self, Overrides, SpeechConfig, VerbalLimits};
use crate::interaction::speech::{Recogniser, mic, transcribe_file};
use crate::interaction::verbal::{self, VerbalEvent, VerbalSpec};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The recording (WAV: PCM or float, any rate and channels; resampled to 16 kHz mono).
    #[arg(required_unless_present_any = ["mic", "devices"], conflicts_with_all = ["mic", "devices"])]
    pub wav: Option<PathBuf>,
    /// Listen to a microphone instead (an input device's id or part of its name; none: the default input),
    /// printing each utterance as it is heard (needs a build with `--features mic`).
    #[arg(long, value_name = "DEVICE", num_args = 0..=1, default_missing_value = "")]
    pub mic: Option<String>,
    /// How long to listen with --mic, s [default: until interrupted].
    #[arg(long, requires = "mic")]
    pub seconds: Option<f64>,
    /// List the input devices --mic and --verbal mic:DEVICE take.
    #[arg(long)]
    pub devices: bool,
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
    if a.devices {
        for d in mic::devices()? {
            outln!("{}{}  {}", d.id, if d.default { " (default)" } else { "" }, d.description);
        }
        return Ok(ExitCode::SUCCESS);
    }
    if let Some(device) = &a.mic {
        return listen((!device.is_empty()).then(|| device.clone()), a.seconds, a.json, &cfg);
    }
    let Some(wav) = &a.wav else { anyhow::bail!("no recording given") };
    let mut r = Recogniser::load(&cfg)?;
    let started = std::time::Instant::now();
    let heard = transcribe_file(&mut r, wav)?;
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
        wav.display(),
        r.counts.segments,
        heard.len(),
        r.counts.rejected,
        r.describe()
    );
    Ok(ExitCode::SUCCESS)
}

/// A microphone through the speech path, each utterance printed as it is heard.
fn listen(device: Option<String>, seconds: Option<f64>, json: bool, cfg: &SpeechConfig) -> anyhow::Result<ExitCode> {
    let input = verbal::start(&VerbalSpec::Mic(device), &VerbalLimits::default(), cfg)?;
    let t0 = Instant::now();
    let end = seconds.map(|s| t0 + Duration::from_secs_f64(s.max(0.0)));
    let (mut heard, mut rejected) = (0, 0);
    while end.is_none_or(|e| Instant::now() < e) {
        let wait = end.map_or(Duration::from_millis(200), |e| e.saturating_duration_since(Instant::now()));
        match input.rx.recv_timeout(wait.min(Duration::from_millis(200))) {
            Ok(VerbalEvent::Heard { text, start, end, confidence, .. }) => {
                heard += 1;
                let (a, b) = (start.duration_since(t0).as_secs_f64(), end.duration_since(t0).as_secs_f64());
                if json {
                    outln!("{}", serde_json::json!({"text": text, "start_s": a, "end_s": b, "confidence": confidence}));
                } else {
                    outln!("{a:7.2} - {b:7.2} s  {confidence:.2}  {text}");
                }
            }
            Ok(VerbalEvent::NotSpeech) => rejected += 1,
            Ok(VerbalEvent::Ended) | Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            Ok(_) | Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
        }
    }
    eprintln!("microphone: {heard} heard, {rejected} rejected as not speech in {:.1} s", t0.elapsed().as_secs_f64());
    Ok(ExitCode::SUCCESS)
}
