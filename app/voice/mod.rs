//! Voice: push-to-talk dictation and reading replies aloud, without any UI toolkit (the chat panel calls it).
//!
//! - [`AudioInput`]: a microphone behind a trait — [`CpalInput`] natively (cpal's default input device),
//!   [`WebInput`] in the browser (`getUserMedia` + `MediaRecorder`), [`ClipInput`] for tests and files.
//! - [`PushToTalk`]: the button's state machine, polled from a frame loop without blocking: idle →
//!   recording (press) → transcribing (release: WAV encoded, [`spawn_transcribe`](crate::model::spawn_transcribe))
//!   → done(text) or failed(message); [`PushToTalk::status_text`] is the button's tooltip.
//! - [`Speaker`]: read-aloud (off by default): [`spawn_speech`](crate::model::spawn_speech), then playback
//!   through an [`AudioOutput`] — [`CpalOutput`] natively, [`WebOutput`] (an `<audio>` element) in the browser.
//! - [`encode_wav`] / [`decode_wav`] / [`transcription_wav`]: WAV in memory with hound.
//!
//! Nothing here panics on any input or without a sound card: every failure becomes a [`VoiceError`] or a
//! status text that says why.

mod ptt;
mod speaker;
mod wav;

#[cfg(not(target_arch = "wasm32"))]
mod native;
#[cfg(target_arch = "wasm32")]
mod web;

#[cfg(not(target_arch = "wasm32"))]
pub use native::{CpalInput, CpalOutput};
pub use ptt::{PttState, PushToTalk, DEFAULT_TRANSCRIBE_MODEL};
pub use speaker::{Speaker, SpeakerState, DEFAULT_SPEECH_MODEL, DEFAULT_VOICE, MAX_SPEECH_CHARS};
pub use wav::{decode_wav, encode_wav, resample, transcription_wav, TRANSCRIBE_SAMPLE_RATE};
#[cfg(target_arch = "wasm32")]
pub use web::{WebInput, WebOutput};

use std::fmt;
use std::task::Poll;

/// The longest recording kept by default, seconds (a minute of dictation; longer input is cut off there).
pub const DEFAULT_MAX_SECONDS: f64 = 60.0;

/// Why a voice operation failed; the message says what is wrong in words a user can act on.
#[derive(Debug, Clone, PartialEq)]
pub enum VoiceError {
    /// There is no microphone to record from; the detail names the backend (`cpal: ...`, `browser: ...`).
    NoMicrophone(String),
    /// There is no audio output to play on; the detail names the backend.
    NoSpeaker(String),
    /// The user or the browser refused access to the microphone.
    Denied(String),
    /// This platform or browser cannot capture or play audio the way this module needs.
    Unsupported(String),
    /// An audio device failed while opening, recording or playing.
    Device(String),
    /// The audio is not a WAV file this module can read (or could not be written).
    Wav(String),
    /// The recording is too short to transcribe.
    TooShort {
        /// How long it was, seconds.
        seconds: f64,
    },
    /// The recording holds only silence.
    Silent,
    /// Stop was asked for while nothing was being recorded.
    NotRecording,
}

impl fmt::Display for VoiceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VoiceError::NoMicrophone(d) => write!(f, "no microphone found ({d})"),
            VoiceError::NoSpeaker(d) => write!(f, "no audio output found ({d})"),
            VoiceError::Denied(d) => write!(f, "microphone access was denied ({d})"),
            VoiceError::Unsupported(d) => f.write_str(d),
            VoiceError::Device(d) => write!(f, "the audio device failed: {d}"),
            VoiceError::Wav(d) => write!(f, "the audio is not usable WAV: {d}"),
            VoiceError::TooShort { seconds } => write!(
                f,
                "the recording is too short ({seconds:.1} s): hold the button while you speak"
            ),
            VoiceError::Silent => {
                f.write_str("the recording is silent: check that the microphone is not muted")
            }
            VoiceError::NotRecording => f.write_str("nothing is being recorded"),
        }
    }
}

impl std::error::Error for VoiceError {}

/// A mono recording: samples in `-1.0..=1.0` at a sample rate. Devices deliver any format and channel
/// count; everything here is converted to this on arrival so the rest of the pipeline has one shape.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AudioClip {
    /// Mono samples, `-1.0..=1.0`.
    pub samples: Vec<f32>,
    /// Samples per second (the device's rate unless resampled).
    pub sample_rate: u32,
}

impl AudioClip {
    /// A clip from samples and a rate.
    pub fn new(samples: Vec<f32>, sample_rate: u32) -> AudioClip {
        AudioClip {
            samples,
            sample_rate,
        }
    }

    /// The length in seconds (0 for a rate of 0).
    pub fn seconds(&self) -> f64 {
        if self.sample_rate == 0 {
            0.0
        } else {
            self.samples.len() as f64 / f64::from(self.sample_rate)
        }
    }

    /// The largest absolute sample (non-finite samples count as 0).
    pub fn peak(&self) -> f32 {
        self.samples
            .iter()
            .filter(|s| s.is_finite())
            .fold(0.0f32, |m, s| m.max(s.abs()))
    }

    /// Keeps at most `seconds` from the start (for the recording limit).
    pub fn truncate_seconds(&mut self, seconds: f64) {
        let max = (seconds.max(0.0) * f64::from(self.sample_rate)) as usize;
        self.samples.truncate(max);
    }
}

/// The root mean square of a block of samples, `0.0..=1.0`: the level a meter shows.
pub fn rms(samples: &[f32]) -> f32 {
    if samples.is_empty() {
        return 0.0;
    }
    let sum: f64 = samples
        .iter()
        .filter(|s| s.is_finite())
        .map(|&s| f64::from(s.clamp(-1.0, 1.0)).powi(2))
        .sum();
    ((sum / samples.len() as f64).sqrt() as f32).clamp(0.0, 1.0)
}

