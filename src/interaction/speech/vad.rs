//! Silero VAD (the paper's voice activity detector, IV-F), version 5/6 at 16 kHz, run from the weights the
//! PyPI package `silero-vad` ships as `silero_vad_16k.safetensors`: per 512-sample chunk (32 ms) with the
//! 64 samples before it as context, a learned STFT (a 256-tap convolution, stride 128, its 129 magnitudes),
//! four convolutions with ReLU, an LSTM cell carried from chunk to chunk, and a 1x1 convolution with a
//! sigmoid: the probability that the chunk is speech. The layers are small enough that plain loops beat a
//! tensor library here (about 0.7 M multiply-adds a chunk).
//!
//! [`Segmenter`] turns the probabilities into speech segments as Silero's `get_speech_timestamps` does
//! (a start above `threshold`, an end after `min_silence_s` below `neg_threshold`, segments shorter than
//! `min_speech_s` dropped, each padded by `speech_pad_s`), streaming.

use crate::config::VadConfig;
use std::path::Path;

/// Samples per chunk at 16 kHz.
pub const CHUNK: usize = 512;
/// Samples of context before each chunk.
pub const CONTEXT: usize = 64;
const HIDDEN: usize = 128;

/// A 1-D convolution's weights: `out x in x k`, with a bias.
struct Conv {
    w: Vec<f32>,
    b: Vec<f32>,
    out_ch: usize,
    in_ch: usize,
    k: usize,
    stride: usize,
    pad: usize,
}

impl Conv {
    /// `x`: `in_ch x len`, row-major; the output `out_ch x len'`.
    fn forward(&self, x: &[f32], len: usize, relu: bool) -> (Vec<f32>, usize) {
        let out_len = (len + 2 * self.pad - self.k) / self.stride + 1;
        let mut y = vec![0.0f32; self.out_ch * out_len];
        for o in 0..self.out_ch {
            for t in 0..out_len {
                let mut acc = self.b.get(o).copied().unwrap_or(0.0);
                for i in 0..self.in_ch {
                    let w = &self.w[(o * self.in_ch + i) * self.k..][..self.k];
                    let row = &x[i * len..][..len];
                    for (j, wj) in w.iter().enumerate() {
                        let at = (t * self.stride + j) as isize - self.pad as isize;
                        if at >= 0 && (at as usize) < len {
                            acc += wj * row[at as usize];
                        }
                    }
                }
                y[o * out_len + t] = if relu { acc.max(0.0) } else { acc };
            }
        }
        (y, out_len)
    }
}

