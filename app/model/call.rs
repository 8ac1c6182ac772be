//! Running model calls without blocking: a [`Provider`] answers chat requests (a real server, a replay, or
//! a recorder around either), and [`spawn`] runs one call in the background, natively on its own thread
//! with a small tokio runtime, on the web on the browser's event loop. The UI polls the returned [`Call`]
//! each frame for streamed text and the result; a CLI may block on it with [`Call::wait`].

use super::client::OpenAiClient;
use super::replay::{RecordingProvider, ReplayProvider};
use super::types::{ChatReply, ChatRequest, Endpoint, ModelError};
use futures_util::future::{AbortHandle, Abortable};
use std::future::Future;
use std::sync::{mpsc, Arc};

/// Something a running call reports before its result.
#[derive(Debug, Clone, PartialEq)]
pub enum CallEvent {
    /// A new piece of the reply's text (streamed calls); the pieces joined are the reply's text.
    Delta(String),
    /// An attempt failed and another one follows after a wait.
    Retrying {
        /// The attempt about to be made (2 for the first retry).
        attempt: u32,
        /// The most attempts this call makes.
        max: u32,
        /// The wait before it, seconds.
        wait_secs: f64,
        /// Why the previous attempt failed.
        reason: String,
    },
}

impl std::fmt::Display for CallEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CallEvent::Delta(d) => f.write_str(d),
            CallEvent::Retrying {
                attempt,
                max,
                wait_secs,
                reason,
            } => write!(
                f,
                "retrying (attempt {attempt} of {max}) in {wait_secs:.1} s: {reason}"
            ),
        }
    }
}

/// What answers chat requests. `Send + Sync`: share it as `Arc<Provider>` between the UI and its calls.
#[derive(Debug)]
pub enum Provider {
    /// An OpenAI-compatible (or Azure OpenAI) server.
    OpenAi(OpenAiClient),
    /// Recorded replies, no network.
    Replay(ReplayProvider),
    /// Another provider whose successful exchanges are recorded.
    Recording(RecordingProvider),
}

/// A callback that asks the UI to repaint (for egui: `move || ctx.request_repaint()`). It is called from
/// the call's thread after every event and after the result.
pub type Wake = Arc<dyn Fn() + Send + Sync>;

impl Provider {
    /// A provider for a real server with the default limits.
    pub fn openai(endpoint: Endpoint) -> Provider {
        Provider::OpenAi(OpenAiClient::new(endpoint))
    }

    /// A short description for the status bar: `gpt-4o at api.openai.com`, `replay of 3 exchanges`.
    pub fn describe(&self) -> String {
        match self {
            Provider::OpenAi(c) => {
                let e = c.endpoint();
                format!("{} at {}", e.model, e.host())
            }
            Provider::Replay(r) => {
                let n = r.recording().exchanges.len();
                format!("replay of {n} exchange{}", if n == 1 { "" } else { "s" })
            }
            Provider::Recording(r) => format!("{} (recording)", r.inner().describe()),
        }
    }

    /// Answers one chat request (see [`OpenAiClient::chat`] for `stream` and the events). Never blocks a
    /// thread; natively it needs a tokio runtime (use [`spawn`] from a UI or a plain thread).
    pub async fn chat(
        &self,
        req: &ChatRequest,
        stream: bool,
        on_event: &mut dyn FnMut(CallEvent),
    ) -> Result<ChatReply, ModelError> {
        match self {
            Provider::OpenAi(c) => c.chat(req, stream, on_event).await,
            Provider::Replay(r) => r.chat(req, stream, on_event),
            Provider::Recording(r) => r.chat(req, stream, on_event).await,
        }
    }

    /// Transcribes WAV audio (see [`OpenAiClient::transcribe`]); a replay has no audio.
    pub async fn transcribe(&self, wav: Vec<u8>, model: &str) -> Result<String, ModelError> {
        match self {
            Provider::OpenAi(c) => c.transcribe(wav, model).await,
            Provider::Replay(_) => Err(no_audio()),
            Provider::Recording(r) => Box::pin(r.inner().transcribe(wav, model)).await,
        }
    }

