//! The model client against a local OpenAI-compatible test server.

use crate::support::openai_server::{Framing, Reply, TestServer};
use bt_builder::model::{
    spawn, spawn_speech, spawn_transcribe, spawn_with_wake, ApiKey, ApiKind, CallEvent, ChatReply,
    ChatRequest, ClientOptions, Endpoint, Message, ModelError, OpenAiClient, Part, Provider,
    Recording, Role,
};
use serde_json::json;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Short limits so failures show quickly.
fn fast() -> ClientOptions {
    ClientOptions {
        total_timeout: Duration::from_secs(5),
        stall_timeout: Duration::from_secs(2),
        max_attempts: 3,
        backoff: Duration::from_millis(10),
        max_wait: Duration::from_millis(100),
        jitter_seed: 7,
        ..ClientOptions::default()
    }
}

fn endpoint(url: &str, key: Option<&str>) -> Endpoint {
    Endpoint::new(url, "test-model", key.and_then(ApiKey::new))
}

fn provider_with(url: &str, key: Option<&str>, options: ClientOptions) -> Arc<Provider> {
    Arc::new(Provider::OpenAi(OpenAiClient::with_options(
        endpoint(url, key),
        options,
    )))
}

fn provider(url: &str, key: Option<&str>) -> Arc<Provider> {
    provider_with(url, key, fast())
}

fn ask(text: &str) -> ChatRequest {
    ChatRequest {
        messages: vec![Message::text(Role::User, text)],
        ..ChatRequest::default()
    }
}

/// Runs a call to the end, collecting its events.
fn run(
    p: &Arc<Provider>,
    req: &ChatRequest,
    stream: bool,
) -> (Result<ChatReply, ModelError>, Vec<CallEvent>) {
    let mut events = Vec::new();
    let r = spawn(p.clone(), req.clone(), stream).wait_with(|e| events.push(e));
    (r, events)
}

fn deltas(events: &[CallEvent]) -> Vec<String> {
    events
        .iter()
        .filter_map(|e| match e {
            CallEvent::Delta(d) => Some(d.clone()),
            _ => None,
        })
        .collect()
}

fn retries(events: &[CallEvent]) -> Vec<(u32, u32, f64)> {
    events
        .iter()
        .filter_map(|e| match e {
            CallEvent::Retrying {
                attempt,
                max,
                wait_secs,
                ..
            } => Some((*attempt, *max, *wait_secs)),
            _ => None,
        })
        .collect()
}

fn malformed(r: Result<ChatReply, ModelError>) -> String {
    match r {
        Err(ModelError::Malformed(m)) => m,
        other => panic!("expected Malformed, got {other:?}"),
    }
}

#[test]
fn openai_request_has_the_exact_shape_and_bearer_key() {
    let server = TestServer::script(vec![Reply::completion("Hello there")]);
    let p = provider(&server.url(), Some("sk-test-123"));
    let req = ChatRequest {
        messages: vec![
            Message::text(Role::System, "You plan robot tasks."),
            Message {
                role: Role::User,
                parts: vec![Part::text("What is on the table?"), Part::png(&[1, 2, 3])],
            },
            Message::text(Role::Assistant, "A cup."),
        ],
        temperature: Some(0.2),
        top_p: Some(0.5),
        max_tokens: Some(300),
    };
    let (r, events) = run(&p, &req, false);
    let reply = r.expect("reply");
    assert_eq!(reply.text, "Hello there");
    assert_eq!(reply.model, "test-model");
    assert_eq!(reply.finish_reason.as_deref(), Some("stop"));
    assert!(events.is_empty(), "a whole reply has no events: {events:?}");

    let calls = server.calls();
    assert_eq!(calls.len(), 1);
    let c = &calls[0];
    assert_eq!(c.method, "POST");
    assert_eq!(c.path, "/v1/chat/completions");
    assert_eq!(c.header("authorization"), Some("Bearer sk-test-123"));
    assert_eq!(c.header("api-key"), None);
    assert!(c
        .header("content-type")
        .unwrap_or("")
        .starts_with("application/json"));
    assert_eq!(
        c.json(),
        json!({
            "model": "test-model",
            "messages": [
                {"role": "system", "content": "You plan robot tasks."},
                {"role": "user", "content": [
                    {"type": "text", "text": "What is on the table?"},
                    {"type": "image_url", "image_url": {"url": "data:image/png;base64,AQID"}}
                ]},
                {"role": "assistant", "content": "A cup."}
            ],
            "stream": false,
            "temperature": 0.2,
            "top_p": 0.5,
            "max_tokens": 300
        })
    );
}

