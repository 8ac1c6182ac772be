//! A local OpenAI-compatible test server on `std::net` and threads (no dependencies).
//!
//! It binds `127.0.0.1:0`, records every request (method, path with query, headers, body) and answers each
//! with a [`Reply`] from a handler closure or a script. Replies can be JSON with any status and headers,
//! server-sent-event streams with delays between chunks, streams that stop without `[DONE]`, stalls
//! (headers and a chunk, then silence), slow starts, raw bytes (invalid UTF-8, huge bodies), or a dropped
//! connection. Every reply carries `Access-Control-Allow-Origin: *` and `OPTIONS` preflights are answered,
//! so a page in a browser may call it too. Connections close after one request, or stay open
//! ([`TestServer::keep_alive`]).
//!
//! ```ignore
//! let server = TestServer::script(vec![Reply::error(500, "busy"), Reply::completion("hi")]);
//! // point an Endpoint at server.url() ...
//! assert_eq!(server.count(), 2);
//! ```

use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One request the server received.
#[derive(Debug, Clone)]
pub struct Request {
    /// `GET`, `POST`, `OPTIONS`, ...
    pub method: String,
    /// The request target: path and query, e.g. `/v1/chat/completions?api-version=2024-10-21`.
    pub path: String,
    /// Header names lowercased, in order.
    pub headers: Vec<(String, String)>,
    /// The body (chunked request bodies decoded).
    pub body: Vec<u8>,
}

impl Request {
    /// The first header with this (case-insensitive) name.
    pub fn header(&self, name: &str) -> Option<&str> {
        let name = name.to_ascii_lowercase();
        self.headers
            .iter()
            .find(|(k, _)| *k == name)
            .map(|(_, v)| v.as_str())
    }

    /// The path without the query.
    pub fn path_only(&self) -> &str {
        self.path.split('?').next().unwrap_or("")
    }

    /// A query parameter's raw value.
    pub fn query(&self, key: &str) -> Option<String> {
        let q = self.path.split_once('?')?.1;
        q.split('&')
            .filter_map(|kv| kv.split_once('='))
            .find(|(k, _)| *k == key)
            .map(|(_, v)| v.to_string())
    }

    /// The body as text (lossy).
    pub fn body_text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    /// The body as JSON (`Null` when it is not JSON).
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body).unwrap_or(Value::Null)
    }

    /// The text of the last message's content (a string, or the text parts of an array joined), for
    /// handlers that answer by what was asked.
    pub fn last_message_text(&self) -> String {
        let v = self.json();
        let Some(last) = v["messages"].as_array().and_then(|m| m.last()) else {
            return String::new();
        };
        match &last["content"] {
            Value::String(s) => s.clone(),
            Value::Array(parts) => parts
                .iter()
                .filter_map(|p| p["text"].as_str())
                .collect::<Vec<_>>()
                .join("\n"),
            _ => String::new(),
        }
    }
}

/// How the body's end is marked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    /// `Content-Length` of all chunks together.
    Length,
    /// `Transfer-Encoding: chunked`, one HTTP chunk per reply chunk (what streaming servers do).
    Chunked,
    /// No length: the body ends when the connection closes.
    Close,
}

/// One scripted answer.
#[derive(Debug, Clone)]
pub struct Reply {
    /// The status code.
    pub status: u16,
    /// Extra headers (`Content-Type` among them).
    pub headers: Vec<(String, String)>,
    /// Silence before the status line (a slow server).
    pub delay: Duration,
    /// The body in pieces, each sent after its delay.
    pub chunks: Vec<(Duration, Vec<u8>)>,
    /// How the body's end is marked.
    pub framing: Framing,
    /// Silence after the last chunk before the body is ended (a stall).
    pub hang: Duration,
    /// Close the connection without ending a chunked body properly (a broken stream).
    pub end_abruptly: bool,
    /// Close the connection without sending anything at all.
    pub drop_connection: bool,
}

impl Reply {
    /// A body of raw bytes with a content type, sent with a `Content-Length`.
    pub fn raw(status: u16, content_type: &str, body: impl Into<Vec<u8>>) -> Reply {
        Reply {
            status,
            headers: vec![("Content-Type".into(), content_type.into())],
            delay: Duration::ZERO,
            chunks: vec![(Duration::ZERO, body.into())],
            framing: Framing::Length,
            hang: Duration::ZERO,
            end_abruptly: false,
            drop_connection: false,
        }
    }

