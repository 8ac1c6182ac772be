//! The push-to-talk button's state machine: press to record, release to transcribe, poll every frame.

use super::{transcription_wav, AudioInput, VoiceError, DEFAULT_MAX_SECONDS};
use crate::model::{spawn_transcribe, Call, ModelError, Provider, Wake};
use std::sync::Arc;
use std::task::Poll;

/// The transcription model asked for unless the app sets another (OpenAI's name; local servers such as
/// faster-whisper-server or LocalAI accept their own names).
pub const DEFAULT_TRANSCRIBE_MODEL: &str = "whisper-1";

/// Recordings shorter than this are not sent (a click rather than a press).
const MIN_SECONDS: f64 = 0.25;

/// Where the push-to-talk button is, as the UI sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum PttState {
    /// Nothing going on; press to record (see [`PushToTalk::unavailable`] for whether that can work).
    Idle,
    /// Recording from the microphone.
    Recording,
    /// Released; the input is still handing over the recording (the browser encodes it first).
    Finishing,
    /// The recording is with the model server.
    Transcribing,
    /// The transcription arrived (also handed out once by [`PushToTalk::poll`]).
    Done(String),
    /// It did not work; the message says why.
    Failed(String),
}

/// The internal state, holding the running call.
enum State {
    Idle,
    Recording,
    Finishing,
    Transcribing(Call<String>),
    Done(String),
    Failed(String),
}

/// Push-to-talk dictation, driven from a UI frame loop without ever blocking it: [`PushToTalk::press`]
/// starts recording, [`PushToTalk::release`] encodes the recording as WAV and starts a transcription on
/// the model server, and [`PushToTalk::poll`] (call it every frame) advances the machine and hands out the
/// text once. Recording stops by itself at the length limit. [`PushToTalk::status_text`] is the button's
/// tooltip and says why the button cannot work when it cannot.
pub struct PushToTalk {
    input: Box<dyn AudioInput>,
    provider: Option<Arc<Provider>>,
    model: String,
    max_seconds: f64,
    wake: Option<Wake>,
    state: State,
    /// The text of a finished transcription not yet handed out by `poll`.
    fresh: Option<String>,
    /// The length of the recording being transcribed, seconds.
    recorded: f64,
    /// Whether the last recording was stopped by the length limit.
    hit_limit: bool,
}

impl std::fmt::Debug for PushToTalk {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PushToTalk")
            .field("state", &self.state())
            .field("model", &self.model)
            .field("max_seconds", &self.max_seconds)
            .finish_non_exhaustive()
    }
}

impl PushToTalk {
    /// A push-to-talk machine recording from `input` and transcribing with `provider` (`None`: no model
    /// server configured yet; the button then says so). Model [`DEFAULT_TRANSCRIBE_MODEL`], limit
    /// [`DEFAULT_MAX_SECONDS`].
    pub fn new(input: Box<dyn AudioInput>, provider: Option<Arc<Provider>>) -> PushToTalk {
        PushToTalk {
            input,
            provider,
            model: DEFAULT_TRANSCRIBE_MODEL.to_string(),
            max_seconds: DEFAULT_MAX_SECONDS,
            wake: None,
            state: State::Idle,
            fresh: None,
            recorded: 0.0,
            hit_limit: false,
        }
    }

    /// Push-to-talk on the platform's microphone ([`super::default_input`]).
    pub fn with_default_input(provider: Option<Arc<Provider>>) -> PushToTalk {
        PushToTalk::new(super::default_input(DEFAULT_MAX_SECONDS), provider)
    }

    /// Sets the model server (`None`: none configured). A transcription already running keeps its server.
    pub fn set_provider(&mut self, provider: Option<Arc<Provider>>) {
        self.provider = provider;
    }

    /// Sets the transcription model's name (blank: [`DEFAULT_TRANSCRIBE_MODEL`]).
    pub fn set_model(&mut self, model: &str) {
        let m = model.trim();
        self.model = if m.is_empty() {
            DEFAULT_TRANSCRIBE_MODEL.to_string()
        } else {
            m.to_string()
        };
    }

    /// The transcription model's name.
    pub fn model(&self) -> &str {
        &self.model
    }

