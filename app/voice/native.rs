//! Native audio through cpal: the default input device for push-to-talk, the default output device for
//! read-aloud. Any sample format and channel count is converted to mono `f32` on arrival. No sound card is
//! an error with a message, never a panic.

use super::{decode_wav, resample, rms, AudioClip, AudioInput, AudioOutput, VoiceError};
use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use cpal::{SampleFormat, SizedSample};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::task::Poll;

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Runs a cpal call, turning a panic inside the backend into an error (cpal's own code expects on some
/// impossible-looking paths; a user's odd sound setup must not take the app down).
fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f))
        .unwrap_or_else(|_| Err(format!("the audio backend failed while {what}")))
}

/// The first audio host that starts (cpal's `default_host` panics when none does).
fn host() -> Result<cpal::Host, String> {
    let mut last = String::from("no audio host is compiled in");
    for id in cpal::available_hosts() {
        match cpal::host_from_id(id) {
            Ok(h) => return Ok(h),
            Err(e) => last = format!("the {} host is unavailable: {e}", id.name()),
        }
    }
    Err(last)
}

/// A sample format that this module can convert (cpal's DSD formats are not audio samples).
fn supported(format: SampleFormat) -> bool {
    !matches!(
        format,
        SampleFormat::DsdU8 | SampleFormat::DsdU16 | SampleFormat::DsdU32
    )
}

/// The default input device and its default configuration.
fn probe_input() -> Result<(cpal::Device, cpal::SupportedStreamConfig), VoiceError> {
    guarded("looking for a microphone", || {
        let host = host()?;
        let device = host
            .default_input_device()
            .ok_or_else(|| format!("no default input device on the {} host", host.id().name()))?;
        let config = device
            .default_input_config()
            .map_err(|e| format!("{device}: {e}"))?;
        if config.channels() == 0 || config.sample_rate() == 0 || !supported(config.sample_format())
        {
            return Err(format!(
                "{device}: unusable input format ({} channels at {} Hz, {:?})",
                config.channels(),
                config.sample_rate(),
                config.sample_format()
            ));
        }
        Ok((device, config))
    })
    .map_err(|d| VoiceError::NoMicrophone(format!("cpal: {d}")))
}

/// What the capture callback shares with the input.
struct Captured {
    samples: Vec<f32>,
    level: f32,
    rate: u32,
    max_samples: usize,
    error: Option<String>,
}

/// Appends a block of interleaved samples of any type as mono `f32`, up to the limit.
fn push_block<T>(cap: &Mutex<Captured>, data: &[T], channels: usize)
where
    T: SizedSample,
    f32: cpal::FromSample<T>,
{
    let channels = channels.max(1);
    let mut c = lock(cap);
    let room = c.max_samples.saturating_sub(c.samples.len());
    let start = c.samples.len();
    for frame in data.chunks_exact(channels).take(room) {
        let sum: f32 = frame.iter().map(|s| s.to_sample::<f32>()).sum();
        let v = sum / channels as f32;
        c.samples.push(if v.is_finite() {
            v.clamp(-1.0, 1.0)
        } else {
            0.0
        });
    }
    let level = rms(&c.samples[start..]);
    if c.samples.len() > start {
        c.level = level;
    }
}

/// Converts one raw callback buffer by its sample format.
fn push_data(cap: &Mutex<Captured>, data: &cpal::Data, channels: usize) {
    macro_rules! by_format {
        ($($fmt:ident => $t:ty),* $(,)?) => {
            match data.sample_format() {
                $(SampleFormat::$fmt => {
                    if let Some(s) = data.as_slice::<$t>() {
                        push_block(cap, s, channels);
                    }
                })*
                _ => {}
            }
        };
    }
    by_format!(
        I8 => i8, I16 => i16, I24 => cpal::I24, I32 => i32, I64 => i64,
        U8 => u8, U16 => u16, U24 => cpal::U24, U32 => u32, U64 => u64,
        F32 => f32, F64 => f64,
    );
}

/// The default microphone through cpal. Recording keeps at most `max_seconds` (samples past that are
/// dropped, so memory stays bounded even if nobody stops it). The device is looked up when the input is
/// made and again on every start, so a microphone plugged in later is found.
pub struct CpalInput {
    max_seconds: f64,
    /// The last lookup's failure, if it failed.
    missing: Option<VoiceError>,
    stream: Option<cpal::Stream>,
    captured: Arc<Mutex<Captured>>,
}

impl std::fmt::Debug for CpalInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CpalInput")
            .field("max_seconds", &self.max_seconds)
            .field("missing", &self.missing)
            .field("recording", &self.stream.is_some())
            .finish_non_exhaustive()
    }
}

