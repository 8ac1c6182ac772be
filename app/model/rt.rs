//! Timers for both targets: tokio's on native (the call runs inside a tokio runtime, which reqwest needs
//! anyway), a `setTimeout` promise in the browser.

use futures_util::future::{select, Either};
use std::future::Future;
use std::time::Duration;

/// Waits for `d`.
#[cfg(not(target_arch = "wasm32"))]
pub(crate) async fn sleep(d: Duration) {
    tokio::time::sleep(d).await;
}

#[cfg(target_arch = "wasm32")]
#[wasm_bindgen::prelude::wasm_bindgen]
extern "C" {
    /// The global `setTimeout` (windows and workers alike).
    #[wasm_bindgen(js_name = setTimeout, catch)]
    fn set_timeout(
        handler: &js_sys::Function,
        ms: i32,
    ) -> Result<wasm_bindgen::JsValue, wasm_bindgen::JsValue>;
}

/// Waits for `d`.
#[cfg(target_arch = "wasm32")]
pub(crate) async fn sleep(d: Duration) {
    let ms = i32::try_from(d.as_millis()).unwrap_or(i32::MAX);
    let promise = js_sys::Promise::new(&mut |resolve, _reject| {
        let _ = set_timeout(&resolve, ms);
    });
    let _ = wasm_bindgen_futures::JsFuture::from(promise).await;
}

/// Runs `f` for at most `d`: `None` when the time ran out first (and `f` is dropped, which closes any
/// connection it held).
pub(crate) async fn within<F: Future>(d: Duration, f: F) -> Option<F::Output> {
    let f = std::pin::pin!(f);
    let t = std::pin::pin!(sleep(d));
    match select(f, t).await {
        Either::Left((v, _)) => Some(v),
        Either::Right(_) => None,
    }
}

/// Whether a call may run here: on native, inside a tokio runtime (reqwest and the timers need one).
pub(crate) fn runtime_ready() -> Result<(), super::ModelError> {
    #[cfg(not(target_arch = "wasm32"))]
    if tokio::runtime::Handle::try_current().is_err() {
        return Err(super::ModelError::Unreachable(
            "model calls must run inside a tokio runtime (use model::spawn)".into(),
        ));
    }
    Ok(())
}