    /// A JSON body.
    pub fn json(status: u16, value: Value) -> Reply {
        Reply::raw(status, "application/json", value.to_string())
    }

    /// A plain-text body.
    pub fn text(status: u16, text: &str) -> Reply {
        Reply::raw(status, "text/plain; charset=utf-8", text)
    }

    /// A successful non-streamed chat completion with this text.
    pub fn completion(text: &str) -> Reply {
        Reply::json(
            200,
            json!({
                "id": "chatcmpl-test",
                "object": "chat.completion",
                "created": 0,
                "model": "test-model",
                "choices": [{
                    "index": 0,
                    "message": {"role": "assistant", "content": text},
                    "finish_reason": "stop"
                }]
            }),
        )
    }

    /// An OpenAI-style error body: `{"error": {"message", "type", "code"}}`.
    pub fn error(status: u16, message: &str) -> Reply {
        Reply::json(
            status,
            json!({"error": {"message": message, "type": "test_error", "param": null, "code": null}}),
        )
    }

    /// A `text/event-stream` body of raw pieces, one HTTP chunk each.
    pub fn stream_raw(chunks: Vec<Vec<u8>>) -> Reply {
        Reply {
            status: 200,
            headers: vec![
                ("Content-Type".into(), "text/event-stream".into()),
                ("Cache-Control".into(), "no-cache".into()),
            ],
            delay: Duration::ZERO,
            chunks: chunks.into_iter().map(|c| (Duration::ZERO, c)).collect(),
            framing: Framing::Chunked,
            hang: Duration::ZERO,
            end_abruptly: false,
            drop_connection: false,
        }
    }

    /// One streamed chat-completion event (`data: {...}\n\n`) with a text delta and a finish reason.
    pub fn delta_event(content: Option<&str>, finish_reason: Option<&str>) -> String {
        let delta = match content {
            Some(c) => json!({"content": c}),
            None => json!({}),
        };
        let v = json!({
            "id": "chatcmpl-test",
            "object": "chat.completion.chunk",
            "created": 0,
            "model": "test-model",
            "choices": [{"index": 0, "delta": delta, "finish_reason": finish_reason}]
        });
        format!("data: {v}\n\n")
    }

    /// A streamed chat completion: a role event, one event per piece, then (with `finish`) an event with
    /// `finish_reason: "stop"` and `data: [DONE]`. Without `finish` the stream just ends (cut off).
    pub fn sse_deltas(pieces: &[&str], finish: bool) -> Reply {
        let mut chunks = vec![format!(
            "data: {}\n\n",
            json!({"id": "chatcmpl-test", "object": "chat.completion.chunk", "model": "test-model",
                   "choices": [{"index": 0, "delta": {"role": "assistant"}, "finish_reason": null}]})
        )
        .into_bytes()];
        for p in pieces {
            chunks.push(Reply::delta_event(Some(p), None).into_bytes());
        }
        if finish {
            chunks.push(Reply::delta_event(None, Some("stop")).into_bytes());
            chunks.push(b"data: [DONE]\n\n".to_vec());
        }
        Reply::stream_raw(chunks)
    }

    /// Closes the connection without answering.
    pub fn dropped() -> Reply {
        Reply {
            drop_connection: true,
            ..Reply::raw(200, "text/plain", "")
        }
    }

    /// Adds a header.
    pub fn header(mut self, name: &str, value: &str) -> Reply {
        self.headers.push((name.into(), value.into()));
        self
    }

    /// Waits this long before answering at all.
    pub fn delay(mut self, d: Duration) -> Reply {
        self.delay = d;
        self
    }

    /// Waits this long before each chunk after the first.
    pub fn chunk_delay(mut self, d: Duration) -> Reply {
        for (i, c) in self.chunks.iter_mut().enumerate() {
            if i > 0 {
                c.0 = d;
            }
        }
        self
    }

    /// Stays silent this long after the last chunk (a stalled stream).
    pub fn hang(mut self, d: Duration) -> Reply {
        self.hang = d;
        self
    }

    /// Sets the framing.
    pub fn framing(mut self, f: Framing) -> Reply {
        self.framing = f;
        self
    }

    /// Ends the connection without the closing zero-length chunk.
    pub fn abrupt(mut self) -> Reply {
        self.end_abruptly = true;
        self
    }
}

/// Answers a request; the number counts the non-preflight requests from 0.
pub type Handler = Arc<dyn Fn(&Request, usize) -> Reply + Send + Sync>;