impl CpalInput {
    /// An input on the default input device, keeping at most `max_seconds` per recording. Never fails:
    /// without a device, [`AudioInput::unavailable`] and [`AudioInput::start`] say `no microphone found
    /// (cpal: ...)` with cpal's reason.
    pub fn new(max_seconds: f64) -> CpalInput {
        let missing = probe_input().err();
        CpalInput {
            max_seconds: if max_seconds.is_finite() && max_seconds > 0.0 {
                max_seconds
            } else {
                super::DEFAULT_MAX_SECONDS
            },
            missing,
            stream: None,
            captured: Arc::new(Mutex::new(Captured {
                samples: Vec::new(),
                level: 0.0,
                rate: 0,
                max_samples: 0,
                error: None,
            })),
        }
    }

    /// The default input device's name, or why there is none (`no microphone found (cpal: ...)`).
    pub fn probe() -> Result<String, VoiceError> {
        probe_input().map(|(d, _)| d.to_string())
    }
}

impl AudioInput for CpalInput {
    fn unavailable(&self) -> Option<VoiceError> {
        self.missing.clone()
    }

    fn start(&mut self) -> Result<(), VoiceError> {
        self.stream = None;
        let (device, config) = match probe_input() {
            Ok(found) => {
                self.missing = None;
                found
            }
            Err(e) => {
                self.missing = Some(e.clone());
                return Err(e);
            }
        };
        let channels = usize::from(config.channels());
        let rate = config.sample_rate();
        {
            let mut c = lock(&self.captured);
            c.samples = Vec::new();
            c.level = 0.0;
            c.rate = rate;
            c.max_samples = (self.max_seconds * f64::from(rate)).ceil() as usize;
            c.error = None;
        }
        let data_cap = self.captured.clone();
        let err_cap = self.captured.clone();
        let format = config.sample_format();
        let stream_config = config.config();
        let stream = guarded("opening the microphone", || {
            let stream = device
                .build_input_stream_raw(
                    stream_config,
                    format,
                    move |data: &cpal::Data, _: &cpal::InputCallbackInfo| {
                        push_data(&data_cap, data, channels)
                    },
                    move |e: cpal::Error| {
                        let mut c = lock(&err_cap);
                        if c.error.is_none() {
                            c.error = Some(e.to_string());
                        }
                    },
                    None,
                )
                .map_err(|e| format!("cannot open {device}: {e}"))?;
            stream
                .play()
                .map_err(|e| format!("cannot start {device}: {e}"))?;
            Ok(stream)
        })
        .map_err(VoiceError::Device)?;
        self.stream = Some(stream);
        Ok(())
    }

    fn stop(&mut self) -> Poll<Result<AudioClip, VoiceError>> {
        let Some(stream) = self.stream.take() else {
            return Poll::Ready(Err(VoiceError::NotRecording));
        };
        drop(stream);
        let mut c = lock(&self.captured);
        let samples = std::mem::take(&mut c.samples);
        c.level = 0.0;
        Poll::Ready(Ok(AudioClip::new(samples, c.rate)))
    }

    fn cancel(&mut self) {
        self.stream = None;
        let mut c = lock(&self.captured);
        c.samples = Vec::new();
        c.level = 0.0;
    }

    fn level(&self) -> f32 {
        if self.stream.is_some() {
            lock(&self.captured).level
        } else {
            0.0
        }
    }

    fn seconds(&self) -> f64 {
        if self.stream.is_none() {
            return 0.0;
        }
        let c = lock(&self.captured);
        if c.rate == 0 {
            0.0
        } else {
            c.samples.len() as f64 / f64::from(c.rate)
        }
    }

    fn take_error(&mut self) -> Option<VoiceError> {
        lock(&self.captured).error.take().map(VoiceError::Device)
    }
}

/// The default output device and its default configuration.
fn probe_output() -> Result<(cpal::Device, cpal::SupportedStreamConfig), VoiceError> {
    guarded("looking for an audio output", || {
        let host = host()?;
        let device = host
            .default_output_device()
            .ok_or_else(|| format!("no default output device on the {} host", host.id().name()))?;
        let config = device
            .default_output_config()
            .map_err(|e| format!("{device}: {e}"))?;
        if config.channels() == 0 || config.sample_rate() == 0 || !supported(config.sample_format())
        {
            return Err(format!(
                "{device}: unusable output format ({} channels at {} Hz, {:?})",
                config.channels(),
                config.sample_rate(),
                config.sample_format()
            ));
        }
        Ok((device, config))
    })
    .map_err(|d| VoiceError::NoSpeaker(format!("cpal: {d}")))
}

/// What the playback callback shares with the output.
struct Playback {
    samples: Vec<f32>,
    pos: AtomicUsize,
    done: AtomicBool,
    error: Mutex<Option<String>>,
}