#[test]
fn azure_uses_api_key_header_and_api_version() {
    let server = TestServer::script(vec![Reply::completion("ok")]);
    let mut e = endpoint(
        &format!("{}/openai/deployments/gpt4o", server.origin()),
        Some("azure-secret"),
    );
    e.kind = ApiKind::Azure {
        api_version: "2024-10-21".into(),
    };
    let p = Arc::new(Provider::OpenAi(OpenAiClient::with_options(e, fast())));
    let (r, _) = run(&p, &ask("hi"), false);
    assert_eq!(r.expect("reply").text, "ok");
    let c = &server.calls()[0];
    assert_eq!(c.path_only(), "/openai/deployments/gpt4o/chat/completions");
    assert_eq!(c.query("api-version").as_deref(), Some("2024-10-21"));
    assert_eq!(c.header("api-key"), Some("azure-secret"));
    assert_eq!(c.header("authorization"), None);
    assert_eq!(
        c.json()["messages"],
        json!([{"role": "user", "content": "hi"}])
    );
}

#[test]
fn local_server_without_key_sends_no_auth_and_remote_needs_a_key() {
    let server = TestServer::script(vec![Reply::completion("local ok")]);
    let p = provider(&server.url(), None);
    let (r, _) = run(&p, &ask("hi"), false);
    assert_eq!(r.expect("reply").text, "local ok");
    let c = &server.calls()[0];
    assert_eq!(c.header("authorization"), None);
    assert_eq!(c.header("api-key"), None);
    for url in [
        "http://localhost:1/v1",
        "http://[::1]:1/v1",
        "http://127.0.0.2/v1",
    ] {
        assert!(endpoint(url, None).is_local(), "{url}");
    }

    // Another host without a key fails before any network use (the host does not exist).
    let remote = provider("https://models.invalid/v1", None);
    let t = Instant::now();
    let (r, _) = run(&remote, &ask("hi"), false);
    assert_eq!(r, Err(ModelError::NoKey));
    assert!(t.elapsed() < Duration::from_secs(1));
    assert!(ModelError::NoKey.to_string().contains("OPENAI_API_KEY"));
}

#[test]
fn streamed_reply_arrives_in_deltas() {
    let server = TestServer::script(vec![Reply::sse_deltas(&["Pick", " up", " the cup."], true)
        .chunk_delay(Duration::from_millis(20))]);
    let p = provider(&server.url(), Some("k"));
    let (r, events) = run(&p, &ask("plan"), true);
    let reply = r.expect("reply");
    assert_eq!(reply.text, "Pick up the cup.");
    assert_eq!(reply.model, "test-model");
    assert_eq!(reply.finish_reason.as_deref(), Some("stop"));
    assert_eq!(deltas(&events), vec!["Pick", " up", " the cup."]);
    let c = &server.calls()[0];
    assert_eq!(c.json()["stream"], json!(true));
    assert_eq!(c.header("accept"), Some("text/event-stream"));
}

#[test]
fn stream_parsing_is_robust_to_framing_and_split_characters() {
    // CRLF and CR line ends, comments, other fields, a multi-line data event, an event with no choices,
    // a role-only delta, and chunks split inside UTF-8 characters and between CR and LF.
    let mut body = Vec::new();
    body.extend_from_slice(b": keep-alive comment\r\n\r\n");
    body.extend_from_slice(
        b"event: message\r\nid: 1\r\ndata: {\"choices\":[],\"model\":\"m1\"}\r\n\r\n",
    );
    body.extend_from_slice(b"data: {\"choices\":[{\"delta\":{\"role\":\"assistant\"}}]}\r\r");
    body.extend_from_slice(
        "data: {\"choices\":[{\"delta\":\ndata: {\"content\":\"caf\u{e9} \u{2615} \"}}]}\n\n"
            .as_bytes(),
    );
    body.extend_from_slice("data:{\"choices\":[{\"delta\":{\"content\":\"\u{65e5}\u{672c}\"},\"finish_reason\":\"stop\"}]}\r\n\r\n".as_bytes());
    body.extend_from_slice(b"data: [DONE]\r\n\r\n");
    // Cut the body at awkward places: inside "é" (2 bytes), "☕" (3 bytes), "日" (3 bytes), and between a
    // CR and its LF.
    let find = |needle: &[u8]| {
        body.windows(needle.len())
            .position(|w| w == needle)
            .expect("needle")
    };
    let e = find("\u{e9}".as_bytes()) + 1;
    let cup = find("\u{2615}".as_bytes()) + 2;
    let sun = find("\u{65e5}".as_bytes()) + 1;
    let crlf = find(b"\r\n\r\ndata: [DONE]") + 1;
    let mut cuts = [0, 7, e, cup, sun, crlf, body.len()];
    cuts.sort();
    let chunks: Vec<Vec<u8>> = cuts.windows(2).map(|w| body[w[0]..w[1]].to_vec()).collect();
    let server = TestServer::script(vec![
        Reply::stream_raw(chunks).chunk_delay(Duration::from_millis(15))
    ]);
    let p = provider(&server.url(), Some("k"));
    let (r, events) = run(&p, &ask("x"), true);
    let reply = r.expect("reply");
    assert_eq!(reply.text, "caf\u{e9} \u{2615} \u{65e5}\u{672c}");
    assert_eq!(reply.model, "m1");
    assert_eq!(deltas(&events).concat(), reply.text);
}

