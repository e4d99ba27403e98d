//! Whisper (paper IV-F: "transcribed using Whisper"), run by candle-transformers' Whisper model on weights
//! read from a CTranslate2 directory (`model.bin`, `config.json`, `tokenizer.json`): the fused attention
//! projections split back into query, key and value, the model's size read from its weights. Ours: the
//! log-mel front end (librosa's Slaney mel filters, as Whisper's are), the decoder with its key-value cache
//! (`decoder.rs`), the greedy decoding loop (a prompt, no timestamps, Whisper's suppressed tokens, a cut
//! where the output starts repeating itself), and Whisper's no-speech rule.

use super::ct2::Ct2Model;
use super::decoder::Decoder;
use crate::config::AsrConfig;
use anyhow::Context;
use candle_core::{D, Device, IndexOp, Tensor};
use candle_nn::VarBuilder;
use candle_transformers::models::whisper::{self as w, Config, model::Whisper as Model};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What a segment was heard as.
#[derive(Debug, Clone, PartialEq)]
pub struct Transcript {
    pub text: String,
    /// The mean log-probability of the decoded tokens (the end token included).
    pub avg_logprob: f32,
    /// The model's probability that the segment holds no speech.
    pub no_speech_prob: f32,
}

impl Transcript {
    /// A confidence in [0, 1]: the mean token probability.
    pub fn confidence(&self) -> f32 {
        self.avg_logprob.exp()
    }
}

/// Whisper's log-mel front end for `frames` 10 ms frames: a centred 400-point STFT (periodic Hann window,
/// reflected at the ends) as a table of cosines and sines, power spectra through the mel filters, log10,
/// floored 8 below the maximum, scaled as Whisper does ((x + 4) / 4).
pub struct LogMel {
    /// `n_fft x bins` windowed cosines and sines, and the filters as `bins x n_mels`.
    cos_t: Tensor,
    sin_t: Tensor,
    filters_t: Tensor,
}

impl LogMel {
    pub fn new(n_mels: usize) -> anyhow::Result<Self> {
        let (n, bins) = (w::N_FFT, w::N_FFT / 2 + 1);
        let hann: Vec<f64> =
            (0..n).map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos()).collect();
        let mut cos = vec![0.0f32; n * bins];
        let mut sin = vec![0.0f32; n * bins];
        for (i, h) in hann.iter().enumerate() {
            for k in 0..bins {
                let a = 2.0 * std::f64::consts::PI * (k * i % n) as f64 / n as f64;
                cos[i * bins + k] = (a.cos() * h) as f32;
                sin[i * bins + k] = (a.sin() * h) as f32;
            }
        }
        let dev = Device::Cpu;
        let filters = Tensor::from_vec(mel_filters(w::SAMPLE_RATE as f32, n, n_mels), (n_mels, bins), &dev)?;
        Ok(Self {
            cos_t: Tensor::from_vec(cos, (n, bins), &dev)?,
            sin_t: Tensor::from_vec(sin, (n, bins), &dev)?,
            filters_t: filters.t()?.contiguous()?,
        })
    }

    /// `n_mels x frames`, row-major, of `samples` zero-padded to `frames` hops: the frames as one matrix
    /// through the cosine and sine tables and the filter bank (two matrix products).
    pub fn compute(&self, samples: &[f32], frames: usize) -> anyhow::Result<Tensor> {
        let (n, hop) = (w::N_FFT, w::HOP_LENGTH);
        let len = frames * hop;
        let mut x: Vec<f32> = samples.iter().copied().take(len).collect();
        x.resize(len, 0.0);
        // Centred frames: `n / 2` samples reflected at each end.
        let half = n / 2;
        let mut padded = Vec::with_capacity(len + n);
        padded.extend((1..=half).rev().map(|k| x.get(k).copied().unwrap_or(0.0)));
        padded.extend_from_slice(&x);
        padded.extend((1..=half).map(|k| x.get(len.saturating_sub(1 + k)).copied().unwrap_or(0.0)));
        let mut m = Vec::with_capacity(frames * n);
        for t in 0..frames {
            m.extend_from_slice(&padded[t * hop..t * hop + n]);
        }
        let dev = Device::Cpu;
        let m = Tensor::from_vec(m, (frames, n), &dev)?;
        let re = m.matmul(&self.cos_t)?;
        let im = m.matmul(&self.sin_t)?;
        let power = (re.sqr()? + im.sqr()?)?;
        let mel = power.matmul(&self.filters_t)?.t()?.clamp(1e-10f32, f32::MAX)?.log()?;
        let mel = (mel / std::f64::consts::LN_10)?;
        let max = mel.max_all()?.to_scalar::<f32>()?;
        let mel = ((mel.clamp(max - 8.0, f32::MAX)? + 4.0)? / 4.0)?;
        Ok(mel.unsqueeze(0)?.contiguous()?)
    }
}

