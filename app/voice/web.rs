//! Voice in the browser (cpal has no microphone on the web): capture with `getUserMedia` + `MediaRecorder`,
//! the recording decoded back to samples with Web Audio's `decodeAudioData` (so the upload is the same
//! 16-bit WAV as natively), a level meter from an `AnalyserNode`, and playback through an `<audio>` element
//! on a blob URL. Every browser step is asynchronous: nothing here blocks the frame loop, results arrive on
//! later polls.

use super::{rms, AudioClip, AudioInput, AudioOutput, VoiceError};
use js_sys::{Array, ArrayBuffer, Promise, Reflect, Uint8Array};
use std::cell::RefCell;
use std::rc::Rc;
use std::task::Poll;
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_futures::{spawn_local, JsFuture};
use web_sys::{
    AnalyserNode, AudioBuffer, AudioContext, Blob, BlobEvent, BlobPropertyBag, HtmlAudioElement,
    MediaRecorder, MediaStream, MediaStreamAudioSourceNode, MediaStreamConstraints,
    MediaStreamTrack, Url,
};

/// A JavaScript error as `Name: message`.
fn js_message(v: &JsValue) -> String {
    let get = |k: &str| {
        Reflect::get(v, &JsValue::from_str(k))
            .ok()
            .and_then(|x| x.as_string())
    };
    match (get("name"), get("message")) {
        (Some(n), Some(m)) if !m.is_empty() => format!("{n}: {m}"),
        (Some(n), _) => n,
        (None, Some(m)) => m,
        _ => v.as_string().unwrap_or_else(|| format!("{v:?}")),
    }
}

/// The name of a JavaScript error (`NotAllowedError`), or "".
fn js_name(v: &JsValue) -> String {
    Reflect::get(v, &JsValue::from_str("name"))
        .ok()
        .and_then(|x| x.as_string())
        .unwrap_or_default()
}

/// What a failed `getUserMedia` means.
fn media_error(e: &JsValue) -> VoiceError {
    let msg = js_message(e);
    match js_name(e).as_str() {
        "NotAllowedError" | "SecurityError" => VoiceError::Denied(format!("browser: {msg}")),
        "NotFoundError" | "OverconstrainedError" => {
            VoiceError::NoMicrophone(format!("browser: {msg}"))
        }
        "NotReadableError" | "AbortError" => VoiceError::Device(format!(
            "the microphone is busy or failed (another program may be using it): {msg}"
        )),
        _ => VoiceError::Device(format!("getUserMedia failed: {msg}")),
    }
}

/// Why this browser cannot capture at all, if so.
fn capture_unsupported() -> Option<VoiceError> {
    let unavailable = |why: &str| {
        Some(VoiceError::Unsupported(format!(
            "browser capture is unavailable: {why}"
        )))
    };
    let Some(window) = web_sys::window() else {
        return unavailable("there is no window (the app runs in a worker)");
    };
    let devices = Reflect::get(&window.navigator(), &JsValue::from_str("mediaDevices"))
        .unwrap_or(JsValue::UNDEFINED);
    if devices.is_undefined() || devices.is_null() {
        return unavailable(
            "navigator.mediaDevices is missing (the page must be served over HTTPS or from localhost)",
        );
    }
    for (global, what) in [
        ("MediaRecorder", "MediaRecorder"),
        ("AudioContext", "Web Audio"),
    ] {
        if !Reflect::has(&window, &JsValue::from_str(global)).unwrap_or(false) {
            return unavailable(&format!("this browser has no {what}"));
        }
    }
    None
}

fn now_ms() -> f64 {
    js_sys::Date::now()
}

fn stop_tracks(stream: &MediaStream) {
    for t in stream.get_tracks().iter() {
        if let Ok(track) = t.dyn_into::<MediaStreamTrack>() {
            track.stop();
        }
    }
}

enum Phase {
    Idle,
    /// Waiting for `getUserMedia` (the browser may be asking the user).
    Requesting,
    Recording,
    /// The recorder was stopped; its data is being decoded.
    Stopping,
    Stopped(Result<AudioClip, VoiceError>),
    Failed(VoiceError),
}