    /// Sets the longest recording in seconds (at least 1 s); recording stops by itself there.
    pub fn set_max_seconds(&mut self, seconds: f64) {
        self.max_seconds = if seconds.is_finite() {
            seconds.max(1.0)
        } else {
            DEFAULT_MAX_SECONDS
        };
    }

    /// Sets the callback that asks the UI to repaint when a transcription finishes (for egui:
    /// `move || ctx.request_repaint()`); while recording, the UI should repaint anyway (see
    /// [`PushToTalk::is_busy`]) for the timer and the level meter.
    pub fn set_wake(&mut self, wake: Option<Wake>) {
        self.wake = wake;
    }

    /// Why pressing the button cannot work now, else `None`: no model server configured, a replay
    /// provider (no audio), or the input's own reason (no microphone, no browser support).
    pub fn unavailable(&self) -> Option<String> {
        super::server_unavailable(self.provider.as_deref(), "voice input")
            .or_else(|| self.input.unavailable().map(|e| e.to_string()))
    }

    /// Where the machine is now.
    pub fn state(&self) -> PttState {
        match &self.state {
            State::Idle => PttState::Idle,
            State::Recording => PttState::Recording,
            State::Finishing => PttState::Finishing,
            State::Transcribing(_) => PttState::Transcribing,
            State::Done(t) => PttState::Done(t.clone()),
            State::Failed(m) => PttState::Failed(m.clone()),
        }
    }

    /// Whether recording is going on now.
    pub fn is_recording(&self) -> bool {
        matches!(self.state, State::Recording)
    }

    /// Whether something is under way (recording, finishing, transcribing): the UI should keep polling
    /// and repainting.
    pub fn is_busy(&self) -> bool {
        matches!(
            self.state,
            State::Recording | State::Finishing | State::Transcribing(_)
        )
    }

    /// Seconds recorded so far while recording; the recording's length while finishing or transcribing.
    pub fn seconds(&self) -> f64 {
        match self.state {
            State::Recording => self.input.seconds(),
            State::Finishing | State::Transcribing(_) => self.recorded,
            _ => 0.0,
        }
    }