#[test]
fn stream_cut_off_without_done_is_malformed() {
    // Properly ended HTTP body, but neither [DONE] nor a finish reason.
    let server = TestServer::script(vec![Reply::sse_deltas(&["Hel", "lo"], false)]);
    let p = provider(&server.url(), Some("k"));
    let (r, events) = run(&p, &ask("x"), true);
    assert_eq!(deltas(&events), vec!["Hel", "lo"]);
    let m = malformed(r);
    assert_eq!(m, "the reply stream was cut off after 5 characters");

    // A connection that breaks in the middle of a chunked body, mid-token.
    let mut chunks = vec![Reply::delta_event(Some("abc"), None).into_bytes()];
    chunks.push(b"data: {\"choices\":[{\"delta\":{\"content\":\"de".to_vec());
    let server = TestServer::script(vec![Reply::stream_raw(chunks).abrupt()]);
    let p = provider(&server.url(), Some("k"));
    let (r, _) = run(&p, &ask("x"), true);
    let m = malformed(r);
    assert!(
        m.starts_with("the reply stream was cut off after 3 characters"),
        "{m}"
    );
    assert_eq!(server.count(), 1, "a cut-off stream is not retried");
}

#[test]
fn finish_reason_without_done_is_complete() {
    let server = TestServer::script(vec![Reply::stream_raw(vec![
        Reply::delta_event(Some("done"), None).into_bytes(),
        Reply::delta_event(None, Some("length")).into_bytes(),
    ])]);
    let p = provider(&server.url(), Some("k"));
    let (r, _) = run(&p, &ask("x"), true);
    let reply = r.expect("reply");
    assert_eq!(reply.text, "done");
    assert_eq!(reply.finish_reason.as_deref(), Some("length"));
}

#[test]
fn whole_reply_when_the_server_ignores_stream() {
    let server = TestServer::script(vec![Reply::completion("all at once")]);
    let p = provider(&server.url(), Some("k"));
    let (r, events) = run(&p, &ask("x"), true);
    assert_eq!(r.expect("reply").text, "all at once");
    assert_eq!(deltas(&events), vec!["all at once"]);
}

#[test]
fn invalid_utf8_and_malformed_json_are_reported() {
    let mut bad = Reply::delta_event(Some("ok"), None).into_bytes();
    bad.extend_from_slice(b"data: {\"choices\":[{\"delta\":{\"content\":\"\xff\xfe\"}}]}\n\n");
    let server = TestServer::script(vec![
        Reply::stream_raw(vec![bad]),
        Reply::raw(
            200,
            "application/json",
            b"{\"choices\":[{\"message\":{\"content\":\"\xc3\x28\"}}]}".to_vec(),
        ),
        Reply::raw(200, "application/json", "{\"choices\": [oops"),
        Reply::json(200, json!({"choices": []})),
        Reply::stream_raw(vec![b"data: not json\n\n".to_vec()]),
    ]);
    let p = provider(&server.url(), Some("k"));
    let m = malformed(run(&p, &ask("x"), true).0);
    assert!(m.starts_with("the reply is not valid UTF-8"), "{m}");
    let m = malformed(run(&p, &ask("x"), false).0);
    assert!(m.starts_with("the reply is not valid UTF-8"), "{m}");
    let m = malformed(run(&p, &ask("x"), false).0);
    assert!(m.starts_with("the reply is not JSON"), "{m}");
    let m = malformed(run(&p, &ask("x"), false).0);
    assert_eq!(m, "the reply has no choices");
    let m = malformed(run(&p, &ask("x"), true).0);
    assert!(m.starts_with("a stream event is not JSON"), "{m}");
    let e = ModelError::Malformed(m);
    assert!(e
        .to_string()
        .starts_with("the model server's reply could not be read: "));
    assert_eq!(server.count(), 5, "malformed replies are not retried");
}

#[test]
fn reply_over_the_size_limit_is_refused() {
    let big = vec![b' '; 10 * 1024 * 1024];
    let server = TestServer::script(vec![
        Reply::raw(200, "application/json", big.clone()),
        Reply::raw(200, "application/json", big.clone()).framing(Framing::Close),
        Reply::stream_raw(vec![b": padding ".repeat(1024 * 1024)]),
    ]);
    let p = provider(&server.url(), Some("k"));
    let t = Instant::now();
    for stream in [false, false, true] {
        let m = malformed(run(&p, &ask("x"), stream).0);
        assert_eq!(m, "reply too large: more than 4 MB (the reply size limit)");
    }
    assert!(t.elapsed() < Duration::from_secs(3));
}