struct Inner {
    phase: Phase,
    /// Bumped on every start and cancel, so late async results of an abandoned recording are ignored.
    generation: u64,
    started_ms: f64,
    stream: Option<MediaStream>,
    recorder: Option<MediaRecorder>,
    /// Resolves with the recorder's one `dataavailable` event (rejects on its `error` event).
    data: Option<Promise>,
    ctx: Option<AudioContext>,
    source: Option<MediaStreamAudioSourceNode>,
    analyser: Option<AnalyserNode>,
}

impl Inner {
    /// Lets go of the microphone and the audio graph.
    fn release(&mut self) {
        if let Some(s) = self.stream.take() {
            stop_tracks(&s);
        }
        self.recorder = None;
        self.data = None;
        if let Some(src) = self.source.take() {
            let _ = src.disconnect();
        }
        self.analyser = None;
        if let Some(ctx) = self.ctx.take() {
            let _ = ctx.close();
        }
    }

    /// Starts the recorder and the level meter on a granted stream.
    fn begin(&mut self, stream: MediaStream) -> Result<(), VoiceError> {
        let recorder = MediaRecorder::new_with_media_stream(&stream).map_err(|e| {
            VoiceError::Unsupported(format!(
                "browser capture is unavailable: MediaRecorder refused the stream ({})",
                js_message(&e)
            ))
        })?;
        let data = Promise::new(&mut |resolve, reject| {
            recorder.set_ondataavailable(Some(&resolve));
            recorder.set_onerror(Some(&reject));
        });
        recorder.start().map_err(|e| {
            VoiceError::Device(format!("the recorder did not start: {}", js_message(&e)))
        })?;
        if let Some(ctx) = &self.ctx {
            let _ = ctx.resume();
            if let (Ok(src), Ok(an)) = (
                ctx.create_media_stream_source(&stream),
                ctx.create_analyser(),
            ) {
                an.set_fft_size(2048);
                if src.connect_with_audio_node(&an).is_ok() {
                    self.source = Some(src);
                    self.analyser = Some(an);
                }
            }
        }
        self.stream = Some(stream);
        self.recorder = Some(recorder);
        self.data = Some(data);
        Ok(())
    }
}

/// The recorder's data decoded to a mono clip at the audio context's rate.
async fn finish(data: Option<Promise>, ctx: Option<AudioContext>) -> Result<AudioClip, VoiceError> {
    let data = data.ok_or_else(|| VoiceError::Device("the recorder was not running".into()))?;
    let event = JsFuture::from(data)
        .await
        .map_err(|e| VoiceError::Device(format!("the recorder failed: {}", js_message(&e))))?;
    let blob = event
        .dyn_into::<BlobEvent>()
        .ok()
        .and_then(|e| e.data())
        .ok_or_else(|| VoiceError::Device("the recorder delivered no data".into()))?;
    if blob.size() <= 0.0 {
        return Err(VoiceError::TooShort { seconds: 0.0 });
    }
    let mime = blob.type_();
    let bytes = JsFuture::from(blob.array_buffer()).await.map_err(|e| {
        VoiceError::Device(format!("cannot read the recording: {}", js_message(&e)))
    })?;
    let bytes: ArrayBuffer = bytes
        .dyn_into()
        .map_err(|_| VoiceError::Device("the recording is not an ArrayBuffer".into()))?;
    let ctx = ctx.ok_or_else(|| VoiceError::Device("the audio context is gone".into()))?;
    let decoding = ctx
        .decode_audio_data(&bytes)
        .map_err(|e| VoiceError::Wav(format!("cannot decode the recording: {}", js_message(&e))))?;
    let decoded = JsFuture::from(decoding).await.map_err(|e| {
        VoiceError::Wav(format!(
            "the browser cannot decode its own recording ({mime}): {}",
            js_message(&e)
        ))
    })?;
    let audio: AudioBuffer = decoded
        .dyn_into()
        .map_err(|_| VoiceError::Wav("the decoded recording is not an AudioBuffer".into()))?;
    let channels = audio.number_of_channels().max(1);
    let mut mono = vec![0.0f32; audio.length() as usize];
    for c in 0..channels {
        if let Ok(samples) = audio.get_channel_data(c) {
            for (m, s) in mono.iter_mut().zip(samples) {
                *m += if s.is_finite() { s } else { 0.0 } / channels as f32;
            }
        }
    }
    for m in &mut mono {
        *m = m.clamp(-1.0, 1.0);
    }
    Ok(AudioClip::new(mono, audio.sample_rate().max(0.0) as u32))
}

