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
    let ratio = f64::from(to) / f64::from(from);
    // Below the lower of the two Nyquist frequencies, in input samples.
    let cutoff = ratio.min(1.0);
    let half = TAPS as f64 / cutoff;
    let n = (x.len() as f64 * ratio).floor() as usize;
    (0..n)
        .map(|i| {
            let t = i as f64 / ratio;
            let (lo, hi) = ((t - half).ceil().max(0.0) as usize, ((t + half).floor() as usize).min(x.len() - 1));
            let mut acc = 0.0f64;
            for (k, v) in x.iter().enumerate().take(hi + 1).skip(lo) {
                let d = k as f64 - t;
                let arg = std::f64::consts::PI * d * cutoff;
                let sinc = if arg.abs() < 1e-9 { 1.0 } else { arg.sin() / arg };
                let window = 0.5 + 0.5 * (std::f64::consts::PI * d / half).cos();
                acc += f64::from(*v) * sinc * window * cutoff;
            }
            acc as f32
        })
        .collect()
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
}
