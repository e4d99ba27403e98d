//! Microphone capture (cargo feature `mic`): an input device of cpal's default host (ALSA on Linux, Core
//! Audio on macOS, WASAPI on Windows) in its own format and rate, mixed to mono, resampled to 16 kHz
//! ([`super::audio::StreamResampler`]) by whoever reads it. The device's callback hands blocks over a bounded
//! queue; when the reader falls behind by more than `QUEUE_S` of audio, blocks are dropped and counted, never
//! waited for (an audio callback must not block).

use std::sync::Arc;
use std::sync::atomic::AtomicU64;
#[cfg(feature = "mic")]
use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;

/// Audio the capture queue holds at most before it drops blocks, s.
pub const QUEUE_S: f64 = 10.0;

/// An input device, as `lure transcribe --devices` lists it.
#[derive(Debug, Clone)]
pub struct DeviceInfo {
    /// What `--verbal mic:ID` takes (cpal's id, `host:device`).
    pub id: String,
    pub description: String,
    pub default: bool,
}

/// What the device callback sends: mono samples at the device's rate, or the stream's error.
#[derive(Debug)]
pub enum Block {
    Audio(Vec<f32>),
    Error(String),
}

/// An open input stream. Dropping it closes the device.
pub struct Capture {
    pub rx: Receiver<Block>,
    /// The device's rate, Hz.
    pub rate: u32,
    /// The device, for messages and logs.
    pub name: String,
    /// Blocks dropped because the reader fell behind.
    pub dropped: Arc<AtomicU64>,
    #[cfg(feature = "mic")]
    _stream: cpal::Stream,
}

#[cfg(not(feature = "mic"))]
fn not_built() -> anyhow::Error {
    anyhow::anyhow!(
        "microphone capture is not in this build of lure: rebuild with `cargo build --release --features mic` \
         (on Linux it needs ALSA's headers: `apt-get install libasound2-dev`), or use --verbal wav:FILE, udp://, stdin"
    )
}

/// The input devices.
#[cfg(not(feature = "mic"))]
pub fn devices() -> anyhow::Result<Vec<DeviceInfo>> {
    Err(not_built())
}

/// Opens `device` (cpal's id `host:device`, the default host's device id such as an ALSA PCM name, or a
/// part of a device's description; `None`: the default input device) in its default input format.
#[cfg(not(feature = "mic"))]
pub fn open(_device: Option<&str>) -> anyhow::Result<Capture> {
    Err(not_built())
}

#[cfg(feature = "mic")]
pub use imp::{devices, open};

#[cfg(feature = "mic")]
mod imp {
    use super::*;
    use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
    use cpal::{FromSample, SampleFormat, SizedSample};
    use std::sync::mpsc::{SyncSender, TrySendError, sync_channel};

    fn describe(d: &cpal::Device) -> String {
        d.description().map(|x| x.name().replace('\n', " ")).unwrap_or_default()
    }

    fn id_of(d: &cpal::Device) -> String {
        d.id().map(|i| i.to_string()).unwrap_or_default()
    }

    /// The input devices.
    pub fn devices() -> anyhow::Result<Vec<DeviceInfo>> {
        let host = cpal::default_host();
        let default = host.default_input_device().map(|d| id_of(&d));
        let list = host.input_devices().map_err(|e| anyhow::anyhow!("listing input devices: {e}"))?;
        Ok(list
            .map(|d| {
                let id = id_of(&d);
                DeviceInfo { default: default.as_deref() == Some(id.as_str()), description: describe(&d), id }
            })
            .collect())
    }

    fn find(host: &cpal::Host, device: Option<&str>) -> anyhow::Result<cpal::Device> {
        let Some(want) = device else {
            return host.default_input_device().ok_or_else(|| anyhow::anyhow!("--verbal mic: no default input device"));
        };
        let by_id = |s: &str| s.parse::<cpal::DeviceId>().ok().and_then(|id| host.device_by_id(&id));
        if let Some(d) = by_id(want).or_else(|| by_id(&format!("{}:{want}", host.id().name().to_lowercase()))) {
            return Ok(d);
        }
        let lower = want.to_lowercase();
        let inputs: Vec<cpal::Device> =
            host.input_devices().map_err(|e| anyhow::anyhow!("listing input devices: {e}"))?.collect();
        let found = inputs.iter().position(|d| describe(d).to_lowercase().contains(&lower));
        match found {
            Some(k) => Ok(inputs.into_iter().nth(k).expect("position is in range")),
            None => {
                let names: Vec<String> = inputs.iter().map(|d| format!("{} ({})", id_of(d), describe(d))).collect();
                anyhow::bail!(
                    "--verbal mic:{want}: no such input device; `lure transcribe --devices` lists them{}",
                    if names.is_empty() { ": none found".to_string() } else { format!(": {}", names.join(", ")) }
                )
            }
        }
    }

    /// Opens `device` in its default input format.
    pub fn open(device: Option<&str>) -> anyhow::Result<Capture> {
        let host = cpal::default_host();
        let d = find(&host, device)?;
        let name = format!("{} ({})", id_of(&d), describe(&d));
        let config = d.default_input_config().map_err(|e| anyhow::anyhow!("{name}: no input format: {e}"))?;
        let (rate, channels) = (config.sample_rate(), usize::from(config.channels().max(1)));
        // Blocks are the device's period (typically 5-20 ms); the queue holds QUEUE_S of the smallest.
        let (tx, rx) = sync_channel((QUEUE_S * f64::from(rate) / 64.0) as usize + 16);
        let dropped = Arc::new(AtomicU64::new(0));
        let stream = match config.sample_format() {
            SampleFormat::F32 => build::<f32>(&d, config.into(), channels, tx, dropped.clone()),
            SampleFormat::I16 => build::<i16>(&d, config.into(), channels, tx, dropped.clone()),
            SampleFormat::I32 => build::<i32>(&d, config.into(), channels, tx, dropped.clone()),
            SampleFormat::U16 => build::<u16>(&d, config.into(), channels, tx, dropped.clone()),
            SampleFormat::U8 => build::<u8>(&d, config.into(), channels, tx, dropped.clone()),
            SampleFormat::I8 => build::<i8>(&d, config.into(), channels, tx, dropped.clone()),
            SampleFormat::F64 => build::<f64>(&d, config.into(), channels, tx, dropped.clone()),
            other => anyhow::bail!("{name}: sample format {other} is not supported"),
        }
        .map_err(|e| anyhow::anyhow!("{name}: opening the input stream: {e}"))?;
        stream.play().map_err(|e| anyhow::anyhow!("{name}: starting the input stream: {e}"))?;
        Ok(Capture { rx, rate, name, dropped, _stream: stream })
    }

    fn build<T: SizedSample>(
        d: &cpal::Device,
        config: cpal::StreamConfig,
        channels: usize,
        tx: SyncSender<Block>,
        dropped: Arc<AtomicU64>,
    ) -> Result<cpal::Stream, cpal::Error>
    where
        f32: FromSample<T>,
    {
        let err_tx = tx.clone();
        d.build_input_stream::<T, _, _>(
            config,
            move |data: &[T], _| {
                let mono: Vec<f32> = data
                    .chunks(channels)
                    .map(|f| f.iter().map(|s| s.to_sample::<f32>()).sum::<f32>() / f.len() as f32)
                    .collect();
                if let Err(TrySendError::Full(_)) = tx.try_send(Block::Audio(mono)) {
                    dropped.fetch_add(1, Ordering::Relaxed);
                }
            },
            move |e| {
                let _ = err_tx.try_send(Block::Error(e.to_string()));
            },
            None,
        )
    }
}