/// The browser's microphone: `getUserMedia` (the browser asks the user the first time), recorded with
/// `MediaRecorder`, decoded back to samples when stopped. [`AudioInput::start`] returns at once; a
/// refused permission or a missing device arrives a moment later through [`AudioInput::take_error`].
/// Stopping returns `Pending` until the recording is decoded.
pub struct WebInput {
    max_seconds: f64,
    inner: Rc<RefCell<Inner>>,
}

impl std::fmt::Debug for WebInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebInput")
            .field("max_seconds", &self.max_seconds)
            .finish_non_exhaustive()
    }
}

impl WebInput {
    /// A browser microphone input; the time shown stops counting at `max_seconds` (push-to-talk stops
    /// the recording there).
    pub fn new(max_seconds: f64) -> WebInput {
        WebInput {
            max_seconds: if max_seconds.is_finite() && max_seconds > 0.0 {
                max_seconds
            } else {
                super::DEFAULT_MAX_SECONDS
            },
            inner: Rc::new(RefCell::new(Inner {
                phase: Phase::Idle,
                generation: 0,
                started_ms: 0.0,
                stream: None,
                recorder: None,
                data: None,
                ctx: None,
                source: None,
                analyser: None,
            })),
        }
    }
}

impl AudioInput for WebInput {
    fn unavailable(&self) -> Option<VoiceError> {
        capture_unsupported()
    }

    fn start(&mut self) -> Result<(), VoiceError> {
        if let Some(e) = capture_unsupported() {
            return Err(e);
        }
        let window = web_sys::window()
            .ok_or_else(|| VoiceError::Unsupported("browser capture is unavailable".into()))?;
        let devices = window.navigator().media_devices().map_err(|e| {
            VoiceError::Unsupported(format!(
                "browser capture is unavailable: {}",
                js_message(&e)
            ))
        })?;
        let mut inner = self.inner.borrow_mut();
        inner.release();
        inner.generation += 1;
        let generation = inner.generation;
        // Made now, inside the user's press, so the browser lets it run.
        let ctx = AudioContext::new().map_err(|e| {
            VoiceError::Unsupported(format!(
                "browser capture is unavailable: no AudioContext ({})",
                js_message(&e)
            ))
        })?;
        let constraints = MediaStreamConstraints::new();
        constraints.set_audio(&JsValue::TRUE);
        let request = match devices.get_user_media_with_constraints(&constraints) {
            Ok(p) => p,
            Err(e) => {
                let _ = ctx.close();
                return Err(media_error(&e));
            }
        };
        inner.ctx = Some(ctx);
        inner.phase = Phase::Requesting;
        inner.started_ms = now_ms();
        drop(inner);
        let shared = self.inner.clone();
        spawn_local(async move {
            let granted = JsFuture::from(request).await;
            let mut inner = shared.borrow_mut();
            let stream = granted.and_then(|v| v.dyn_into::<MediaStream>());
            if inner.generation != generation {
                if let Ok(s) = &stream {
                    stop_tracks(s);
                }
                return;
            }
            match stream {
                Err(e) => {
                    inner.release();
                    inner.phase = Phase::Failed(media_error(&e));
                }
                Ok(stream) => match inner.begin(stream) {
                    Ok(()) => {
                        inner.phase = Phase::Recording;
                        inner.started_ms = now_ms();
                    }
                    Err(e) => {
                        inner.release();
                        inner.phase = Phase::Failed(e);
                    }
                },
            }
        });
        Ok(())
    }