/// A microphone (or anything that records like one). Implementations never block the caller for long and
/// never panic: a missing device shows in [`AudioInput::unavailable`] and in [`AudioInput::start`]'s error.
///
/// Stopping may take a moment on some platforms (the browser encodes and decodes the recording
/// asynchronously): [`AudioInput::stop`] then returns [`Poll::Pending`] and the caller polls
/// [`AudioInput::poll_stop`] on later frames.
pub trait AudioInput {
    /// Why this input cannot record at all right now (no device, no browser support), else `None`. Cheap:
    /// called every frame for the button's tooltip.
    fn unavailable(&self) -> Option<VoiceError> {
        None
    }

    /// Starts recording (discarding any earlier recording).
    fn start(&mut self) -> Result<(), VoiceError>;

    /// Stops recording and returns the recording, or `Pending` when it becomes available later through
    /// [`AudioInput::poll_stop`].
    fn stop(&mut self) -> Poll<Result<AudioClip, VoiceError>>;

    /// After a `Pending` stop: the recording once it is ready. Without a pending stop it reports
    /// [`VoiceError::NotRecording`].
    fn poll_stop(&mut self) -> Poll<Result<AudioClip, VoiceError>> {
        Poll::Ready(Err(VoiceError::NotRecording))
    }

    /// Stops recording and throws the recording away.
    fn cancel(&mut self);

    /// The current input level, `0.0..=1.0` (root mean square of the latest block), for a meter.
    fn level(&self) -> f32;

    /// How many seconds have been recorded so far (0 when not recording).
    fn seconds(&self) -> f64;

    /// An error that happened while recording (the device went away, permission was refused late),
    /// handed out once.
    fn take_error(&mut self) -> Option<VoiceError> {
        None
    }
}

/// An [`AudioInput`] that "records" a given clip: the whole clip is there as soon as recording starts.
/// For tests and for dictating from a WAV file (`ClipInput::from_wav`) without a microphone.
#[derive(Debug, Clone, Default)]
pub struct ClipInput {
    clip: AudioClip,
    recording: bool,
    /// How often [`AudioInput::start`] was called.
    pub starts: usize,
}

impl ClipInput {
    /// An input that delivers `clip` on every recording.
    pub fn new(clip: AudioClip) -> ClipInput {
        ClipInput {
            clip,
            recording: false,
            starts: 0,
        }
    }

    /// An input that delivers the audio of a WAV file (any channel count and sample format).
    pub fn from_wav(bytes: &[u8]) -> Result<ClipInput, VoiceError> {
        Ok(ClipInput::new(decode_wav(bytes)?))
    }
}

impl AudioInput for ClipInput {
    fn start(&mut self) -> Result<(), VoiceError> {
        self.recording = true;
        self.starts += 1;
        Ok(())
    }

    fn stop(&mut self) -> Poll<Result<AudioClip, VoiceError>> {
        if !self.recording {
            return Poll::Ready(Err(VoiceError::NotRecording));
        }
        self.recording = false;
        Poll::Ready(Ok(self.clip.clone()))
    }

    fn cancel(&mut self) {
        self.recording = false;
    }

    fn level(&self) -> f32 {
        if self.recording {
            rms(&self.clip.samples)
        } else {
            0.0
        }
    }

    fn seconds(&self) -> f64 {
        if self.recording {
            self.clip.seconds()
        } else {
            0.0
        }
    }
}

/// Plays WAV audio (an output device, or anything that plays like one). Never panics; a missing device
/// shows in [`AudioOutput::unavailable`] and in [`AudioOutput::play`]'s error.
pub trait AudioOutput {
    /// Why this output cannot play at all right now, else `None`.
    fn unavailable(&self) -> Option<VoiceError> {
        None
    }

    /// Starts playing a WAV file (stopping whatever played before). Returns once playback has started.
    fn play(&mut self, wav: &[u8]) -> Result<(), VoiceError>;

    /// Whether audio is still playing.
    fn is_playing(&mut self) -> bool;

    /// Stops playback now.
    fn stop(&mut self);

    /// An error that happened during playback, handed out once.
    fn take_error(&mut self) -> Option<VoiceError> {
        None
    }
}

/// The platform's microphone: [`CpalInput`] natively, [`WebInput`] in the browser; recordings are cut off
/// at `max_seconds`.
pub fn default_input(max_seconds: f64) -> Box<dyn AudioInput> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        Box::new(CpalInput::new(max_seconds))
    }
    #[cfg(target_arch = "wasm32")]
    {
        Box::new(WebInput::new(max_seconds))
    }
}

/// The platform's audio output: [`CpalOutput`] natively, [`WebOutput`] in the browser.
pub fn default_output() -> Box<dyn AudioOutput> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        Box::new(CpalOutput::new())
    }
    #[cfg(target_arch = "wasm32")]
    {
        Box::new(WebOutput::new())
    }
}

/// Why `what` (voice input, read-aloud) cannot use `provider`, else `None`: no model server configured, or a
/// replay recording (which has no audio). Shared by [`PushToTalk`] and [`Speaker`].
pub(crate) fn server_unavailable(
    provider: Option<&crate::model::Provider>,
    what: &str,
) -> Option<String> {
    match provider {
        None => Some(
            "no model server configured: set a base URL and model in the model settings".into(),
        ),
        Some(crate::model::Provider::Replay(_)) => Some(format!(
            "{what} needs a model server: a replay recording has no audio"
        )),
        Some(_) => None,
    }
}
