//! Audio in: WAV files (PCM 8-32 bit or float, any rate, any channels) as 16 kHz mono, and the resampler
//! (a windowed-sinc interpolator, Hann-windowed, its cutoff at the lower Nyquist) that live sources use too.

use std::path::Path;

/// The recogniser's rate, Hz.
pub const RATE: u32 = 16_000;

/// A WAV file's samples, mixed to mono, in [-1, 1], and its rate.
pub fn read_wav(path: &Path) -> anyhow::Result<(Vec<f32>, u32)> {
    let mut r = hound::WavReader::open(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let spec = r.spec();
    anyhow::ensure!(spec.channels > 0 && spec.sample_rate > 0, "{}: no channels or no rate", path.display());
    let interleaved: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => r.samples::<f32>().collect::<Result<_, _>>(),
        hound::SampleFormat::Int => {
            let scale = 1.0 / (1u64 << (spec.bits_per_sample.clamp(1, 32) - 1)) as f32;
            r.samples::<i32>().map(|s| s.map(|v| v as f32 * scale)).collect::<Result<_, _>>()
        }
    }
    .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let ch = usize::from(spec.channels);
    let mono = interleaved.chunks_exact(ch).map(|f| f.iter().sum::<f32>() / ch as f32).collect();
    Ok((mono, spec.sample_rate))
}

/// A WAV file at 16 kHz mono.
pub fn read_wav_16k(path: &Path) -> anyhow::Result<Vec<f32>> {
    let (x, rate) = read_wav(path)?;
    Ok(resample(&x, rate, RATE))
}

/// Writes 16-bit mono PCM.
pub fn write_wav(path: &Path, samples: &[f32], rate: u32) -> anyhow::Result<()> {
    let spec =
        hound::WavSpec { channels: 1, sample_rate: rate, bits_per_sample: 16, sample_format: hound::SampleFormat::Int };
    let mut w = hound::WavWriter::create(path, spec).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    for s in samples {
        w.write_sample((s.clamp(-1.0, 1.0) * 32767.0) as i16)?;
    }
    w.finalize()?;
    Ok(())
}

/// Half the interpolation kernel's width, in input samples at the lower rate.
const TAPS: usize = 16;

/// `x` at `from` Hz resampled to `to` Hz.
pub fn resample(x: &[f32], from: u32, to: u32) -> Vec<f32> {
    if from == to || x.is_empty() {
        return x.to_vec();
    }
    let k = Kernel::new(from, to);
    let n = (x.len() as f64 * k.ratio).floor() as usize;
    (0..n).map(|i| k.at(x, 0, i as f64 / k.ratio)).collect()
}

/// The windowed-sinc interpolation kernel from one rate to another.
#[derive(Debug, Clone, Copy)]
struct Kernel {
    ratio: f64,
    /// Below the lower of the two Nyquist frequencies, in input samples.
    cutoff: f64,
    half: f64,
}

impl Kernel {
    fn new(from: u32, to: u32) -> Self {
        let ratio = f64::from(to) / f64::from(from);
        let cutoff = ratio.min(1.0);
        Self { ratio, cutoff, half: TAPS as f64 / cutoff }
    }

    /// The signal at input time `t` (in samples from the stream's start) from the samples `x`, the first of
    /// which is the stream's sample `first`; taps outside `x` count as silence.
    fn at(&self, x: &[f32], first: usize, t: f64) -> f32 {
        if x.is_empty() {
            return 0.0;
        }
        let (lo, hi) = ((t - self.half).ceil().max(first as f64) as usize, (t + self.half).floor() as usize);
        let mut acc = 0.0f64;
        for k in lo..=hi.min((first + x.len()).saturating_sub(1)) {
            let d = k as f64 - t;
            let arg = std::f64::consts::PI * d * self.cutoff;
            let sinc = if arg.abs() < 1e-9 { 1.0 } else { arg.sin() / arg };
            let window = 0.5 + 0.5 * (std::f64::consts::PI * d / self.half).cos();
            acc += f64::from(x[k - first]) * sinc * window * self.cutoff;
        }
        acc as f32
    }
}

/// [`resample`] on a stream that arrives in blocks of any size (a live device): each output sample as soon
/// as every input sample its kernel reaches has arrived, the same values as resampling the whole at once.
#[derive(Debug, Clone)]
pub struct StreamResampler {
    kernel: Option<Kernel>,
    /// Input kept for the kernels still to come; `first` is its first sample's index in the stream.
    input: Vec<f32>,
    first: usize,
    /// The next output sample's index.
    next: usize,
}

impl StreamResampler {
    pub fn new(from: u32, to: u32) -> Self {
        let kernel = (from != to).then(|| Kernel::new(from, to));
        Self { kernel, input: Vec::new(), first: 0, next: 0 }
    }

    /// Input samples in; the output samples now complete.
    pub fn push(&mut self, x: &[f32]) -> Vec<f32> {
        let Some(k) = self.kernel else { return x.to_vec() };
        self.input.extend_from_slice(x);
        let end = self.first + self.input.len();
        let mut out = Vec::new();
        loop {
            let t = self.next as f64 / k.ratio;
            if (t + k.half).floor() as usize >= end {
                break;
            }
            out.push(k.at(&self.input, self.first, t));
            self.next += 1;
        }
        // What the next kernel no longer reaches.
        let keep_from = ((self.next as f64 / k.ratio - k.half).ceil().max(0.0) as usize).max(self.first);
        self.input.drain(..(keep_from - self.first).min(self.input.len()));
        self.first = keep_from;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_keeps_a_tone_and_drops_what_is_above_nyquist() {
        let tone = |f: f32, rate: u32, n: usize| -> Vec<f32> {
            (0..n).map(|i| (2.0 * std::f32::consts::PI * f * i as f32 / rate as f32).sin()).collect()
        };
        // 440 Hz at 22.05 kHz to 16 kHz: the same tone.
        let y = resample(&tone(440.0, 22050, 22050), 22050, 16000);
        assert_eq!(y.len(), 16000);
        let want = tone(440.0, 16000, 16000);
        let err = y[200..15800].iter().zip(&want[200..15800]).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(err < 0.01, "{err}");
        // 10 kHz at 48 kHz is above 16 kHz's Nyquist: gone.
        let y = resample(&tone(10000.0, 48000, 48000), 48000, 16000);
        let rms = (y[200..15800].iter().map(|v| v * v).sum::<f32>() / 15600.0).sqrt();
        assert!(rms < 0.01, "{rms}");
    }

    #[test]
    fn a_stream_in_blocks_resamples_as_the_whole_does() {
        let x: Vec<f32> = (0..48000).map(|i| ((i as f32 * 0.013).sin() + (i as f32 * 0.31).cos()) * 0.4).collect();
        for (from, to) in [(48000, 16000), (44100, 16000), (8000, 16000), (16000, 16000)] {
            let whole = resample(&x, from, to);
            let mut s = StreamResampler::new(from, to);
            let mut streamed = Vec::new();
            let mut at = 0;
            for (k, n) in [1usize, 7, 480, 1024, 333, 4096].iter().cycle().enumerate() {
                if at >= x.len() || k > 10_000 {
                    break;
                }
                let b = (at + n).min(x.len());
                streamed.extend(s.push(&x[at..b]));
                at = b;
            }
            // The stream holds back the last kernel's half width; what it gave matches.
            assert!(streamed.len() + 2 * TAPS * 3 >= whole.len() && streamed.len() <= whole.len(), "{from}->{to}");
            let worst = streamed.iter().zip(&whole).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
            assert!(worst < 1e-6, "{from}->{to}: {worst}");
        }
    }
}
