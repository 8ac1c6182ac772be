//! The model client under network faults the plain test server cannot stage by itself: a name that does
//! not resolve, and a TLS handshake with a server that speaks plain HTTP; plus the app staying
//! responsive while a request hangs.

use super::support::openai_server::{Reply, TestServer};
use bt_builder::model::{
    spawn, ApiKey, ChatRequest, ClientOptions, Endpoint, Message, ModelError, OpenAiClient,
    Provider, Role,
};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn client(base: &str) -> Arc<Provider> {
    let options = ClientOptions {
        total_timeout: Duration::from_secs(20),
        stall_timeout: Duration::from_secs(5),
        max_attempts: 2,
        backoff: Duration::from_millis(50),
        max_wait: Duration::from_millis(100),
        jitter_seed: 1,
        ..ClientOptions::default()
    };
    let e = Endpoint::new(base, "test-model", ApiKey::new("sk-test"));
    Arc::new(Provider::OpenAi(OpenAiClient::with_options(e, options)))
}

fn ask(p: Arc<Provider>) -> ModelError {
    let req = ChatRequest {
        messages: vec![Message::text(Role::User, "hello")],
        ..ChatRequest::default()
    };
    spawn(p, req, false).wait().expect_err("the call fails")
}

#[test]
fn a_host_that_does_not_resolve_is_reported_as_unreachable_with_the_dns_cause() {
    // `.invalid` never resolves (RFC 6761), on any network.
    let e = ask(client("http://bt-builder-test.invalid/v1"));
    let msg = e.to_string();
    assert!(matches!(e, ModelError::Unreachable(_)), "{e:?}");
    assert!(msg.starts_with("cannot reach the model server"), "{msg}");
    assert!(
        ["dns", "resolve", "lookup", "name"]
            .iter()
            .any(|w| msg.to_lowercase().contains(w)),
        "the cause is named: {msg}"
    );
}

#[test]
fn a_tls_handshake_with_a_plain_http_server_fails_with_a_tls_message() {
    let server = TestServer::start(|_, _| Reply::completion("never read"));
    let url = server.url().replace("http://", "https://");
    let e = ask(client(&url));
    let msg = e.to_string();
    assert!(matches!(e, ModelError::Unreachable(_)), "{e:?}");
    assert!(
        [
            "tls",
            "ssl",
            "certificate",
            "handshake",
            "corrupt",
            "invalid"
        ]
        .iter()
        .any(|w| msg.to_lowercase().contains(w)),
        "the TLS failure is named: {msg}"
    );
}

#[test]
fn the_app_keeps_drawing_frames_while_a_request_hangs_and_cancel_ends_it() {
    use super::support::app::{app_on_server, no_session, send_chat};
    use bt_builder::ui::ChatEntry;
    use egui_kittest::kittest::Queryable;
    let server = TestServer::start(|_, _| Reply::completion("late").delay(Duration::from_secs(30)));
    let mut h = app_on_server(no_session(), &server.url());
    send_chat(&mut h, "throw away the cup");
    // The request is in flight and will not be answered for 30 s: frames keep coming.
    let start = Instant::now();
    for _ in 0..30 {
        h.step();
    }
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "30 frames were drawn while the request hangs"
    );
    assert_eq!(server.requests().len(), 1, "the request was sent");
    h.get_by_label("Cancel").click();
    for _ in 0..100 {
        h.step();
        if h.state()
            .chat_entries()
            .iter()
            .any(|e| matches!(e, ChatEntry::Error(m) if m == "cancelled"))
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!(
        "cancel did not end the call: {:?}",
        h.state().chat_entries()
    );
}
