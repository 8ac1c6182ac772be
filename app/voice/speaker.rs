//! Read-aloud: a reply's text to speech on the model server, then played on the audio output.

use super::AudioOutput;
use crate::model::{spawn_speech, Call, ModelError, Provider, Wake};
use std::sync::Arc;

/// The speech model asked for unless the app sets another (OpenAI's name).
pub const DEFAULT_SPEECH_MODEL: &str = "tts-1";
/// The voice asked for unless the app sets another (one of OpenAI's voices).
pub const DEFAULT_VOICE: &str = "alloy";
/// The most characters sent for one reading (OpenAI's speech endpoint accepts 4096); longer text is cut
/// at a word boundary before this.
pub const MAX_SPEECH_CHARS: usize = 4096;

/// Where read-aloud is, as the UI sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum SpeakerState {
    /// Read-aloud is switched off (the default).
    Off,
    /// On, nothing to read.
    Idle,
    /// The model server is turning the text into speech.
    Synthesizing,
    /// The audio is playing.
    Playing,
    /// It did not work; the message says why.
    Failed(String),
}

enum State {
    Idle,
    Synthesizing(Call<Vec<u8>>),
    Playing,
    Failed(String),
}

/// Reads replies aloud: [`Speaker::speak`] asks the model server for speech (WAV) in the background,
/// [`Speaker::poll`] (every frame) starts playback when the audio arrives and notices when it ends.
/// Off by default ([`Speaker::set_enabled`]); failures end up as text in [`Speaker::status_text`], never
/// as a panic.
pub struct Speaker {
    output: Box<dyn AudioOutput>,
    provider: Option<Arc<Provider>>,
    enabled: bool,
    model: String,
    voice: String,
    wake: Option<Wake>,
    state: State,
}

impl std::fmt::Debug for Speaker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Speaker")
            .field("state", &self.state())
            .field("model", &self.model)
            .field("voice", &self.voice)
            .finish_non_exhaustive()
    }
}

impl Speaker {
    /// A speaker playing on `output` with speech from `provider` (`None`: no model server configured),
    /// switched off, model [`DEFAULT_SPEECH_MODEL`], voice [`DEFAULT_VOICE`].
    pub fn new(output: Box<dyn AudioOutput>, provider: Option<Arc<Provider>>) -> Speaker {
        Speaker {
            output,
            provider,
            enabled: false,
            model: DEFAULT_SPEECH_MODEL.to_string(),
            voice: DEFAULT_VOICE.to_string(),
            wake: None,
            state: State::Idle,
        }
    }

    /// A speaker on the platform's audio output ([`super::default_output`]).
    pub fn with_default_output(provider: Option<Arc<Provider>>) -> Speaker {
        Speaker::new(super::default_output(), provider)
    }

    /// Switches read-aloud on or off; switching off stops what is playing.
    pub fn set_enabled(&mut self, on: bool) {
        if !on {
            self.stop();
        }
        self.enabled = on;
    }

    /// Whether read-aloud is on.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Sets the model server (`None`: none configured).
    pub fn set_provider(&mut self, provider: Option<Arc<Provider>>) {
        self.provider = provider;
    }

    /// Sets the speech model's name (blank: [`DEFAULT_SPEECH_MODEL`]).
    pub fn set_model(&mut self, model: &str) {
        let m = model.trim();
        self.model = if m.is_empty() {
            DEFAULT_SPEECH_MODEL
        } else {
            m
        }
        .to_string();
    }

    /// Sets the voice (blank: [`DEFAULT_VOICE`]).
    pub fn set_voice(&mut self, voice: &str) {
        let v = voice.trim();
        self.voice = if v.is_empty() { DEFAULT_VOICE } else { v }.to_string();
    }

    /// Sets the callback that asks the UI to repaint when the speech arrives.
    pub fn set_wake(&mut self, wake: Option<Wake>) {
        self.wake = wake;
    }

    /// Why reading aloud cannot work now, else `None`: no model server, a replay provider, or the
    /// output's own reason (no audio output).
    pub fn unavailable(&self) -> Option<String> {
        super::server_unavailable(self.provider.as_deref(), "read-aloud")
            .or_else(|| self.output.unavailable().map(|e| e.to_string()))
    }