/// A loaded model.
pub struct Whisper {
    /// candle-transformers' model, for its audio encoder.
    model: Model,
    decoder: Decoder,
    config: Config,
    tokenizer: tokenizers::Tokenizer,
    mel: LogMel,
    sot: u32,
    start_of_prev: u32,
    eot: u32,
    no_timestamps: u32,
    no_speech: Option<u32>,
    suppress: Vec<u32>,
    suppress_begin: Vec<u32>,
    /// The tokens of the session's vocabulary (`set_vocabulary`).
    vocabulary: Vec<u32>,
    pub dir: PathBuf,
}

/// librosa's `filters.mel(sr, n_fft, n_mels)` (Slaney mel scale, Slaney area normalisation), row-major
/// `n_mels x (n_fft / 2 + 1)`: Whisper's filter bank.
pub fn mel_filters(sample_rate: f32, n_fft: usize, n_mels: usize) -> Vec<f32> {
    let hz_to_mel = |f: f64| {
        let (f_sp, min_log_hz) = (200.0 / 3.0, 1000.0);
        let logstep = 6.4f64.ln() / 27.0;
        if f >= min_log_hz { min_log_hz / f_sp + (f / min_log_hz).ln() / logstep } else { f / f_sp }
    };
    let mel_to_hz = |m: f64| {
        let (f_sp, min_log_hz) = (200.0 / 3.0, 1000.0);
        let (min_log_mel, logstep) = (min_log_hz / f_sp, 6.4f64.ln() / 27.0);
        if m >= min_log_mel { min_log_hz * (logstep * (m - min_log_mel)).exp() } else { f_sp * m }
    };
    let n_bins = n_fft / 2 + 1;
    let nyquist = f64::from(sample_rate) / 2.0;
    let fft_freqs: Vec<f64> = (0..n_bins).map(|k| nyquist * k as f64 / (n_bins - 1) as f64).collect();
    let (lo, hi) = (hz_to_mel(0.0), hz_to_mel(nyquist));
    let mel_f: Vec<f64> = (0..n_mels + 2).map(|i| mel_to_hz(lo + (hi - lo) * i as f64 / (n_mels + 1) as f64)).collect();
    let mut out = vec![0.0f32; n_mels * n_bins];
    for i in 0..n_mels {
        let (f0, f1, f2) = (mel_f[i], mel_f[i + 1], mel_f[i + 2]);
        let enorm = 2.0 / (f2 - f0);
        for (k, f) in fft_freqs.iter().enumerate() {
            let lower = (f - f0) / (f1 - f0);
            let upper = (f2 - f) / (f2 - f1);
            out[i * n_bins + k] = (lower.min(upper).max(0.0) * enorm) as f32;
        }
    }
    out
}

fn read_json(path: &Path) -> anyhow::Result<serde_json::Value> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

fn ids(v: &serde_json::Value, key: &str) -> Vec<u32> {
    v.get(key)
        .and_then(|x| x.as_array())
        .map_or_else(Vec::new, |a| a.iter().filter_map(|i| i.as_u64()).map(|i| i as u32).collect())
}