/// The network and its recurrent state.
pub struct Vad {
    stft: Conv,
    convs: [Conv; 4],
    w_ih: Vec<f32>,
    w_hh: Vec<f32>,
    b: Vec<f32>,
    final_w: Vec<f32>,
    final_b: f32,
    h: [f32; HIDDEN],
    c: [f32; HIDDEN],
    context: [f32; CONTEXT],
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

impl Vad {
    /// Loads `silero_vad_16k.safetensors`; a missing file, a tensor missing or of the wrong shape is an
    /// error naming the file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let tensors = candle_core::safetensors::load(path, &candle_core::Device::Cpu)
            .map_err(|e| anyhow::anyhow!("the Silero VAD model {}: {e}", path.display()))?;
        let get = |name: &str, shape: &[usize]| -> anyhow::Result<Vec<f32>> {
            let t = tensors
                .get(name)
                .ok_or_else(|| anyhow::anyhow!("the Silero VAD model {}: no tensor `{name}`", path.display()))?;
            anyhow::ensure!(
                t.dims() == shape,
                "the Silero VAD model {}: `{name}` is {:?}, expected {shape:?}",
                path.display(),
                t.dims()
            );
            Ok(t.to_dtype(candle_core::DType::F32)?.flatten_all()?.to_vec1::<f32>()?)
        };
        let conv = |name: &str, out_ch: usize, in_ch: usize, k: usize, stride: usize| -> anyhow::Result<Conv> {
            Ok(Conv {
                w: get(&format!("{name}.weight"), &[out_ch, in_ch, k])?,
                b: get(&format!("{name}.bias"), &[out_ch])?,
                out_ch,
                in_ch,
                k,
                stride,
                pad: k / 2,
            })
        };
        let stft = Conv {
            w: get("stft_conv.weight", &[258, 1, 256])?,
            b: Vec::new(),
            out_ch: 258,
            in_ch: 1,
            k: 256,
            stride: 128,
            pad: 0,
        };
        let (bih, bhh) = (get("lstm_cell.bias_ih", &[4 * HIDDEN])?, get("lstm_cell.bias_hh", &[4 * HIDDEN])?);
        Ok(Self {
            stft,
            convs: [
                conv("conv1", 128, 129, 3, 1)?,
                conv("conv2", 64, 128, 3, 2)?,
                conv("conv3", 64, 64, 3, 2)?,
                conv("conv4", 128, 64, 3, 1)?,
            ],
            w_ih: get("lstm_cell.weight_ih", &[4 * HIDDEN, HIDDEN])?,
            w_hh: get("lstm_cell.weight_hh", &[4 * HIDDEN, HIDDEN])?,
            b: bih.iter().zip(&bhh).map(|(a, b)| a + b).collect(),
            final_w: get("final_conv.weight", &[1, HIDDEN, 1])?,
            final_b: get("final_conv.bias", &[1])?[0],
            h: [0.0; HIDDEN],
            c: [0.0; HIDDEN],
            context: [0.0; CONTEXT],
        })
    }

    /// Forgets the stream (a new recording).
    pub fn reset(&mut self) {
        self.h = [0.0; HIDDEN];
        self.c = [0.0; HIDDEN];
        self.context = [0.0; CONTEXT];
    }

    /// The probability that the next 512 samples (16 kHz, in [-1, 1]) are speech.
    pub fn prob(&mut self, chunk: &[f32; CHUNK]) -> f32 {
        // The context, the chunk, and 64 samples reflected at the end: 640 samples.
        let mut x = Vec::with_capacity(CONTEXT + CHUNK + 64);
        x.extend_from_slice(&self.context);
        x.extend_from_slice(chunk);
        let n = x.len();
        for k in 1..=64 {
            x.push(x[n - 1 - k]);
        }
        self.context.copy_from_slice(&chunk[CHUNK - CONTEXT..]);
        let (spec, len) = self.stft.forward(&x, x.len(), false);
        // Magnitudes: the first 129 channels are the real parts, the next 129 the imaginary.
        let mut mag = vec![0.0f32; 129 * len];
        for f in 0..129 {
            for t in 0..len {
                let (re, im) = (spec[f * len + t], spec[(129 + f) * len + t]);
                mag[f * len + t] = (re * re + im * im).sqrt();
            }
        }
        let (mut y, mut l) = (mag, len);
        for c in &self.convs {
            (y, l) = c.forward(&y, l, true);
        }
        debug_assert_eq!(l, 1);
        // The LSTM cell (gates i, f, g, o).
        let mut gates = self.b.clone();
        for (r, g) in gates.iter_mut().enumerate() {
            let (wi, wh) = (&self.w_ih[r * HIDDEN..][..HIDDEN], &self.w_hh[r * HIDDEN..][..HIDDEN]);
            *g += wi.iter().zip(&y).map(|(a, b)| a * b).sum::<f32>()
                + wh.iter().zip(&self.h).map(|(a, b)| a * b).sum::<f32>();
        }
        for j in 0..HIDDEN {
            let (i, f, g, o) = (
                sigmoid(gates[j]),
                sigmoid(gates[HIDDEN + j]),
                gates[2 * HIDDEN + j].tanh(),
                sigmoid(gates[3 * HIDDEN + j]),
            );
            self.c[j] = f * self.c[j] + i * g;
            self.h[j] = o * self.c[j].tanh();
        }
        let z: f32 = self.final_b + self.final_w.iter().zip(&self.h).map(|(w, h)| w * h.max(0.0)).sum::<f32>();
        sigmoid(z)
    }
}