    fn stop(&mut self) -> Poll<Result<AudioClip, VoiceError>> {
        let mut inner = self.inner.borrow_mut();
        match std::mem::replace(&mut inner.phase, Phase::Idle) {
            Phase::Idle => Poll::Ready(Err(VoiceError::NotRecording)),
            Phase::Requesting => {
                inner.generation += 1;
                inner.release();
                Poll::Ready(Err(VoiceError::Unsupported(
                    "the browser had not opened the microphone yet (allow it when asked, then press again)"
                        .into(),
                )))
            }
            Phase::Recording => {
                inner.phase = Phase::Stopping;
                let generation = inner.generation;
                if let Some(r) = &inner.recorder {
                    let _ = r.stop();
                }
                let data = inner.data.take();
                let ctx = inner.ctx.clone();
                drop(inner);
                let shared = self.inner.clone();
                spawn_local(async move {
                    let result = finish(data, ctx).await;
                    let mut inner = shared.borrow_mut();
                    if inner.generation == generation {
                        inner.release();
                        inner.phase = Phase::Stopped(result);
                    }
                });
                Poll::Pending
            }
            Phase::Stopping => {
                inner.phase = Phase::Stopping;
                Poll::Pending
            }
            Phase::Stopped(r) => Poll::Ready(r),
            Phase::Failed(e) => Poll::Ready(Err(e)),
        }
    }

    fn poll_stop(&mut self) -> Poll<Result<AudioClip, VoiceError>> {
        let mut inner = self.inner.borrow_mut();
        match std::mem::replace(&mut inner.phase, Phase::Idle) {
            Phase::Stopping => {
                inner.phase = Phase::Stopping;
                Poll::Pending
            }
            Phase::Stopped(r) => Poll::Ready(r),
            Phase::Failed(e) => Poll::Ready(Err(e)),
            other => {
                inner.phase = other;
                Poll::Ready(Err(VoiceError::NotRecording))
            }
        }
    }

    fn cancel(&mut self) {
        let mut inner = self.inner.borrow_mut();
        inner.generation += 1;
        if let Some(r) = &inner.recorder {
            let _ = r.stop();
        }
        inner.release();
        inner.phase = Phase::Idle;
    }

    fn level(&self) -> f32 {
        let inner = self.inner.borrow();
        let Some(an) = &inner.analyser else {
            return 0.0;
        };
        let mut buf = vec![0.0f32; an.fft_size().clamp(32, 32768) as usize];
        an.get_float_time_domain_data(&mut buf);
        rms(&buf)
    }

    fn seconds(&self) -> f64 {
        let inner = self.inner.borrow();
        match inner.phase {
            Phase::Recording => {
                ((now_ms() - inner.started_ms) / 1000.0).clamp(0.0, self.max_seconds)
            }
            _ => 0.0,
        }
    }

    fn take_error(&mut self) -> Option<VoiceError> {
        let mut inner = self.inner.borrow_mut();
        if let Phase::Failed(_) = inner.phase {
            if let Phase::Failed(e) = std::mem::replace(&mut inner.phase, Phase::Idle) {
                return Some(e);
            }
        }
        if matches!(inner.phase, Phase::Recording)
            && inner.stream.as_ref().is_some_and(|s| !s.active())
        {
            inner.generation += 1;
            inner.release();
            inner.phase = Phase::Idle;
            return Some(VoiceError::Device(
                "the microphone went away (unplugged, or access was revoked)".into(),
            ));
        }
        None
    }
}

impl Drop for WebInput {
    fn drop(&mut self) {
        if let Ok(mut inner) = self.inner.try_borrow_mut() {
            inner.generation += 1;
            inner.release();
        }
    }
}

enum PlayState {
    Idle,
    /// `play()` was called; its promise has not settled.
    Starting,
    Playing,
    Failed(VoiceError),
}

/// Playback in the browser: the WAV becomes a blob URL on an `HtmlAudioElement` (the browser decodes it).
/// A play blocked by the browser's autoplay policy, or audio it cannot decode, is reported through
/// [`AudioOutput::take_error`].
pub struct WebOutput {
    audio: Option<HtmlAudioElement>,
    url: Option<String>,
    state: Rc<RefCell<PlayState>>,
    generation: Rc<RefCell<u64>>,
}

impl std::fmt::Debug for WebOutput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebOutput")
            .field("playing", &self.audio.is_some())
            .finish_non_exhaustive()
    }
}