impl Whisper {
    /// Loads a CTranslate2 Whisper directory; a missing or damaged file is an error naming it.
    pub fn load(dir: &Path) -> anyhow::Result<Self> {
        let bin = dir.join("model.bin");
        let m = Ct2Model::read(&bin)?;
        anyhow::ensure!(m.spec == "WhisperSpec", "{}: a `{}` model, not Whisper", bin.display(), m.spec);
        let ctx = || format!("the Whisper model {}", bin.display());
        let emb = m.get("decoder/embeddings/weight").with_context(ctx)?;
        let (vocab, d) = emb.dims2()?;
        let layers = |side: &str| {
            (0..).take_while(|i| m.variables.contains_key(&format!("{side}/layer_{i}/ffn/linear_0/weight"))).count()
        };
        let conv1 = m.get("encoder/conv1/weight").with_context(ctx)?;
        let config = Config {
            num_mel_bins: conv1.dims3()?.1,
            max_source_positions: m.get("encoder/position_encodings/encodings").with_context(ctx)?.dims2()?.0,
            d_model: d,
            encoder_attention_heads: m.scalar("encoder/num_heads").with_context(ctx)? as usize,
            encoder_layers: layers("encoder"),
            vocab_size: vocab,
            max_target_positions: m.get("decoder/position_encodings/encodings").with_context(ctx)?.dims2()?.0,
            decoder_attention_heads: m.scalar("decoder/num_heads").with_context(ctx)? as usize,
            decoder_layers: layers("decoder"),
            suppress_tokens: Vec::new(),
        };
        let tensors = hf_names(&m, &config).with_context(ctx)?;
        let vb = VarBuilder::from_tensors(tensors, candle_core::DType::F32, &Device::Cpu);
        let model = Model::load(&vb, config.clone()).with_context(ctx)?;
        let decoder = Decoder::load(
            vb.pp("model.decoder"),
            config.vocab_size,
            config.d_model,
            config.max_target_positions,
            config.decoder_attention_heads,
            config.decoder_layers,
        )
        .with_context(ctx)?;
        let cfg_json = read_json(&dir.join("config.json"))?;
        let tok_path = dir.join("tokenizer.json");
        let tokenizer =
            tokenizers::Tokenizer::from_file(&tok_path).map_err(|e| anyhow::anyhow!("{}: {e}", tok_path.display()))?;
        let id =
            |t: &str| tokenizer.token_to_id(t).ok_or_else(|| anyhow::anyhow!("{}: no token {t}", tok_path.display()));
        Ok(Self {
            sot: id(w::SOT_TOKEN)?,
            start_of_prev: id("<|startofprev|>")?,
            eot: id(w::EOT_TOKEN)?,
            no_timestamps: id(w::NO_TIMESTAMPS_TOKEN)?,
            no_speech: w::NO_SPEECH_TOKENS.iter().find_map(|t| tokenizer.token_to_id(t)),
            suppress: ids(&cfg_json, "suppress_ids"),
            suppress_begin: ids(&cfg_json, "suppress_ids_begin"),
            vocabulary: Vec::new(),
            mel: LogMel::new(config.num_mel_bins)?,
            model,
            decoder,
            config,
            tokenizer,
            dir: dir.to_path_buf(),
        })
    }

    /// The phrases whose tokens `asr.vocabulary_bias` favours (as said mid-sentence and at its start).
    pub fn set_vocabulary(&mut self, phrases: &[&str]) -> anyhow::Result<()> {
        let mut v = std::collections::BTreeSet::new();
        for p in phrases {
            let mut cap = p.chars();
            let capital: String = cap.next().map(|c| c.to_uppercase().chain(cap).collect()).unwrap_or_default();
            for form in [format!(" {p}"), format!(" {capital}"), capital.clone()] {
                let e = self.tokenizer.encode(form, false).map_err(|e| anyhow::anyhow!("encoding {p:?}: {e}"))?;
                v.extend(e.get_ids().iter().copied().filter(|t| *t < self.eot));
            }
        }
        self.vocabulary = v.into_iter().collect();
        Ok(())
    }