/// A speech segment, in samples from the stream's start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    pub start: usize,
    pub end: usize,
}

/// Silero's segmentation rules, fed one chunk probability at a time.
pub struct Segmenter {
    cfg: VadConfig,
    rate: usize,
    /// Where the open segment began, and where its silence began.
    open: Option<usize>,
    silence_from: Option<usize>,
    /// Samples seen so far.
    at: usize,
}

impl Segmenter {
    pub fn new(cfg: &VadConfig, rate: usize) -> Self {
        Self { cfg: cfg.clone(), rate, open: None, silence_from: None, at: 0 }
    }

    fn samples(&self, s: f32) -> usize {
        (s * self.rate as f32) as usize
    }

    /// Whether speech is going on.
    pub fn in_speech(&self) -> bool {
        self.open.is_some()
    }

    /// The next chunk's probability; a segment that just ended. A segment longer than `max_speech_s` is cut.
    pub fn push(&mut self, prob: f32, chunk_len: usize) -> Option<Segment> {
        let chunk_start = self.at;
        self.at += chunk_len;
        let neg = self.cfg.neg_threshold;
        match self.open {
            None => {
                if prob >= self.cfg.threshold {
                    self.open = Some(chunk_start);
                    self.silence_from = None;
                }
                None
            }
            Some(start) => {
                if prob >= self.cfg.threshold {
                    self.silence_from = None;
                } else if prob < neg && self.silence_from.is_none() {
                    self.silence_from = Some(chunk_start);
                }
                let too_long = self.at - start > self.samples(self.cfg.max_speech_s);
                let ended =
                    self.silence_from.is_some_and(|s| self.at - s >= self.samples(self.cfg.min_silence_s)) || too_long;
                if !ended {
                    return None;
                }
                let end = if too_long { self.at } else { self.silence_from.unwrap_or(self.at) };
                self.open = None;
                self.silence_from = None;
                self.finish(start, end)
            }
        }
    }

    /// The end of the stream: an open segment ends here.
    pub fn flush(&mut self) -> Option<Segment> {
        let start = self.open.take()?;
        let end = self.silence_from.take().unwrap_or(self.at);
        self.finish(start, end)
    }

    fn finish(&self, start: usize, end: usize) -> Option<Segment> {
        if end - start < self.samples(self.cfg.min_speech_s) {
            return None;
        }
        let pad = self.samples(self.cfg.speech_pad_s);
        Some(Segment { start: start.saturating_sub(pad), end: (end + pad).min(self.at) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_segmenter_follows_silero_s_rules() {
        let cfg = VadConfig::default();
        let mut s = Segmenter::new(&cfg, 16000);
        let mut segs = Vec::new();
        // 0.5 s silence, 1 s speech with one 64 ms dip, 1 s silence, a 96 ms blip (too short), silence.
        let probs: Vec<f32> = (0..16)
            .map(|_| 0.05)
            .chain((0..31).map(|k| if k == 15 || k == 16 { 0.1 } else { 0.9 }))
            .chain((0..31).map(|_| 0.05))
            .chain((0..3).map(|_| 0.9))
            .chain((0..31).map(|_| 0.05))
            .collect();
        for p in probs {
            segs.extend(s.push(p, CHUNK));
        }
        segs.extend(s.flush());
        assert_eq!(segs.len(), 1, "{segs:?}");
        let pad = (cfg.speech_pad_s * 16000.0) as usize;
        assert_eq!(segs[0].start, 16 * CHUNK - pad);
        assert_eq!(segs[0].end, (16 + 31) * CHUNK + pad);
    }
}