#[test]
fn http_errors_map_to_variants_without_retry() {
    let server = TestServer::script(vec![
        Reply::error(401, "Incorrect API key provided: sk-te***."),
        Reply::error(403, "forbidden region"),
        Reply::error(400, "Invalid image URL"),
        Reply::text(404, "<html>no such route</html>"),
        Reply::raw(418, "text/plain", ""),
    ]);
    let p = provider(&server.url(), Some("k"));
    let r = run(&p, &ask("x"), false).0;
    assert_eq!(
        r,
        Err(ModelError::Unauthorized(
            "Incorrect API key provided: sk-te***.".into()
        ))
    );
    assert_eq!(
        r.unwrap_err().to_string(),
        "the model server refused the API key (check the key and base URL): Incorrect API key provided: sk-te***."
    );
    assert_eq!(
        run(&p, &ask("x"), false).0,
        Err(ModelError::Unauthorized("forbidden region".into()))
    );
    let r = run(&p, &ask("x"), true).0;
    assert_eq!(
        r,
        Err(ModelError::Status {
            code: 400,
            message: "Invalid image URL".into()
        })
    );
    assert_eq!(
        r.unwrap_err().to_string(),
        "the model server answered HTTP 400: Invalid image URL"
    );
    assert_eq!(
        run(&p, &ask("x"), false).0,
        Err(ModelError::Status {
            code: 404,
            message: "<html>no such route</html>".into()
        })
    );
    // An empty body: the status's reason phrase.
    assert_eq!(
        run(&p, &ask("x"), false).0,
        Err(ModelError::Status {
            code: 418,
            message: "I'm a teapot".into()
        })
    );
    assert_eq!(server.count(), 5, "4xx are not retried");
}

#[test]
fn rate_limit_retries_are_bounded_and_reported() {
    let server = TestServer::script(vec![
        Reply::error(429, "Rate limit reached").header("Retry-After", "7")
    ]);
    let p = provider(&server.url(), Some("k"));
    let t = Instant::now();
    let (r, events) = run(&p, &ask("x"), false);
    assert_eq!(
        r,
        Err(ModelError::RateLimited {
            retry_after: Some(7.0),
            message: "Rate limit reached".into()
        })
    );
    assert_eq!(server.count(), 3, "three attempts");
    // Retry-After 7 s is capped by max_wait (100 ms here).
    assert_eq!(retries(&events), vec![(2, 3, 0.1), (3, 3, 0.1)]);
    assert!(t.elapsed() < Duration::from_secs(2));
    let CallEvent::Retrying { reason, .. } = &events[0] else {
        panic!("retry event")
    };
    assert_eq!(
        reason,
        "rate limited by the model server (retry after 7 s): Rate limit reached"
    );
}

#[test]
fn retry_after_is_honoured_then_success() {
    let server = TestServer::script(vec![
        Reply::error(429, "slow down").header("Retry-After", "0.3"),
        Reply::completion("finally"),
    ]);
    let options = ClientOptions {
        max_wait: Duration::from_secs(5),
        ..fast()
    };
    let p = provider_with(&server.url(), Some("k"), options);
    let t = Instant::now();
    let (r, events) = run(&p, &ask("x"), false);
    assert_eq!(r.expect("reply").text, "finally");
    assert!(t.elapsed() >= Duration::from_millis(300));
    assert_eq!(retries(&events), vec![(2, 3, 0.3)]);
}

#[test]
fn server_error_then_success_retries_once() {
    let server = TestServer::script(vec![
        Reply::error(500, "The server had an error"),
        Reply::completion("ok"),
    ]);
    let p = provider(&server.url(), Some("k"));
    let (r, events) = run(&p, &ask("x"), true);
    assert_eq!(r.expect("reply").text, "ok");
    assert_eq!(server.count(), 2);
    let r = retries(&events);
    assert_eq!(r.len(), 1);
    assert_eq!((r[0].0, r[0].1), (2, 3));
    // Backoff 10 ms plus up to 50 % jitter.
    assert!(r[0].2 >= 0.01 && r[0].2 <= 0.015, "{r:?}");

    // Always failing: bounded, the last error returned.
    let server = TestServer::script(vec![Reply::error(503, "overloaded")]);
    let options = ClientOptions {
        max_attempts: 2,
        ..fast()
    };
    let p = provider_with(&server.url(), Some("k"), options);
    let (r, events) = run(&p, &ask("x"), false);
    assert_eq!(
        r,
        Err(ModelError::Status {
            code: 503,
            message: "overloaded".into()
        })
    );
    assert_eq!(server.count(), 2);
    assert_eq!(retries(&events).len(), 1);
}