/// A running test server; it stops when dropped (connections still sleeping end on their own shortly).
pub struct TestServer {
    addr: SocketAddr,
    log: Arc<Mutex<Vec<Request>>>,
    stop: Arc<AtomicBool>,
    accept: Option<JoinHandle<()>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Sleeps `d`, in short steps so a stopped server does not hold its threads for long.
fn nap(d: Duration, stop: &AtomicBool) {
    let end = Instant::now() + d;
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if now >= end {
            break;
        }
        std::thread::sleep((end - now).min(Duration::from_millis(10)));
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        204 => "No Content",
        400 => "Bad Request",
        401 => "Unauthorized",
        403 => "Forbidden",
        404 => "Not Found",
        429 => "Too Many Requests",
        500 => "Internal Server Error",
        502 => "Bad Gateway",
        503 => "Service Unavailable",
        _ => "Status",
    }
}

/// Reads one request; `None` when the peer sent nothing usable.
fn read_request(stream: &TcpStream) -> Option<Request> {
    let mut r = BufReader::new(stream.try_clone().ok()?);
    let mut line = String::new();
    r.read_line(&mut line).ok()?;
    let mut words = line.split_whitespace();
    let method = words.next()?.to_string();
    let path = words.next()?.to_string();
    let mut headers = Vec::new();
    loop {
        let mut h = String::new();
        if r.read_line(&mut h).ok()? == 0 {
            return None;
        }
        let h = h.trim_end_matches(['\r', '\n']);
        if h.is_empty() {
            break;
        }
        if let Some((k, v)) = h.split_once(':') {
            headers.push((k.trim().to_ascii_lowercase(), v.trim().to_string()));
        }
    }
    let get = |k: &str| headers.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
    let mut body = Vec::new();
    if get("transfer-encoding").is_some_and(|v| v.to_ascii_lowercase().contains("chunked")) {
        loop {
            let mut size = String::new();
            r.read_line(&mut size).ok()?;
            let n = usize::from_str_radix(size.trim().split(';').next()?.trim(), 16).ok()?;
            let mut chunk = vec![0; n + 2];
            r.read_exact(&mut chunk).ok()?;
            if n == 0 {
                break;
            }
            body.extend_from_slice(&chunk[..n]);
        }
    } else if let Some(n) = get("content-length").and_then(|v| v.parse::<usize>().ok()) {
        body = vec![0; n];
        r.read_exact(&mut body).ok()?;
    }
    Some(Request {
        method,
        path,
        headers,
        body,
    })
}

fn write_reply(
    mut s: &TcpStream,
    reply: &Reply,
    stop: &AtomicBool,
    keep_alive: bool,
) -> std::io::Result<()> {
    nap(reply.delay, stop);
    if reply.drop_connection {
        return Ok(());
    }
    let mut head = format!("HTTP/1.1 {} {}\r\n", reply.status, reason(reply.status));
    for (k, v) in &reply.headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("Access-Control-Allow-Origin: *\r\nAccess-Control-Expose-Headers: *\r\n");
    head.push_str(if keep_alive {
        "Connection: keep-alive\r\n"
    } else {
        "Connection: close\r\n"
    });
    match reply.framing {
        Framing::Length => {
            let n: usize = reply.chunks.iter().map(|c| c.1.len()).sum();
            head.push_str(&format!("Content-Length: {n}\r\n"));
        }
        Framing::Chunked => head.push_str("Transfer-Encoding: chunked\r\n"),
        Framing::Close => {}
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes())?;
    s.flush()?;
    for (delay, bytes) in &reply.chunks {
        nap(*delay, stop);
        if reply.framing == Framing::Chunked {
            if bytes.is_empty() {
                continue;
            }
            s.write_all(format!("{:x}\r\n", bytes.len()).as_bytes())?;
            s.write_all(bytes)?;
            s.write_all(b"\r\n")?;
        } else {
            s.write_all(bytes)?;
        }
        s.flush()?;
    }
    nap(reply.hang, stop);
    if reply.framing == Framing::Chunked && !reply.end_abruptly {
        s.write_all(b"0\r\n\r\n")?;
    }
    s.flush()
}

/// What every connection thread shares.
#[derive(Clone)]
struct Shared {
    handler: Handler,
    log: Arc<Mutex<Vec<Request>>>,
    counter: Arc<AtomicUsize>,
    stop: Arc<AtomicBool>,
    keep_alive: bool,
}