impl Default for WebOutput {
    fn default() -> Self {
        WebOutput::new()
    }
}

impl WebOutput {
    /// A browser audio output.
    pub fn new() -> WebOutput {
        WebOutput {
            audio: None,
            url: None,
            state: Rc::new(RefCell::new(PlayState::Idle)),
            generation: Rc::new(RefCell::new(0)),
        }
    }
}

impl AudioOutput for WebOutput {
    fn unavailable(&self) -> Option<VoiceError> {
        match web_sys::window() {
            Some(_) => None,
            None => Some(VoiceError::NoSpeaker(
                "browser: there is no window (the app runs in a worker)".into(),
            )),
        }
    }

    fn play(&mut self, wav: &[u8]) -> Result<(), VoiceError> {
        self.stop();
        let parts = Array::of1(&Uint8Array::from(wav).into());
        let options = BlobPropertyBag::new();
        options.set_type("audio/wav");
        let blob = Blob::new_with_u8_array_sequence_and_options(&parts, &options).map_err(|e| {
            VoiceError::Device(format!("cannot hold the speech audio: {}", js_message(&e)))
        })?;
        let url = Url::create_object_url_with_blob(&blob).map_err(|e| {
            VoiceError::Device(format!(
                "cannot make a URL for the audio: {}",
                js_message(&e)
            ))
        })?;
        let audio = match HtmlAudioElement::new_with_src(&url) {
            Ok(a) => a,
            Err(e) => {
                let _ = Url::revoke_object_url(&url);
                return Err(VoiceError::NoSpeaker(format!(
                    "browser: {}",
                    js_message(&e)
                )));
            }
        };
        let started = match audio.play() {
            Ok(p) => p,
            Err(e) => {
                let _ = Url::revoke_object_url(&url);
                return Err(VoiceError::Device(format!(
                    "cannot play: {}",
                    js_message(&e)
                )));
            }
        };
        *self.state.borrow_mut() = PlayState::Starting;
        let generation = *self.generation.borrow();
        let (state, current) = (self.state.clone(), self.generation.clone());
        spawn_local(async move {
            let settled = JsFuture::from(started).await;
            if *current.borrow() != generation {
                return;
            }
            *state.borrow_mut() = match settled {
                Ok(_) => PlayState::Playing,
                Err(e) if js_name(&e) == "NotAllowedError" => {
                    PlayState::Failed(VoiceError::Denied(format!(
                        "the browser blocked playback until the page is clicked: {}",
                        js_message(&e)
                    )))
                }
                Err(e) => PlayState::Failed(VoiceError::Device(format!(
                    "the browser cannot play the speech: {}",
                    js_message(&e)
                ))),
            };
        });
        self.audio = Some(audio);
        self.url = Some(url);
        Ok(())
    }

    fn is_playing(&mut self) -> bool {
        let Some(audio) = &self.audio else {
            return false;
        };
        match &*self.state.borrow() {
            PlayState::Starting => true,
            PlayState::Playing => !audio.ended() && !audio.paused() && audio.error().is_none(),
            PlayState::Idle | PlayState::Failed(_) => false,
        }
    }

    fn stop(&mut self) {
        *self.generation.borrow_mut() += 1;
        if let Some(audio) = self.audio.take() {
            let _ = audio.pause();
            audio.set_src("");
        }
        if let Some(url) = self.url.take() {
            let _ = Url::revoke_object_url(&url);
        }
        *self.state.borrow_mut() = PlayState::Idle;
    }

    fn take_error(&mut self) -> Option<VoiceError> {
        if let Some(err) = self.audio.as_ref().and_then(|a| a.error()) {
            return Some(VoiceError::Device(format!(
                "the browser cannot play the speech (media error {}: {})",
                err.code(),
                err.message()
            )));
        }
        let mut state = self.state.borrow_mut();
        if let PlayState::Failed(_) = &*state {
            if let PlayState::Failed(e) = std::mem::replace(&mut *state, PlayState::Idle) {
                return Some(e);
            }
        }
        None
    }
}

impl Drop for WebOutput {
    fn drop(&mut self) {
        self.stop();
    }
}