/// Fills one output buffer of any sample type from the mono samples, the same sample on every channel.
fn fill_block<T>(play: &Playback, out: &mut [T], channels: usize)
where
    T: SizedSample + cpal::FromSample<f32>,
{
    let channels = channels.max(1);
    let mut pos = play.pos.load(Ordering::Relaxed);
    for frame in out.chunks_mut(channels) {
        let v = play.samples.get(pos).copied().unwrap_or(0.0);
        if pos < play.samples.len() {
            pos += 1;
        }
        let s = T::from_sample(v);
        for slot in frame {
            *slot = s;
        }
    }
    play.pos.store(pos, Ordering::Relaxed);
    if pos >= play.samples.len() {
        play.done.store(true, Ordering::Relaxed);
    }
}

fn fill_data(play: &Playback, data: &mut cpal::Data, channels: usize) {
    macro_rules! by_format {
        ($($fmt:ident => $t:ty),* $(,)?) => {
            match data.sample_format() {
                $(SampleFormat::$fmt => {
                    if let Some(s) = data.as_slice_mut::<$t>() {
                        fill_block(play, s, channels);
                    }
                })*
                _ => play.done.store(true, Ordering::Relaxed),
            }
        };
    }
    by_format!(
        I8 => i8, I16 => i16, I24 => cpal::I24, I32 => i32, I64 => i64,
        U8 => u8, U16 => u16, U24 => cpal::U24, U32 => u32, U64 => u64,
        F32 => f32, F64 => f64,
    );
}

/// The default audio output through cpal: decodes the WAV, resamples it to the device's rate and plays
/// it on every channel.
pub struct CpalOutput {
    stream: Option<cpal::Stream>,
    playback: Option<Arc<Playback>>,
    missing: Option<VoiceError>,
}

impl std::fmt::Debug for CpalOutput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CpalOutput")
            .field("missing", &self.missing)
            .field("playing", &self.stream.is_some())
            .finish_non_exhaustive()
    }
}

impl Default for CpalOutput {
    fn default() -> Self {
        CpalOutput::new()
    }
}

impl CpalOutput {
    /// An output on the default output device. Never fails: without a device,
    /// [`AudioOutput::unavailable`] and [`AudioOutput::play`] say `no audio output found (cpal: ...)`.
    /// The device is looked up again on every play.
    pub fn new() -> CpalOutput {
        CpalOutput {
            stream: None,
            playback: None,
            missing: probe_output().err(),
        }
    }
}

impl AudioOutput for CpalOutput {
    fn unavailable(&self) -> Option<VoiceError> {
        self.missing.clone()
    }

    fn play(&mut self, wav: &[u8]) -> Result<(), VoiceError> {
        self.stop();
        let clip = decode_wav(wav)?;
        let (device, config) = match probe_output() {
            Ok(found) => {
                self.missing = None;
                found
            }
            Err(e) => {
                self.missing = Some(e.clone());
                return Err(e);
            }
        };
        let channels = usize::from(config.channels());
        let mut samples = resample(&clip.samples, clip.sample_rate, config.sample_rate());
        // A tenth of a second of silence, so the device's last buffer of speech is heard before the
        // stream is closed.
        samples.resize(samples.len() + config.sample_rate() as usize / 10, 0.0);
        let playback = Arc::new(Playback {
            samples,
            pos: AtomicUsize::new(0),
            done: AtomicBool::new(false),
            error: Mutex::new(None),
        });
        let data_play = playback.clone();
        let err_play = playback.clone();
        let format = config.sample_format();
        let stream_config = config.config();
        let stream = guarded("opening the audio output", || {
            let stream = device
                .build_output_stream_raw(
                    stream_config,
                    format,
                    move |data: &mut cpal::Data, _: &cpal::OutputCallbackInfo| {
                        fill_data(&data_play, data, channels)
                    },
                    move |e: cpal::Error| {
                        let mut slot = lock(&err_play.error);
                        if slot.is_none() {
                            *slot = Some(e.to_string());
                        }
                    },
                    None,
                )
                .map_err(|e| format!("cannot open {device}: {e}"))?;
            stream
                .play()
                .map_err(|e| format!("cannot start {device}: {e}"))?;
            Ok(stream)
        })
        .map_err(VoiceError::Device)?;
        self.stream = Some(stream);
        self.playback = Some(playback);
        Ok(())
    }

    fn is_playing(&mut self) -> bool {
        let playing = self
            .playback
            .as_ref()
            .is_some_and(|p| !p.done.load(Ordering::Relaxed));
        if !playing {
            self.stream = None;
        }
        playing
    }

    fn stop(&mut self) {
        self.stream = None;
        if let Some(p) = &self.playback {
            p.done.store(true, Ordering::Relaxed);
        }
    }

    fn take_error(&mut self) -> Option<VoiceError> {
        let p = self.playback.as_ref()?;
        let e = lock(&p.error).take();
        e.map(VoiceError::Device)
    }
}