fn serve(stream: TcpStream, sh: Shared) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    loop {
        let Some(req) = read_request(&stream) else {
            return;
        };
        lock(&sh.log).push(req.clone());
        let reply = if req.method.eq_ignore_ascii_case("OPTIONS") {
            let allow = req
                .header("access-control-request-headers")
                .unwrap_or("authorization, content-type, api-key")
                .to_string();
            Reply::raw(204, "text/plain", "")
                .header("Access-Control-Allow-Methods", "GET, POST, OPTIONS")
                .header("Access-Control-Allow-Headers", &allow)
                .header("Access-Control-Max-Age", "600")
        } else {
            let n = sh.counter.fetch_add(1, Ordering::SeqCst);
            (sh.handler)(&req, n)
        };
        // Only a body with a known end can share its connection with the next request.
        let keep = sh.keep_alive
            && reply.framing != Framing::Close
            && !reply.end_abruptly
            && !reply.drop_connection;
        if write_reply(&stream, &reply, &sh.stop, keep).is_err() || !keep {
            break;
        }
    }
    let _ = stream.shutdown(Shutdown::Write);
    // Let the client read everything before the socket closes (a close with unread request bytes would
    // reset the connection and lose the reply).
    let mut sink = [0u8; 1024];
    let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
    let mut s = &stream;
    while let Ok(n) = s.read(&mut sink) {
        if n == 0 {
            break;
        }
    }
}

impl TestServer {
    /// Starts a server that answers every request with `handler(request, index)`, one request per
    /// connection (`Connection: close`).
    pub fn start(handler: impl Fn(&Request, usize) -> Reply + Send + Sync + 'static) -> TestServer {
        TestServer::launch(Arc::new(handler), false)
    }

    /// Like [`TestServer::start`], but connections stay open for further requests (`Connection:
    /// keep-alive`, as real servers do), except after bodies that end by closing.
    pub fn keep_alive(
        handler: impl Fn(&Request, usize) -> Reply + Send + Sync + 'static,
    ) -> TestServer {
        TestServer::launch(Arc::new(handler), true)
    }

    fn launch(handler: Handler, keep_alive: bool) -> TestServer {
        let listener =
            TcpListener::bind("127.0.0.1:0").expect("bind a local port for the test server");
        let addr = listener.local_addr().expect("local address");
        let log = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let shared = Shared {
            handler,
            log: log.clone(),
            counter: Arc::new(AtomicUsize::new(0)),
            stop: stop.clone(),
            keep_alive,
        };
        let accept = std::thread::spawn(move || {
            for conn in listener.incoming() {
                if shared.stop.load(Ordering::SeqCst) {
                    break;
                }
                let Ok(conn) = conn else { continue };
                let sh = shared.clone();
                std::thread::spawn(move || serve(conn, sh));
            }
        });
        TestServer {
            addr,
            log,
            stop,
            accept: Some(accept),
        }
    }

    /// Starts a server that answers the n-th request with `replies[n]`, the last reply repeating.
    pub fn script(replies: Vec<Reply>) -> TestServer {
        TestServer::start(move |_, n| {
            replies
                .get(n)
                .or(replies.last())
                .cloned()
                .unwrap_or_else(|| Reply::error(500, "the test script is empty"))
        })
    }

    /// The base URL of the API: `http://127.0.0.1:PORT/v1`.
    pub fn url(&self) -> String {
        format!("{}/v1", self.origin())
    }

    /// `http://127.0.0.1:PORT`.
    pub fn origin(&self) -> String {
        format!("http://{}", self.addr)
    }

    /// The socket address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Every request received so far, preflights included.
    pub fn requests(&self) -> Vec<Request> {
        lock(&self.log).clone()
    }

    /// The requests received so far, preflights left out.
    pub fn calls(&self) -> Vec<Request> {
        self.requests()
            .into_iter()
            .filter(|r| !r.method.eq_ignore_ascii_case("OPTIONS"))
            .collect()
    }

    /// How many non-preflight requests arrived.
    pub fn count(&self) -> usize {
        self.calls().len()
    }

    /// A base URL on which nothing listens (a port bound and released), for "connection refused".
    pub fn closed_url() -> String {
        let l = TcpListener::bind("127.0.0.1:0").expect("bind a local port");
        let port = l.local_addr().expect("local address").port();
        drop(l);
        format!("http://127.0.0.1:{port}/v1")
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
        if let Some(t) = self.accept.take() {
            let _ = t.join();
        }
    }
}