    /// Transcribes 16 kHz mono samples (at most the window), greedily.
    pub fn transcribe(&mut self, samples: &[f32], cfg: &AsrConfig) -> anyhow::Result<Transcript> {
        // The encoder sees the segment and silence after it, at least `window_s` (an even number of frames,
        // at most its 30 s context).
        let need = samples.len() / w::HOP_LENGTH + 50;
        let frames = need.max((cfg.window_s * 100.0) as usize).min(2 * self.config.max_source_positions) & !1;
        let mel = self.mel.compute(samples, frames)?;
        let features = self.model.encoder.forward(&mel, true)?;
        // The prompt (what came before), then the start of the transcript, without timestamps.
        let mut tokens = Vec::new();
        if !cfg.prompt.is_empty() {
            let enc = self
                .tokenizer
                .encode(format!(" {}", cfg.prompt.trim()), false)
                .map_err(|e| anyhow::anyhow!("encoding the prompt: {e}"))?;
            tokens.push(self.start_of_prev);
            tokens.extend(enc.get_ids().iter().take(200));
        }
        tokens.extend([self.sot, self.no_timestamps]);
        let first = tokens.len();
        self.decoder.start(&features)?;
        let hidden = self.decoder.step(&Tensor::new(tokens.as_slice(), &Device::Cpu)?.unsqueeze(0)?)?;
        // The no-speech probability, at the start-of-transcript position (Whisper's).
        let no_speech_prob = match self.no_speech {
            Some(ns) => {
                let at = self.decoder.logits(&hidden.narrow(0, first - 2, 1)?)?.i(0)?;
                candle_nn::ops::softmax(&at, D::Minus1)?.i(ns as usize)?.to_scalar::<f32>()?
            }
            None => 0.0,
        };
        let mut logits = self.decoder.logits(&hidden.narrow(0, first - 1, 1)?)?;
        let mut sum_logprob = 0.0f32;
        let mut n = 0usize;
        // About 6 tokens a second of speech at most (a command is a few words): a cap on runaway decoding.
        let cap = cfg.max_tokens.min(8 + (6.0 * samples.len() as f32 / w::SAMPLE_RATE as f32) as usize);
        for step in 0..cap {
            let mut l = logits.i(0)?.to_vec1::<f32>()?;
            for &t in &self.suppress {
                if let Some(v) = l.get_mut(t as usize) {
                    *v = f32::NEG_INFINITY;
                }
            }
            if step == 0 {
                for &t in &self.suppress_begin {
                    if let Some(v) = l.get_mut(t as usize) {
                        *v = f32::NEG_INFINITY;
                    }
                }
            }
            if cfg.vocabulary_bias > 0.0 {
                for &t in &self.vocabulary {
                    if let Some(v) = l.get_mut(t as usize) {
                        *v += cfg.vocabulary_bias;
                    }
                }
            }
            // No special tokens but the end, no timestamps.
            for v in l.iter_mut().skip(self.eot as usize + 1) {
                *v = f32::NEG_INFINITY;
            }
            let max = l.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let lse = max + l.iter().map(|v| (v - max).exp()).sum::<f32>().ln();
            let (next, best) =
                l.iter().enumerate().fold((0usize, f32::NEG_INFINITY), |b, (i, v)| if *v > b.1 { (i, *v) } else { b });
            sum_logprob += best - lse;
            n += 1;
            if next as u32 == self.eot {
                break;
            }
            tokens.push(next as u32);
            // A loop (the same three tokens again, a short context's failure mode): cut at its start.
            if let Some(cut) = repeat_start(&tokens[first..]) {
                tokens.truncate(first + cut);
                break;
            }
            let hidden = self.decoder.step(&Tensor::new(&[next as u32], &Device::Cpu)?.unsqueeze(0)?)?;
            logits = self.decoder.logits(&hidden)?;
        }
        let text = self
            .tokenizer
            .decode(&tokens[first..], true)
            .map_err(|e| anyhow::anyhow!("decoding tokens: {e}"))?
            .trim()
            .to_string();
        Ok(Transcript { text, avg_logprob: sum_logprob / n.max(1) as f32, no_speech_prob })
    }
}

/// Where a decoded sequence starts repeating itself: when its last three tokens occurred before, the
/// first position from which it repeats with that period (the sequence is cut there, keeping one period).
fn repeat_start(t: &[u32]) -> Option<usize> {
    const N: usize = 3;
    if t.len() < 2 * N {
        return None;
    }
    let tail = &t[t.len() - N..];
    let i = (0..t.len() - N).rev().find(|&i| &t[i..i + N] == tail)?;
    let period = t.len() - N - i;
    let mut k = t.len();
    while k > period && t[k - 1] == t[k - 1 - period] {
        k -= 1;
    }
    Some(k)
}