    /// The input level `0.0..=1.0` while recording (0 otherwise), for a meter.
    pub fn level(&self) -> f32 {
        if self.is_recording() {
            self.input.level().clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// The button was pressed: starts recording. Returns whether recording started; when it did not (no
    /// model server, no microphone) the machine is in `Failed` with the reason. Ignored (false) while a
    /// recording is finishing or being transcribed, and while already recording.
    pub fn press(&mut self) -> bool {
        match self.state {
            State::Recording | State::Finishing | State::Transcribing(_) => return false,
            State::Idle | State::Done(_) | State::Failed(_) => {}
        }
        self.fresh = None;
        self.hit_limit = false;
        self.recorded = 0.0;
        if let Some(why) = self.unavailable() {
            self.state = State::Failed(format!("voice input unavailable: {why}"));
            return false;
        }
        match self.input.start() {
            Ok(()) => {
                self.state = State::Recording;
                true
            }
            Err(e) => {
                self.state = State::Failed(format!("cannot record: {e}"));
                false
            }
        }
    }

    /// The button was released: stops recording and sends the recording for transcription. Does nothing
    /// unless recording.
    pub fn release(&mut self) {
        if !self.is_recording() {
            return;
        }
        self.stop_input();
    }

    /// Press when not recording, release when recording (for a click-to-start, click-to-stop button).
    pub fn toggle(&mut self) {
        if self.is_recording() {
            self.release();
        } else {
            self.press();
        }
    }

    /// Cancels whatever is under way (the recording is thrown away, a transcription is abandoned) and
    /// goes back to idle.
    pub fn cancel(&mut self) {
        match &self.state {
            State::Recording | State::Finishing => self.input.cancel(),
            State::Transcribing(call) => call.cancel(),
            _ => {}
        }
        self.state = State::Idle;
        self.fresh = None;
    }

    /// Forgets a finished result or failure (back to idle); does nothing while busy.
    pub fn clear(&mut self) {
        if !self.is_busy() {
            self.state = State::Idle;
            self.fresh = None;
        }
    }

    /// Advances the machine without blocking; call it every frame. Returns the transcribed text once, on
    /// the frame it arrives (it stays visible as [`PttState::Done`] afterwards).
    pub fn poll(&mut self) -> Option<String> {
        match &mut self.state {
            State::Recording => {
                if let Some(e) = self.input.take_error() {
                    self.input.cancel();
                    self.state = State::Failed(format!("recording failed: {e}"));
                } else if self.input.seconds() >= self.max_seconds {
                    self.hit_limit = true;
                    self.stop_input();
                }
            }
            State::Finishing => {
                let stopped = self.input.poll_stop();
                self.after_stop(stopped);
            }
            State::Transcribing(call) => {
                if let Some(result) = call.result() {
                    self.state = match result {
                        Ok(text) if text.trim().is_empty() => State::Failed(
                            "nothing was understood: the transcription is empty".into(),
                        ),
                        Ok(text) => {
                            let text = text.trim().to_string();
                            self.fresh = Some(text.clone());
                            State::Done(text)
                        }
                        Err(ModelError::Cancelled) => State::Idle,
                        Err(e) => State::Failed(format!("transcription failed: {e}")),
                    };
                }
            }
            State::Idle | State::Done(_) | State::Failed(_) => {}
        }
        self.fresh.take()
    }

    /// Stops the input (remembering how long it recorded) and goes on from there.
    fn stop_input(&mut self) {
        self.recorded = self.input.seconds().min(self.max_seconds);
        let stopped = self.input.stop();
        self.after_stop(stopped);
    }

    /// Goes on from a stop: waits for a pending recording, or checks it and starts the transcription.
    fn after_stop(&mut self, stopped: Poll<Result<super::AudioClip, VoiceError>>) {
        let mut clip = match stopped {
            Poll::Pending => {
                self.state = State::Finishing;
                return;
            }
            Poll::Ready(Err(e)) => {
                self.state = State::Failed(format!("recording failed: {e}"));
                return;
            }
            Poll::Ready(Ok(clip)) => clip,
        };
        clip.truncate_seconds(self.max_seconds);
        self.recorded = clip.seconds();
        if self.recorded < MIN_SECONDS {
            self.state = State::Failed(
                VoiceError::TooShort {
                    seconds: self.recorded,
                }
                .to_string(),
            );
            return;
        }
        if clip.peak() <= 1e-4 {
            self.state = State::Failed(VoiceError::Silent.to_string());
            return;
        }
        let Some(provider) = self.provider.clone() else {
            self.state = State::Failed(
                "no model server configured: set a base URL and model in the model settings".into(),
            );
            return;
        };
        match transcription_wav(&clip) {
            Ok(wav) => {
                let call = spawn_transcribe(provider, wav, &self.model, self.wake.clone());
                self.state = State::Transcribing(call);
            }
            Err(e) => self.state = State::Failed(format!("cannot encode the recording: {e}")),
        }
    }

    /// The button's tooltip: `push to talk: hold to speak`, `recording 3.2 s`, `transcribing…`, the text
    /// heard, or why it failed or cannot work (no microphone, no model server, the server's message).
    pub fn status_text(&self) -> String {
        match &self.state {
            State::Idle => match self.unavailable() {
                Some(why) => format!("voice input unavailable: {why}"),
                None => format!(
                    "push to talk: hold to speak (up to {:.0} s), release to transcribe with {}",
                    self.max_seconds, self.model
                ),
            },
            State::Recording => format!("recording {:.1} s", self.input.seconds()),
            State::Finishing => "finishing the recording…".to_string(),
            State::Transcribing(_) if self.hit_limit => format!(
                "transcribing… (recording stopped at the {:.0} s limit)",
                self.max_seconds
            ),
            State::Transcribing(_) => "transcribing…".to_string(),
            State::Done(text) => format!("heard: {}", short(text, 80)),
            State::Failed(m) => m.clone(),
        }
    }
}

impl Drop for PushToTalk {
    fn drop(&mut self) {
        if matches!(self.state, State::Recording | State::Finishing) {
            self.input.cancel();
        }
    }
}

/// At most `n` characters, with an ellipsis when cut.
fn short(text: &str, n: usize) -> String {
    let mut chars = text.chars();
    let head: String = chars.by_ref().take(n).collect();
    if chars.next().is_some() {
        format!("{head}…")
    } else {
        head
    }
}