#[test]
fn connection_refused_is_unreachable_after_retries() {
    let p = provider(&TestServer::closed_url(), Some("k"));
    let (r, events) = run(&p, &ask("x"), false);
    match r {
        Err(ModelError::Unreachable(m)) => {
            assert!(
                m.to_lowercase().contains("refused") || m.contains("connect"),
                "{m}"
            )
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
    assert_eq!(retries(&events).len(), 2);

    // A dropped connection (no response at all) is retried too.
    let server = TestServer::script(vec![Reply::dropped(), Reply::completion("second try")]);
    let p = provider(&server.url(), Some("k"));
    let (r, events) = run(&p, &ask("x"), false);
    assert_eq!(r.expect("reply").text, "second try");
    assert_eq!(retries(&events).len(), 1);
}

#[test]
fn total_and_stall_limits_time_out() {
    let server = TestServer::script(vec![Reply::completion("late").delay(Duration::from_secs(3))]);
    let options = ClientOptions {
        total_timeout: Duration::from_millis(300),
        ..fast()
    };
    let p = provider_with(&server.url(), Some("k"), options);
    let t = Instant::now();
    let r = run(&p, &ask("x"), false).0;
    assert_eq!(
        r,
        Err(ModelError::Timeout(
            "no complete reply within 300 ms (the total time limit)".into()
        ))
    );
    assert!(t.elapsed() < Duration::from_secs(1));

    let server = TestServer::script(vec![
        Reply::sse_deltas(&["par"], false).hang(Duration::from_secs(3))
    ]);
    let options = ClientOptions {
        stall_timeout: Duration::from_millis(300),
        ..fast()
    };
    let p = provider_with(&server.url(), Some("k"), options);
    let t = Instant::now();
    let (r, events) = run(&p, &ask("x"), true);
    assert_eq!(deltas(&events), vec!["par"]);
    let e = r.unwrap_err();
    assert_eq!(
        e,
        ModelError::Timeout(
            "no data for 300 ms while the reply was arriving (the stall limit)".into()
        )
    );
    assert!(e
        .to_string()
        .starts_with("the model server did not answer in time: "));
    assert!(t.elapsed() < Duration::from_millis(1500));
    assert_eq!(server.count(), 1, "a stalled stream is not retried");
}

/// Polls a call until `pred` holds for an event, for at most 3 s.
fn poll_until(
    call: &mut bt_builder::model::Call,
    pred: impl Fn(&CallEvent) -> bool,
) -> Vec<CallEvent> {
    let end = Instant::now() + Duration::from_secs(3);
    let mut seen = Vec::new();
    while Instant::now() < end {
        let got = call.poll();
        let hit = got.iter().any(&pred);
        seen.extend(got);
        if hit {
            return seen;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("no matching event within 3 s: {seen:?}");
}

#[test]
fn cancel_ends_a_stalled_stream_and_a_backoff_promptly() {
    let server = TestServer::script(vec![
        Reply::sse_deltas(&["first"], false).hang(Duration::from_secs(5))
    ]);
    let p = provider(&server.url(), Some("k"));
    let mut call = spawn(p, ask("x"), true);
    let seen = poll_until(&mut call, |e| matches!(e, CallEvent::Delta(_)));
    assert_eq!(deltas(&seen), vec!["first"]);
    assert!(call.result().is_none());
    let t = Instant::now();
    call.cancel();
    let r = call.wait();
    assert_eq!(r, Err(ModelError::Cancelled));
    assert!(
        t.elapsed() < Duration::from_millis(500),
        "{:?}",
        t.elapsed()
    );

    // During a long wait before a retry.
    let server = TestServer::script(vec![Reply::error(500, "busy")]);
    let options = ClientOptions {
        backoff: Duration::from_secs(10),
        max_wait: Duration::from_secs(10),
        ..fast()
    };
    let p = provider_with(&server.url(), Some("k"), options);
    let mut call = spawn(p, ask("x"), false);
    poll_until(&mut call, |e| matches!(e, CallEvent::Retrying { .. }));
    let t = Instant::now();
    call.cancel();
    let end = Instant::now() + Duration::from_secs(2);
    let r = loop {
        if let Some(r) = call.result() {
            break r;
        }
        assert!(Instant::now() < end, "cancel took too long");
        std::thread::sleep(Duration::from_millis(2));
    };
    assert_eq!(r, Err(ModelError::Cancelled));
    assert!(t.elapsed() < Duration::from_millis(500));
    assert_eq!(
        call.result(),
        Some(Err(ModelError::Cancelled)),
        "the result stays"
    );
    assert_eq!(server.count(), 1);
}

#[test]
fn spawned_call_wakes_the_ui_and_polls_without_blocking() {
    let server = TestServer::script(vec![
        Reply::sse_deltas(&["a", "b", "c"], true).chunk_delay(Duration::from_millis(10))
    ]);
    let p = provider(&server.url(), Some("k"));
    let wakes = Arc::new(AtomicUsize::new(0));
    let w = wakes.clone();
    let mut call = spawn_with_wake(
        p,
        ask("x"),
        true,
        Arc::new(move || {
            w.fetch_add(1, Ordering::SeqCst);
        }),
    );
    let mut text = String::new();
    let end = Instant::now() + Duration::from_secs(3);
    let reply = loop {
        let t = Instant::now();
        for e in call.poll() {
            if let CallEvent::Delta(d) = e {
                text.push_str(&d);
            }
        }
        let r = call.result();
        assert!(
            t.elapsed() < Duration::from_millis(50),
            "poll and result never block"
        );
        if let Some(r) = r {
            break r;
        }
        assert!(Instant::now() < end);
        std::thread::sleep(Duration::from_millis(2));
    };
    text.extend(call.poll().into_iter().map(|e| e.to_string()));
    assert_eq!(reply.expect("reply").text, "abc");
    assert_eq!(text, "abc");
    // Three deltas and the result.
    assert!(wakes.load(Ordering::SeqCst) >= 4);
}

#[test]
fn recording_round_trip_replays_and_never_holds_the_key() {
    const MARKER: &str = "sk-MARKER-do-not-leak-4711";
    let server = TestServer::start(|req, _| {
        let asked = req.last_message_text();
        Reply::completion(&format!("answer to {}", asked.trim()))
    });
    let real = provider(&server.url(), Some(MARKER));
    let (recorder, log) =
        Provider::recording(real, "Recorded from a local test server, not a real model.");
    let recorder = Arc::new(recorder);
    assert!(recorder.describe().contains("(recording)"));
    let image_req = ChatRequest {
        messages: vec![
            Message::text(Role::System, "system prompt"),
            Message {
                role: Role::User,
                parts: vec![Part::png(&[7u8; 3000]), Part::text("  What do you see?  ")],
            },
        ],
        temperature: Some(0.0),
        top_p: None,
        max_tokens: None,
    };
    assert_eq!(
        run(&recorder, &image_req, false).0.expect("reply").text,
        "answer to What do you see?"
    );
    assert_eq!(
        run(&recorder, &ask("Bring me a coffee"), true)
            .0
            .expect("reply")
            .text,
        "answer to Bring me a coffee"
    );
    // A failed call is not recorded.
    drop(server);
    let failing = provider(&TestServer::closed_url(), Some(MARKER));
    let (rec2, log2) = Provider::recording(failing, "x");
    assert!(run(&Arc::new(rec2), &ask("y"), false).0.is_err());
    assert!(log2.lock().unwrap().exchanges.is_empty());

    let dir = std::env::temp_dir().join(format!("bt-model-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("session.json");
    log.lock().unwrap().save(&path).expect("save");
    let saved = std::fs::read_to_string(&path).unwrap();
    assert!(
        !saved.contains(MARKER),
        "the key must never be in a recording"
    );
    assert!(!saved.to_lowercase().contains("authorization"));
    assert!(
        saved.contains("data:image/png;base64,<omitted 3000 bytes>"),
        "{saved}"
    );
    assert!(saved.contains("not a real model"));

    let loaded = Recording::load(&path).expect("load");
    assert_eq!(loaded.exchanges.len(), 2);
    assert_eq!(loaded.exchanges[1].request, ask("Bring me a coffee"));
    let replay = Arc::new(Provider::replay(loaded));
    assert_eq!(replay.describe(), "replay of 2 exchanges");
    // Images ignored, text trimmed: a new camera image still matches.
    let new_image_req = ChatRequest {
        messages: vec![Message {
            role: Role::User,
            parts: vec![Part::text("What do you see?"), Part::png(&[9u8; 10])],
        }],
        ..ChatRequest::default()
    };
    assert_eq!(
        run(&replay, &new_image_req, false).0.expect("replay").text,
        "answer to What do you see?"
    );
    let (r, events) = run(&replay, &ask("Bring me a coffee"), true);
    let text = r.expect("replay").text;
    let d = deltas(&events);
    assert!(
        d.len() >= 2,
        "a streamed replay comes in a few deltas: {d:?}"
    );
    assert_eq!(d.concat(), text);

    let err = run(
        &replay,
        &ask("Please water all the plants in the whole cafe today"),
        false,
    )
    .0
    .unwrap_err();
    assert_eq!(
        err,
        ModelError::Replay(
            "no recorded reply for \"Please water all the plants in the whole …\" (the recording has 2 exchanges)".into()
        )
    );
    assert!(err.to_string().starts_with("replay: no recorded reply"));
    assert!(Recording::load(dir.join("missing.json")).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replay_serves_repeated_requests_in_order_then_repeats_the_last() {
    let mut rec = Recording::new("Written by hand for a test, not produced by a real model.");
    for answer in ["first", "second"] {
        rec.exchanges.push(bt_builder::model::Exchange {
            request: ask("again?"),
            reply: ChatReply {
                text: answer.into(),
                model: "hand".into(),
                finish_reason: Some("stop".into()),
                usage: None,
            },
        });
    }
    let json = rec.to_json_string();
    let back = Recording::from_json_str(&json).expect("parse");
    assert_eq!(back, rec);
    assert!(Recording::from_json_str("[1, 2]").is_err());
    let replay = Arc::new(Provider::replay(back));
    let answers: Vec<String> = (0..4)
        .map(|_| run(&replay, &ask(" again? "), false).0.expect("reply").text)
        .collect();
    assert_eq!(answers, vec!["first", "second", "second", "second"]);
    assert!(matches!(
        run(&replay, &ask("other"), false).0,
        Err(ModelError::Replay(m)) if m.ends_with("(the recording has 2 exchanges)")
    ));
}

#[test]
fn transcription_and_speech_use_the_audio_endpoints() {
    let wav: Vec<u8> = b"RIFF\x24\x00\x00\x00WAVEfmt "
        .iter()
        .copied()
        .chain([0u8, 1, 2, 255])
        .collect();
    let speech_bytes = wav.clone();
    let server = TestServer::start(move |req, _| match req.path_only() {
        "/v1/audio/transcriptions" => Reply::json(200, json!({"text": " bring me a cup "})),
        "/v1/audio/speech" => Reply::raw(200, "audio/wav", speech_bytes.clone()),
        _ => Reply::error(404, "no route"),
    });
    let p = provider(&server.url(), Some("k-audio"));
    let text = spawn_transcribe(p.clone(), wav.clone(), "whisper-1", None).wait();
    assert_eq!(text, Ok("bring me a cup".to_string()));
    let audio = spawn_speech(p.clone(), "Here is your cup.", "alloy", "tts-1", None).wait();
    assert_eq!(audio, Ok(wav.clone()));

    let calls = server.calls();
    let t = &calls[0];
    assert_eq!(t.path, "/v1/audio/transcriptions");
    assert_eq!(t.header("authorization"), Some("Bearer k-audio"));
    assert!(t
        .header("content-type")
        .unwrap_or("")
        .starts_with("multipart/form-data; boundary="));
    let body = &t.body;
    let has = |needle: &[u8]| body.windows(needle.len()).any(|w| w == needle);
    assert!(has(b"name=\"file\"; filename=\"audio.wav\""));
    assert!(has(b"Content-Type: audio/wav"));
    assert!(has(&wav), "the WAV bytes are sent unchanged");
    assert!(has(b"name=\"model\"\r\n\r\nwhisper-1"));
    let s = &calls[1];
    assert_eq!(s.path, "/v1/audio/speech");
    assert_eq!(
        s.json(),
        json!({"model": "tts-1", "input": "Here is your cup.", "voice": "alloy", "response_format": "wav"})
    );

    // Errors as for chat; a replay has no audio.
    let server = TestServer::script(vec![Reply::error(401, "bad key")]);
    let p = provider(&server.url(), Some("k"));
    assert_eq!(
        spawn_transcribe(p, wav.clone(), "whisper-1", None).wait(),
        Err(ModelError::Unauthorized("bad key".into()))
    );
    let replay = Arc::new(Provider::replay(Recording::default()));
    assert!(matches!(
        spawn_speech(replay, "x", "alloy", "tts-1", None).wait(),
        Err(ModelError::Replay(_))
    ));
}

#[test]
fn test_server_answers_cors_preflight() {
    use std::io::{Read, Write};
    let server = TestServer::script(vec![Reply::completion("ok")]);
    let mut s = std::net::TcpStream::connect(server.addr()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    write!(
        s,
        "OPTIONS /v1/chat/completions HTTP/1.1\r\nHost: x\r\nOrigin: http://localhost:8080\r\n\
         Access-Control-Request-Method: POST\r\nAccess-Control-Request-Headers: authorization, content-type\r\n\r\n"
    )
    .unwrap();
    let mut out = String::new();
    let _ = s.read_to_string(&mut out);
    assert!(out.starts_with("HTTP/1.1 204"), "{out}");
    assert!(out.contains("Access-Control-Allow-Origin: *"));
    assert!(out.contains("Access-Control-Allow-Headers: authorization, content-type"));
    assert!(out.contains("Access-Control-Allow-Methods: GET, POST, OPTIONS"));
    assert_eq!(server.count(), 0, "preflights are not calls");
    assert_eq!(server.requests().len(), 1);
    let p = provider(&server.url(), None);
    assert_eq!(run(&p, &ask("x"), false).0.expect("reply").text, "ok");
    assert_eq!(server.count(), 1);
}

#[test]
fn errors_and_keys_print_clearly() {
    let key = ApiKey::new("sk-secret-value").unwrap();
    let e = endpoint("https://api.openai.com/v1", Some("sk-secret-value"));
    assert!(!format!("{e:?}").contains("sk-secret-value"));
    assert!(!format!("{key:?}").contains("sk-secret-value"));
    assert!(!serde_json::to_string(&e)
        .unwrap()
        .contains("sk-secret-value"));
    let p = provider("not a url", Some("k"));
    assert!(
        matches!(run(&p, &ask("x"), false).0, Err(ModelError::Unreachable(m)) if m.contains("base URL"))
    );
    let ev = CallEvent::Retrying {
        attempt: 2,
        max: 3,
        wait_secs: 1.5,
        reason: "busy".into(),
    };
    assert_eq!(ev.to_string(), "retrying (attempt 2 of 3) in 1.5 s: busy");
}

#[test]
fn calls_on_separate_threads_share_one_client_with_a_keep_alive_server() {
    // Each spawned call has its own runtime; a connection pooled by one call must not be reused by the
    // next (its runtime is gone). Real servers keep connections open, so this server does too.
    let server = TestServer::keep_alive(|req, n| {
        if req.json()["stream"] == json!(true) {
            Reply::sse_deltas(&["streamed ", &n.to_string()], true)
        } else {
            Reply::completion(&format!("whole {n}"))
        }
    });
    let p = provider_with(
        &server.url(),
        Some("k"),
        ClientOptions {
            max_attempts: 1,
            total_timeout: Duration::from_secs(3),
            ..fast()
        },
    );
    for n in 0..4 {
        let stream = n % 2 == 1;
        let (r, _) = run(&p, &ask("x"), stream);
        let want = if stream {
            format!("streamed {n}")
        } else {
            format!("whole {n}")
        };
        assert_eq!(r.expect("reply").text, want);
    }
    assert_eq!(server.count(), 4);
}

#[test]
fn token_usage_is_read_from_whole_and_streamed_replies_and_kept_in_recordings() {
    // A whole reply with `usage`.
    let mut whole = json!({
        "model": "test-model",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": "ok"}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 120, "completion_tokens": 7, "total_tokens": 127}
    });
    // A stream whose last chunk (empty choices) carries `usage`, as OpenAI sends with include_usage.
    let usage_chunk = format!(
        "data: {}\n\n",
        json!({"model": "test-model", "choices": [],
               "usage": {"prompt_tokens": 50, "completion_tokens": 3, "total_tokens": 53}})
    );
    let stream = Reply::stream_raw(vec![
        Reply::delta_event(Some("Pick"), None).into_bytes(),
        Reply::delta_event(Some(" up"), Some("stop")).into_bytes(),
        usage_chunk.into_bytes(),
        b"data: [DONE]\n\n".to_vec(),
    ]);
    let plain = Reply::completion("no usage");
    let server = TestServer::script(vec![Reply::json(200, whole.clone()), stream, plain]);
    let p = provider(&server.url(), Some("k"));
    let log_p = Provider::recording(p, "test");
    let rec_p = Arc::new(log_p.0);

    let (r, _) = run(&rec_p, &ask("whole"), false);
    let u = r.expect("reply").usage.expect("usage of a whole reply");
    assert_eq!(
        (u.prompt_tokens, u.completion_tokens, u.total_tokens),
        (Some(120), Some(7), Some(127))
    );
    assert_eq!(u.total(), Some(127));
    let c = &server.calls()[0];
    assert_eq!(
        c.json().get("stream_options"),
        None,
        "only streams ask for usage"
    );

    let (r, _) = run(&rec_p, &ask("streamed"), true);
    let reply = r.expect("reply");
    assert_eq!(reply.text, "Pick up");
    assert_eq!(reply.usage.and_then(|u| u.total()), Some(53));
    let c = &server.calls()[1];
    assert_eq!(c.json()["stream_options"], json!({"include_usage": true}));

    let (r, _) = run(&rec_p, &ask("plain"), false);
    assert_eq!(
        r.expect("reply").usage,
        None,
        "no usage given, none made up"
    );

    // Recorded and replayed with the counts; an old recording without them still loads.
    let rec = log_p.1.lock().unwrap().clone();
    let json_text = rec.to_json_string();
    assert!(json_text.contains("\"total_tokens\": 127"), "{json_text}");
    let back = Recording::from_json_str(&json_text).expect("parse");
    assert_eq!(back, rec);
    let replay = Arc::new(Provider::replay(back));
    let (r, _) = run(&replay, &ask("streamed"), true);
    assert_eq!(r.expect("replayed").usage.and_then(|u| u.total()), Some(53));
    let old = r#"{"note": "old", "exchanges": [{"request": {"messages": [{"role": "user", "parts": [{"type": "text", "text": "hi"}]}]}, "reply": {"text": "hello", "model": "m"}}]}"#;
    let old = Recording::from_json_str(old).expect("an old recording loads");
    assert_eq!(old.exchanges[0].reply.usage, None);

    // Only prompt and completion counts: the total is their sum; no count at all is no usage.
    whole["usage"] = json!({"prompt_tokens": 10, "completion_tokens": 2});
    let r = bt_builder::model::parse_completion(whole.to_string().as_bytes(), "m").unwrap();
    assert_eq!(r.usage.and_then(|u| u.total()), Some(12));
    whole["usage"] = json!({});
    let r = bt_builder::model::parse_completion(whole.to_string().as_bytes(), "m").unwrap();
    assert_eq!(r.usage, None);
}

#[test]
fn a_server_that_refuses_stream_options_gets_the_stream_again_without_them() {
    // An older Azure API version answers 400 to a field it does not know; the call goes out once more
    // without `stream_options`, and any other 400 still fails at once.
    let refusal = Reply::error(
        400,
        "Unrecognized request argument supplied: stream_options",
    );
    let server = TestServer::script(vec![refusal, Reply::sse_deltas(&["Pick", " up"], true)]);
    let p = provider(&server.url(), Some("k"));
    let (r, _) = run(&p, &ask("streamed"), true);
    assert_eq!(r.expect("reply after the second try").text, "Pick up");
    let calls = server.calls();
    assert_eq!(calls.len(), 2);
    assert!(calls[0].json().get("stream_options").is_some());
    assert_eq!(calls[1].json().get("stream_options"), None);
    assert_eq!(calls[1].json()["stream"], json!(true));

    let server = TestServer::script(vec![Reply::error(400, "messages: too long")]);
    let p = provider(&server.url(), Some("k"));
    let (r, _) = run(&p, &ask("streamed"), true);
    assert!(r.is_err());
    assert_eq!(server.calls().len(), 1, "other 400s are not sent again");
}