/// The CTranslate2 variables under the names candle-transformers' Whisper loads (Hugging Face's).
fn hf_names(m: &Ct2Model, c: &Config) -> anyhow::Result<HashMap<String, Tensor>> {
    let mut out = HashMap::new();
    let d = c.d_model;
    let mut put = |name: String, t: Tensor| {
        out.insert(name, t);
    };
    let norm = |put: &mut dyn FnMut(String, Tensor), from: &str, to: &str| -> anyhow::Result<()> {
        put(format!("{to}.weight"), m.get(&format!("{from}/gamma"))?);
        put(format!("{to}.bias"), m.get(&format!("{from}/beta"))?);
        Ok(())
    };
    let linear = |put: &mut dyn FnMut(String, Tensor), from: &str, to: &str| -> anyhow::Result<()> {
        put(format!("{to}.weight"), m.get(&format!("{from}/weight"))?);
        put(format!("{to}.bias"), m.get(&format!("{from}/bias"))?);
        Ok(())
    };
    // A fused projection split into its parts (the key has no bias).
    let split = |put: &mut dyn FnMut(String, Tensor), from: &str, to: &str, parts: &[&str]| -> anyhow::Result<()> {
        let (wt, b) = (m.get(&format!("{from}/weight"))?, m.get(&format!("{from}/bias"))?);
        for (k, part) in parts.iter().enumerate() {
            put(format!("{to}.{part}.weight"), wt.narrow(0, k * d, d)?.contiguous()?);
            if *part != "k_proj" {
                put(format!("{to}.{part}.bias"), b.narrow(0, k * d, d)?.contiguous()?);
            }
        }
        Ok(())
    };
    for side in ["encoder", "decoder"] {
        let layers = if side == "encoder" { c.encoder_layers } else { c.decoder_layers };
        for i in 0..layers {
            let (f, t) = (format!("{side}/layer_{i}"), format!("model.{side}.layers.{i}"));
            norm(&mut put, &format!("{f}/self_attention/layer_norm"), &format!("{t}.self_attn_layer_norm"))?;
            split(
                &mut put,
                &format!("{f}/self_attention/linear_0"),
                &format!("{t}.self_attn"),
                &["q_proj", "k_proj", "v_proj"],
            )?;
            linear(&mut put, &format!("{f}/self_attention/linear_1"), &format!("{t}.self_attn.out_proj"))?;
            norm(&mut put, &format!("{f}/ffn/layer_norm"), &format!("{t}.final_layer_norm"))?;
            linear(&mut put, &format!("{f}/ffn/linear_0"), &format!("{t}.fc1"))?;
            linear(&mut put, &format!("{f}/ffn/linear_1"), &format!("{t}.fc2"))?;
            if side == "decoder" {
                norm(&mut put, &format!("{f}/attention/layer_norm"), &format!("{t}.encoder_attn_layer_norm"))?;
                linear(&mut put, &format!("{f}/attention/linear_0"), &format!("{t}.encoder_attn.q_proj"))?;
                split(
                    &mut put,
                    &format!("{f}/attention/linear_1"),
                    &format!("{t}.encoder_attn"),
                    &["k_proj", "v_proj"],
                )?;
                linear(&mut put, &format!("{f}/attention/linear_2"), &format!("{t}.encoder_attn.out_proj"))?;
            }
        }
        norm(&mut put, &format!("{side}/layer_norm"), &format!("model.{side}.layer_norm"))?;
    }
    for conv in ["conv1", "conv2"] {
        put(format!("model.encoder.{conv}.weight"), m.get(&format!("encoder/{conv}/weight"))?);
        put(format!("model.encoder.{conv}.bias"), m.get(&format!("encoder/{conv}/bias"))?);
    }
    put("model.decoder.embed_tokens.weight".into(), m.get("decoder/embeddings/weight")?);
    put("model.decoder.embed_positions.weight".into(), m.get("decoder/position_encodings/encodings")?);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loop_is_cut_after_its_first_period() {
        assert_eq!(repeat_start(&[1, 2, 3, 1, 2, 3]), Some(3));
        assert_eq!(repeat_start(&[9, 1, 2, 3, 4, 1, 2, 3, 4, 1, 2, 3]), Some(5));
        assert_eq!(repeat_start(&[1, 2, 3, 4, 5, 6]), None);
    }

    #[test]
    fn the_filter_bank_is_librosa_s() {
        let f = mel_filters(16000.0, 400, 80);
        assert_eq!(f.len(), 80 * 201);
        // Each filter is a triangle, zero outside it.
        for i in 0..80 {
            let row = &f[i * 201..(i + 1) * 201];
            assert!(row.iter().all(|v| *v >= 0.0) && row.iter().any(|v| *v > 0.0), "filter {i}");
        }
        // The first spans 0 to 74.5 Hz, its peak at 37.2 Hz: of the 40 Hz bins only bin 1 is inside, at
        // (74.5 - 40) / 37.2 of the peak, times the area normalisation 2 / 74.5 Hz (Whisper's 0.0249).
        assert!(f[0] == 0.0 && f[2] == 0.0, "{:?}", &f[..4]);
        assert!((f[1] - 0.0249).abs() < 2e-4, "{}", f[1]);
    }
}