    /// Speaks text as WAV audio (see [`OpenAiClient::speech`]); a replay has no audio.
    pub async fn speech(
        &self,
        text: &str,
        voice: &str,
        model: &str,
    ) -> Result<Vec<u8>, ModelError> {
        match self {
            Provider::OpenAi(c) => c.speech(text, voice, model).await,
            Provider::Replay(_) => Err(no_audio()),
            Provider::Recording(r) => Box::pin(r.inner().speech(text, voice, model)).await,
        }
    }
}

fn no_audio() -> ModelError {
    ModelError::Replay("a replay recording has no audio: configure a model server for voice".into())
}

/// Compile-time check that providers can be shared between threads.
const _: fn() = || {
    fn shareable<T: Send + Sync>() {}
    shareable::<Provider>();
};

/// What the background task sends.
enum Msg<T> {
    Event(CallEvent),
    Done(Result<T, ModelError>),
}

/// A call running in the background. Poll it from the UI each frame; dropping it cancels the call.
pub struct Call<T = ChatReply> {
    rx: mpsc::Receiver<Msg<T>>,
    /// Events received but not yet handed out by [`Call::poll`].
    pending: Vec<CallEvent>,
    result: Option<Result<T, ModelError>>,
    abort: AbortHandle,
}

impl<T> std::fmt::Debug for Call<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Call")
            .field("pending", &self.pending)
            .field("finished", &self.result.is_some())
            .finish_non_exhaustive()
    }
}

impl<T: Clone> Call<T> {
    /// Takes in whatever the task has sent, without waiting.
    fn drain(&mut self) {
        while let Ok(m) = self.rx.try_recv() {
            self.take(m);
        }
        if self.result.is_none() {
            if let Err(mpsc::TryRecvError::Disconnected) = self.rx.try_recv() {
                // Only a task that died without a word gets here; be definite rather than wait forever.
                self.result = Some(Err(ModelError::Unreachable(
                    "the call ended without a result".into(),
                )));
            }
        }
    }

    fn take(&mut self, m: Msg<T>) {
        match m {
            Msg::Event(e) => self.pending.push(e),
            Msg::Done(r) => {
                if self.result.is_none() {
                    self.result = Some(r);
                }
            }
        }
    }

    /// The events that arrived since the last poll (streamed text, retries), in order. Never blocks.
    pub fn poll(&mut self) -> Vec<CallEvent> {
        self.drain();
        std::mem::take(&mut self.pending)
    }

    /// The result once the call has finished, else `None`. Never blocks; once there it is returned on
    /// every later call too (events not yet polled stay available to [`Call::poll`]).
    pub fn result(&mut self) -> Option<Result<T, ModelError>> {
        self.drain();
        self.result.clone()
    }

    /// Whether the call has finished (with a reply or an error).
    pub fn is_finished(&mut self) -> bool {
        self.drain();
        self.result.is_some()
    }

    /// Ends the call promptly with [`ModelError::Cancelled`], even in the middle of a stalled read or a
    /// wait before a retry. Does nothing once the call has finished.
    pub fn cancel(&self) {
        self.abort.abort();
    }

    /// Blocks until the call ends and returns its result (native only: a CLI or a worker thread).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn wait(self) -> Result<T, ModelError> {
        self.wait_with(|_| {})
    }

    /// Blocks until the call ends, passing each event to `on_event` as it arrives (native only: a CLI
    /// printing streamed text).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn wait_with(mut self, mut on_event: impl FnMut(CallEvent)) -> Result<T, ModelError> {
        for e in std::mem::take(&mut self.pending) {
            on_event(e);
        }
        loop {
            if let Some(r) = self.result.take() {
                // Events sent before the result are already in `pending`.
                for e in std::mem::take(&mut self.pending) {
                    on_event(e);
                }
                return r;
            }
            match self.rx.recv() {
                Ok(Msg::Event(e)) => on_event(e),
                Ok(Msg::Done(r)) => self.result = Some(r),
                Err(_) => {
                    return Err(ModelError::Unreachable(
                        "the call ended without a result".into(),
                    ))
                }
            }
        }
    }
}