    /// Where read-aloud is now.
    pub fn state(&self) -> SpeakerState {
        if !self.enabled {
            return SpeakerState::Off;
        }
        match &self.state {
            State::Idle => SpeakerState::Idle,
            State::Synthesizing(_) => SpeakerState::Synthesizing,
            State::Playing => SpeakerState::Playing,
            State::Failed(m) => SpeakerState::Failed(m.clone()),
        }
    }

    /// Whether speech is being made or played: the UI should keep polling.
    pub fn is_busy(&self) -> bool {
        matches!(self.state, State::Synthesizing(_) | State::Playing)
    }

    /// Reads `text` aloud (stopping any reading under way). Returns whether a reading started: not when
    /// read-aloud is off or the text is blank; when it cannot work (no server, no output) the state is
    /// `Failed` with the reason. Text past [`MAX_SPEECH_CHARS`] is left out.
    pub fn speak(&mut self, text: &str) -> bool {
        if !self.enabled {
            return false;
        }
        self.stop();
        let text = text.trim();
        if text.is_empty() {
            return false;
        }
        if let Some(why) = self.unavailable() {
            self.state = State::Failed(format!("cannot read aloud: {why}"));
            return false;
        }
        let Some(provider) = self.provider.clone() else {
            return false;
        };
        let text = limit_chars(text, MAX_SPEECH_CHARS);
        let call = spawn_speech(provider, text, &self.voice, &self.model, self.wake.clone());
        self.state = State::Synthesizing(call);
        true
    }

    /// Stops reading: abandons the speech request, stops playback.
    pub fn stop(&mut self) {
        match &self.state {
            State::Synthesizing(call) => call.cancel(),
            State::Playing => self.output.stop(),
            _ => {}
        }
        self.state = State::Idle;
    }

    /// Advances without blocking; call it every frame while [`Speaker::is_busy`]. Starts playback when
    /// the audio arrives and goes back to idle when it ends.
    pub fn poll(&mut self) {
        match &mut self.state {
            State::Synthesizing(call) => {
                if let Some(result) = call.result() {
                    self.state = match result {
                        Ok(wav) => match self.output.play(&wav) {
                            Ok(()) => State::Playing,
                            Err(e) => State::Failed(format!("cannot play the speech: {e}")),
                        },
                        Err(ModelError::Cancelled) => State::Idle,
                        Err(e) => State::Failed(format!("speech failed: {e}")),
                    };
                }
            }
            State::Playing => {
                if let Some(e) = self.output.take_error() {
                    self.output.stop();
                    self.state = State::Failed(format!("playback failed: {e}"));
                } else if !self.output.is_playing() {
                    self.state = State::Idle;
                }
            }
            State::Idle | State::Failed(_) => {}
        }
    }

    /// A line for the read-aloud switch's tooltip: off, ready, speaking, or why it failed.
    pub fn status_text(&self) -> String {
        if !self.enabled {
            return "read-aloud is off".to_string();
        }
        match &self.state {
            State::Idle => match self.unavailable() {
                Some(why) => format!("read-aloud unavailable: {why}"),
                None => format!("read-aloud on ({} voice, {})", self.voice, self.model),
            },
            State::Synthesizing(_) => "making speech…".to_string(),
            State::Playing => "reading aloud…".to_string(),
            State::Failed(m) => m.clone(),
        }
    }

    /// Forgets a failure (back to idle).
    pub fn clear(&mut self) {
        if let State::Failed(_) = self.state {
            self.state = State::Idle;
        }
    }
}

impl Drop for Speaker {
    fn drop(&mut self) {
        self.stop();
    }
}

/// At most `n` characters, cut at the last whitespace before the limit when there is one.
fn limit_chars(text: &str, n: usize) -> &str {
    match text.char_indices().nth(n) {
        None => text,
        Some((end, _)) => {
            let head = &text[..end];
            match head.rfind(char::is_whitespace) {
                Some(ws) if ws > 0 => head[..ws].trim_end(),
                _ => head,
            }
        }
    }
}