impl<T> Drop for Call<T> {
    fn drop(&mut self) {
        self.abort.abort();
    }
}

/// Runs the future `make` builds (given the event sink) in the background and returns its handle.
fn spawn_task<T, F, Fut>(wake: Option<Wake>, make: F) -> Call<T>
where
    T: Send + 'static,
    F: FnOnce(Box<dyn FnMut(CallEvent)>) -> Fut + Send + 'static,
    Fut: Future<Output = Result<T, ModelError>> + 'static,
{
    let (tx, rx) = mpsc::channel::<Msg<T>>();
    let (abort, registration) = AbortHandle::new_pair();
    let events = tx.clone();
    let failed = tx.clone();
    let wake_events = wake.clone();
    let task = move || {
        let emit: Box<dyn FnMut(CallEvent)> = Box::new(move |e| {
            let _ = events.send(Msg::Event(e));
            if let Some(w) = &wake_events {
                w();
            }
        });
        let work = Abortable::new(make(emit), registration);
        async move {
            let r = work.await.unwrap_or(Err(ModelError::Cancelled));
            let _ = tx.send(Msg::Done(r));
            if let Some(w) = &wake {
                w();
            }
        }
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        let runtime_failed = failed.clone();
        let spawned = std::thread::Builder::new()
            .name("model-call".into())
            .spawn(move || {
                match tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                {
                    Ok(runtime) => runtime.block_on(task()),
                    Err(e) => {
                        let _ = runtime_failed.send(Msg::Done(Err(ModelError::Unreachable(
                            format!("could not start the network runtime: {e}"),
                        ))));
                    }
                }
            });
        if let Err(e) = spawned {
            let _ = failed.send(Msg::Done(Err(ModelError::Unreachable(format!(
                "could not start a thread for the call: {e}"
            )))));
        }
    }
    #[cfg(target_arch = "wasm32")]
    {
        drop(failed);
        wasm_bindgen_futures::spawn_local(task());
    }
    Call {
        rx,
        pending: Vec::new(),
        result: None,
        abort,
    }
}

/// Starts a chat call in the background (see [`Provider::chat`]).
pub fn spawn(provider: Arc<Provider>, req: ChatRequest, stream: bool) -> Call {
    spawn_chat(provider, req, stream, None)
}

/// Starts a chat call in the background and calls `wake` whenever it has news (streamed text, a retry,
/// the result), so a UI that only repaints on input repaints as tokens arrive.
pub fn spawn_with_wake(
    provider: Arc<Provider>,
    req: ChatRequest,
    stream: bool,
    wake: Wake,
) -> Call {
    spawn_chat(provider, req, stream, Some(wake))
}

fn spawn_chat(provider: Arc<Provider>, req: ChatRequest, stream: bool, wake: Option<Wake>) -> Call {
    spawn_task(wake, move |mut emit| async move {
        provider.chat(&req, stream, &mut *emit).await
    })
}

/// Starts a transcription in the background (see [`Provider::transcribe`]); `wake` as for
/// [`spawn_with_wake`].
pub fn spawn_transcribe(
    provider: Arc<Provider>,
    wav: Vec<u8>,
    model: &str,
    wake: Option<Wake>,
) -> Call<String> {
    let model = model.to_string();
    spawn_task(wake, move |_emit| async move {
        provider.transcribe(wav, &model).await
    })
}

/// Starts speech synthesis in the background (see [`Provider::speech`]); `wake` as for
/// [`spawn_with_wake`].
pub fn spawn_speech(
    provider: Arc<Provider>,
    text: &str,
    voice: &str,
    model: &str,
    wake: Option<Wake>,
) -> Call<Vec<u8>> {
    let (text, voice, model) = (text.to_string(), voice.to_string(), model.to_string());
    spawn_task(wake, move |_emit| async move {
        provider.speech(&text, &voice, &model).await
    })
}
