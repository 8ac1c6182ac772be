//! Voice: WAV encoding and decoding, the push-to-talk machine and read-aloud against the local
//! OpenAI-compatible test server, and the cpal devices on a machine without a sound card. No test needs
//! a microphone or speakers: audio goes in through fake inputs and out through fake outputs.

use crate::support::openai_server::{Reply, Request, TestServer};
use bt_builder::model::{ApiKey, ClientOptions, Endpoint, OpenAiClient, Provider, Recording};
use bt_builder::voice::{
    decode_wav, encode_wav, resample, transcription_wav, AudioClip, AudioInput, AudioOutput,
    ClipInput, CpalInput, CpalOutput, PttState, PushToTalk, Speaker, SpeakerState, VoiceError,
    DEFAULT_SPEECH_MODEL, DEFAULT_VOICE, MAX_SPEECH_CHARS, TRANSCRIBE_SAMPLE_RATE,
};
use serde_json::json;
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;
use std::task::Poll;
use std::time::{Duration, Instant};

/// One attempt, short limits: failures show at once.
fn provider(url: &str) -> Arc<Provider> {
    let options = ClientOptions {
        total_timeout: Duration::from_secs(10),
        stall_timeout: Duration::from_secs(5),
        max_attempts: 1,
        backoff: Duration::from_millis(10),
        max_wait: Duration::from_millis(50),
        jitter_seed: 3,
        ..ClientOptions::default()
    };
    let endpoint = Endpoint::new(url, "test-model", ApiKey::new("k-voice"));
    Arc::new(Provider::OpenAi(OpenAiClient::with_options(
        endpoint, options,
    )))
}

/// A sine tone, mono.
fn tone(freq: f32, seconds: f32, rate: u32, amplitude: f32) -> AudioClip {
    let n = (seconds * rate as f32) as usize;
    let samples = (0..n)
        .map(|i| amplitude * (std::f32::consts::TAU * freq * i as f32 / rate as f32).sin())
        .collect();
    AudioClip::new(samples, rate)
}

/// Polls the machine until `done` or 10 s; returns the texts `poll` handed out.
fn drive(ptt: &mut PushToTalk, done: impl Fn(&PushToTalk) -> bool) -> Vec<String> {
    let end = Instant::now() + Duration::from_secs(10);
    let mut texts = Vec::new();
    loop {
        if let Some(t) = ptt.poll() {
            texts.push(t);
        }
        if done(ptt) || Instant::now() > end {
            return texts;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The bytes of the multipart part named `name`.
fn multipart_part(req: &Request, name: &str) -> Option<Vec<u8>> {
    let ct = req.header("content-type")?;
    let boundary = format!("--{}", ct.split("boundary=").nth(1)?.trim_matches('"'));
    let body = &req.body;
    let find = |hay: &[u8], needle: &[u8], from: usize| {
        hay.get(from..)?
            .windows(needle.len())
            .position(|w| w == needle)
            .map(|p| p + from)
    };
    let mut at = 0;
    while let Some(start) = find(body, boundary.as_bytes(), at) {
        let head_start = start + boundary.len();
        let head_end = find(body, b"\r\n\r\n", head_start)?;
        let head = String::from_utf8_lossy(&body[head_start..head_end]).to_string();
        let data_start = head_end + 4;
        let data_end = find(body, format!("\r\n{boundary}").as_bytes(), data_start)?;
        if head.contains(&format!("name=\"{name}\"")) {
            return Some(body[data_start..data_end].to_vec());
        }
        at = data_end;
    }
    None
}

#[test]
fn wav_round_trip_is_16_bit_mono_at_the_clip_rate() {
    let clip = tone(440.0, 0.5, 48_000, 0.5);
    let wav = encode_wav(&clip).expect("encode");
    assert_eq!(&wav[0..4], b"RIFF");
    assert_eq!(&wav[8..12], b"WAVE");
    let spec = hound::WavReader::new(std::io::Cursor::new(&wav))
        .expect("hound reads it")
        .spec();
    assert_eq!(
        (spec.channels, spec.sample_rate, spec.bits_per_sample),
        (1, 48_000, 16)
    );
    assert_eq!(spec.sample_format, hound::SampleFormat::Int);
    assert_eq!(wav.len(), 44 + clip.samples.len() * 2);

    let back = decode_wav(&wav).expect("decode");
    assert_eq!(back.sample_rate, 48_000);
    assert_eq!(back.samples.len(), clip.samples.len());
    let worst = clip
        .samples
        .iter()
        .zip(&back.samples)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1.0 / 16_000.0, "16-bit quantisation only: {worst}");
    assert!((back.seconds() - 0.5).abs() < 1e-9);

    // Out-of-range and non-finite samples are clamped / silenced, not an error.
    let wild = AudioClip::new(vec![2.0, -3.0, f32::NAN, f32::INFINITY, 0.25], 8_000);
    let back = decode_wav(&encode_wav(&wild).unwrap()).unwrap();
    let r = |x: f32| (x * 1000.0).round() / 1000.0;
    assert_eq!(
        back.samples.iter().map(|&s| r(s)).collect::<Vec<_>>(),
        vec![1.0, -1.0, 0.0, 0.0, 0.25]
    );
    assert_eq!(
        encode_wav(&AudioClip::new(vec![0.0], 0)),
        Err(VoiceError::Wav("the sample rate is 0".into()))
    );
    // A WAV file can stand in for the microphone.
    let mut input = ClipInput::from_wav(&wav).expect("a WAV input");
    assert!(input.start().is_ok());
    assert!((input.seconds() - 0.5).abs() < 1e-9);
    match input.stop() {
        Poll::Ready(Ok(c)) => assert_eq!(c.samples.len(), 24_000),
        other => panic!("{other:?}"),
    }
    assert_eq!(input.stop(), Poll::Ready(Err(VoiceError::NotRecording)));
    assert!(ClipInput::from_wav(b"nope").is_err());
    // An empty clip is a valid, empty WAV file.
    let empty = decode_wav(&encode_wav(&AudioClip::new(Vec::new(), 16_000)).unwrap()).unwrap();
    assert!(empty.samples.is_empty());
}

#[test]
fn decoding_downmixes_any_format_and_tolerates_streamed_headers() {
    // Stereo 24-bit: left +0.5, right -0.25 → mono 0.125.
    let mut cursor = std::io::Cursor::new(Vec::new());
    {
        let spec = hound::WavSpec {
            channels: 2,
            sample_rate: 22_050,
            bits_per_sample: 24,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
        for _ in 0..100 {
            w.write_sample(1i32 << 22).unwrap();
            w.write_sample(-(1i32 << 21)).unwrap();
        }
        w.finalize().unwrap();
    }
    let clip = decode_wav(cursor.get_ref()).unwrap();
    assert_eq!(clip.sample_rate, 22_050);
    assert_eq!(clip.samples.len(), 100);
    assert!(clip.samples.iter().all(|s| (s - 0.125).abs() < 1e-6));

    // 32-bit float, three channels.
    let mut cursor = std::io::Cursor::new(Vec::new());
    {
        let spec = hound::WavSpec {
            channels: 3,
            sample_rate: 24_000,
            bits_per_sample: 32,
            sample_format: hound::SampleFormat::Float,
        };
        let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
        for _ in 0..10 {
            for s in [0.3f32, 0.3, 0.3] {
                w.write_sample(s).unwrap();
            }
        }
        w.finalize().unwrap();
    }
    let clip = decode_wav(cursor.get_ref()).unwrap();
    assert_eq!((clip.sample_rate, clip.samples.len()), (24_000, 10));
    assert!(clip.samples.iter().all(|s| (s - 0.3).abs() < 1e-6));

    // A streamed reply: RIFF and data lengths unknown (0xFFFFFFFF), as servers write before they know.
    let wav = encode_wav(&tone(200.0, 0.1, 24_000, 0.4)).unwrap();
    let mut streamed = wav.clone();
    streamed[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
    streamed[40..44].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_eq!(decode_wav(&streamed).unwrap(), decode_wav(&wav).unwrap());
    // Data length 0 (another way of saying "unknown").
    let mut zero = wav.clone();
    zero[40..44].copy_from_slice(&0u32.to_le_bytes());
    assert_eq!(decode_wav(&zero).unwrap().samples.len(), 2_400);
    // Cut off mid-sample: the whole samples before the cut.
    let cut = &wav[..wav.len() - 3];
    assert_eq!(decode_wav(cut).unwrap().samples.len(), 2_400 - 2);

    // Not WAV at all: an error, never a panic.
    for junk in [
        &b""[..],
        b"RIFF",
        b"RIFF\x24\x00\x00\x00WAVE",
        b"RIFF\xff\xff\xff\xffWAVEfmt \xff\xff\xff\xff",
        b"{\"error\": \"nope\"}",
        &[0u8; 64][..],
    ] {
        assert!(
            matches!(decode_wav(junk), Err(VoiceError::Wav(_))),
            "{junk:?}"
        );
    }
    // Every header byte set to odd values (zero channels, huge lengths, unknown formats, 0 Hz): an
    // error or a clip, never a panic.
    let stereo = {
        let mut cursor = std::io::Cursor::new(Vec::new());
        let spec = hound::WavSpec {
            channels: 2,
            sample_rate: 8_000,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
        for i in 0..64i16 {
            w.write_sample(i * 100).unwrap();
        }
        w.finalize().unwrap();
        cursor.into_inner()
    };
    for base in [&wav, &stereo] {
        for at in 0..48.min(base.len()) {
            for v in [0u8, 1, 2, 3, 7, 8, 0x10, 0x18, 0x20, 0x7f, 0x80, 0xfe, 0xff] {
                let mut bad = base.clone();
                bad[at] = v;
                let _ = decode_wav(&bad);
                let _ = decode_wav(&bad[..bad.len() / 2]);
            }
        }
    }
    let msg = decode_wav(b"ID3 an mp3 file").unwrap_err().to_string();
    assert!(msg.starts_with("the audio is not usable WAV: "), "{msg}");
}

#[test]
fn uploads_are_resampled_to_16_khz() {
    let clip = tone(440.0, 1.0, 48_000, 0.5);
    let down = resample(&clip.samples, 48_000, 16_000);
    assert_eq!(down.len(), 16_000);
    // A 440 Hz tone keeps (nearly) its amplitude through the box filter.
    let peak = down.iter().fold(0.0f32, |m, s| m.max(s.abs()));
    assert!((0.45..=0.5).contains(&peak), "{peak}");
    let up = resample(&down, 16_000, 44_100);
    assert_eq!(up.len(), 44_100);
    assert_eq!(resample(&[0.1, 0.2], 0, 16_000), vec![0.1, 0.2]);
    assert!(resample(&[], 48_000, 16_000).is_empty());
    assert_eq!(resample(&[0.5], 48_000, 8_000), vec![0.5]);

    let wav = transcription_wav(&clip).unwrap();
    let sent = decode_wav(&wav).unwrap();
    assert_eq!(
        (sent.sample_rate, sent.samples.len()),
        (TRANSCRIBE_SAMPLE_RATE, 16_000)
    );
    // A slower clip keeps its rate.
    let slow = tone(300.0, 0.5, 8_000, 0.5);
    assert_eq!(
        decode_wav(&transcription_wav(&slow).unwrap())
            .unwrap()
            .sample_rate,
        8_000
    );
}

#[test]
fn push_to_talk_sends_the_recording_and_returns_the_text() {
    let server = TestServer::start(|req, _| match req.path_only() {
        "/v1/audio/transcriptions" => {
            Reply::json(200, json!({"text": "  bring me a cup of tea  "}))
        }
        _ => Reply::error(404, "no route"),
    });
    let clip = tone(440.0, 1.5, 48_000, 0.3);
    let mut ptt = PushToTalk::new(
        Box::new(ClipInput::new(clip)),
        Some(provider(&server.url())),
    );
    ptt.set_model("test-whisper");
    assert_eq!(ptt.state(), PttState::Idle);
    assert_eq!(ptt.unavailable(), None);
    assert!(
        ptt.status_text().starts_with("push to talk: hold to speak"),
        "{}",
        ptt.status_text()
    );

    assert!(ptt.press());
    assert_eq!(ptt.state(), PttState::Recording);
    assert!(ptt.is_busy());
    assert_eq!(ptt.status_text(), "recording 1.5 s");
    assert!(ptt.level() > 0.1);
    assert!(!ptt.press(), "a second press while recording is ignored");
    ptt.release();
    assert_eq!(ptt.state(), PttState::Transcribing);
    assert_eq!(ptt.status_text(), "transcribing…");
    assert!((ptt.seconds() - 1.5).abs() < 1e-6);

    let texts = drive(&mut ptt, |p| !p.is_busy());
    assert_eq!(texts, vec!["bring me a cup of tea".to_string()]);
    assert_eq!(ptt.state(), PttState::Done("bring me a cup of tea".into()));
    assert_eq!(ptt.status_text(), "heard: bring me a cup of tea");
    assert_eq!(ptt.poll(), None, "the text is handed out once");

    let calls = server.calls();
    assert_eq!(calls.len(), 1);
    let req = &calls[0];
    assert_eq!(req.method, "POST");
    assert_eq!(req.path, "/v1/audio/transcriptions");
    assert_eq!(req.header("authorization"), Some("Bearer k-voice"));
    assert!(req
        .header("content-type")
        .unwrap_or("")
        .starts_with("multipart/form-data; boundary="));
    let has = |needle: &[u8]| req.body.windows(needle.len()).any(|w| w == needle);
    assert!(has(b"name=\"file\"; filename=\"audio.wav\""));
    assert!(has(b"Content-Type: audio/wav"));
    assert_eq!(
        multipart_part(req, "model").as_deref(),
        Some(&b"test-whisper"[..])
    );
    let wav = multipart_part(req, "file").expect("a file part");
    let spec = hound::WavReader::new(std::io::Cursor::new(&wav))
        .unwrap()
        .spec();
    assert_eq!(
        (spec.channels, spec.sample_rate, spec.bits_per_sample),
        (1, 16_000, 16)
    );
    let sent = decode_wav(&wav).unwrap();
    assert_eq!(sent.samples.len(), 24_000, "1.5 s at 16 kHz");
    assert!(sent.peak() > 0.25);

    // Pressing again starts a new recording (the old result is forgotten).
    assert!(ptt.press());
    ptt.cancel();
    assert_eq!(ptt.state(), PttState::Idle);
    assert_eq!(server.count(), 1, "a cancelled recording is not sent");
}

#[test]
fn transcription_errors_carry_the_servers_message() {
    let cases = [
        (
            Reply::error(500, "the GPU is on fire"),
            "transcription failed: the model server answered HTTP 500: the GPU is on fire",
        ),
        (
            Reply::error(400, "Invalid file format."),
            "transcription failed: the model server answered HTTP 400: Invalid file format.",
        ),
        (
            Reply::error(401, "bad key"),
            "transcription failed: the model server refused the API key (check the key and base URL): bad key",
        ),
        (
            Reply::json(200, json!({"text": "   "})),
            "nothing was understood: the transcription is empty",
        ),
    ];
    for (reply, expected) in cases {
        let server = TestServer::script(vec![reply]);
        let mut ptt = PushToTalk::new(
            Box::new(ClipInput::new(tone(300.0, 0.5, 16_000, 0.5))),
            Some(provider(&server.url())),
        );
        assert!(ptt.press());
        ptt.release();
        let texts = drive(&mut ptt, |p| !p.is_busy());
        assert!(texts.is_empty());
        assert_eq!(ptt.state(), PttState::Failed(expected.into()));
        assert_eq!(ptt.status_text(), expected);
    }

    // Nobody listening.
    let mut ptt = PushToTalk::new(
        Box::new(ClipInput::new(tone(300.0, 0.5, 16_000, 0.5))),
        Some(provider(&TestServer::closed_url())),
    );
    ptt.press();
    ptt.release();
    drive(&mut ptt, |p| !p.is_busy());
    let s = ptt.status_text();
    assert!(
        s.starts_with("transcription failed: cannot reach the model server: "),
        "{s}"
    );
}

#[test]
fn push_to_talk_says_why_it_cannot_work() {
    let clip = tone(300.0, 1.0, 16_000, 0.5);
    // No model server configured.
    let mut ptt = PushToTalk::new(Box::new(ClipInput::new(clip.clone())), None);
    let why = "no model server configured: set a base URL and model in the model settings";
    assert_eq!(ptt.unavailable().as_deref(), Some(why));
    assert_eq!(ptt.status_text(), format!("voice input unavailable: {why}"));
    assert!(!ptt.press());
    assert_eq!(
        ptt.state(),
        PttState::Failed(format!("voice input unavailable: {why}"))
    );

    // A replay provider has no audio.
    let replay = Arc::new(Provider::replay(Recording::default()));
    let ptt = PushToTalk::new(Box::new(ClipInput::new(clip)), Some(replay));
    assert_eq!(
        ptt.unavailable().as_deref(),
        Some("voice input needs a model server: a replay recording has no audio")
    );

    // Too short, silent: nothing is sent.
    let server = TestServer::script(vec![Reply::json(200, json!({"text": "x"}))]);
    for (clip, expected) in [
        (
            tone(300.0, 0.1, 16_000, 0.5),
            "the recording is too short (0.1 s): hold the button while you speak",
        ),
        (
            AudioClip::new(vec![0.0; 16_000], 16_000),
            "the recording is silent: check that the microphone is not muted",
        ),
        (
            AudioClip::new(Vec::new(), 48_000),
            "the recording is too short (0.0 s): hold the button while you speak",
        ),
    ] {
        let mut ptt = PushToTalk::new(
            Box::new(ClipInput::new(clip)),
            Some(provider(&server.url())),
        );
        ptt.press();
        ptt.release();
        assert_eq!(ptt.state(), PttState::Failed(expected.into()));
    }
    assert_eq!(server.count(), 0);
}

/// An input like the browser's: start may fail later, stop is pending for a few polls.
struct SlowInput {
    clip: AudioClip,
    recording: bool,
    polls_until_ready: usize,
    error: Option<VoiceError>,
    cancels: Rc<RefCell<usize>>,
}

impl AudioInput for SlowInput {
    fn start(&mut self) -> Result<(), VoiceError> {
        self.recording = true;
        Ok(())
    }
    fn stop(&mut self) -> Poll<Result<AudioClip, VoiceError>> {
        self.recording = false;
        Poll::Pending
    }
    fn poll_stop(&mut self) -> Poll<Result<AudioClip, VoiceError>> {
        if self.polls_until_ready == 0 {
            Poll::Ready(Ok(self.clip.clone()))
        } else {
            self.polls_until_ready -= 1;
            Poll::Pending
        }
    }
    fn cancel(&mut self) {
        self.recording = false;
        *self.cancels.borrow_mut() += 1;
    }
    fn level(&self) -> f32 {
        0.5
    }
    fn seconds(&self) -> f64 {
        if self.recording {
            self.clip.seconds()
        } else {
            0.0
        }
    }
    fn take_error(&mut self) -> Option<VoiceError> {
        self.error.take()
    }
}

#[test]
fn pending_stops_late_errors_limits_and_cancel() {
    let server = TestServer::start(|req, _| {
        Reply::json(200, json!({"text": format!("{} bytes", req.body.len())}))
    });
    // A stop that takes a few frames (the browser decoding its recording).
    let cancels = Rc::new(RefCell::new(0));
    let mut ptt = PushToTalk::new(
        Box::new(SlowInput {
            clip: tone(300.0, 2.0, 16_000, 0.5),
            recording: false,
            polls_until_ready: 2,
            error: None,
            cancels: cancels.clone(),
        }),
        Some(provider(&server.url())),
    );
    ptt.press();
    ptt.release();
    assert_eq!(ptt.state(), PttState::Finishing);
    assert_eq!(ptt.status_text(), "finishing the recording…");
    assert!((ptt.seconds() - 2.0).abs() < 1e-9);
    assert_eq!(ptt.poll(), None);
    assert_eq!(ptt.state(), PttState::Finishing);
    ptt.poll();
    ptt.poll();
    assert_eq!(ptt.state(), PttState::Transcribing);
    let texts = drive(&mut ptt, |p| !p.is_busy());
    assert_eq!(texts.len(), 1);
    assert_eq!(server.count(), 1);

    // An error while recording (the device went away).
    let mut ptt = PushToTalk::new(
        Box::new(SlowInput {
            clip: tone(300.0, 2.0, 16_000, 0.5),
            recording: false,
            polls_until_ready: 0,
            error: Some(VoiceError::Device("unplugged".into())),
            cancels: cancels.clone(),
        }),
        Some(provider(&server.url())),
    );
    ptt.press();
    ptt.poll();
    assert_eq!(
        ptt.state(),
        PttState::Failed("recording failed: the audio device failed: unplugged".into())
    );
    assert_eq!(*cancels.borrow(), 1);

    // The length limit stops the recording by itself; only the first part is sent.
    let mut ptt = PushToTalk::new(
        Box::new(ClipInput::new(tone(300.0, 3.0, 48_000, 0.5))),
        Some(provider(&server.url())),
    );
    ptt.set_max_seconds(1.0);
    ptt.press();
    ptt.poll();
    assert_eq!(ptt.state(), PttState::Transcribing);
    assert_eq!(
        ptt.status_text(),
        "transcribing… (recording stopped at the 1 s limit)"
    );
    drive(&mut ptt, |p| !p.is_busy());
    let last = server.calls().pop().unwrap();
    let sent = decode_wav(&multipart_part(&last, "file").unwrap()).unwrap();
    assert_eq!(sent.samples.len(), 16_000);

    // Cancel while transcribing: back to idle, no text.
    let slow = TestServer::start(|_, _| {
        Reply::json(200, json!({"text": "late"})).delay(Duration::from_secs(3))
    });
    let mut ptt = PushToTalk::new(
        Box::new(ClipInput::new(tone(300.0, 1.0, 16_000, 0.5))),
        Some(provider(&slow.url())),
    );
    ptt.press();
    ptt.release();
    assert_eq!(ptt.state(), PttState::Transcribing);
    ptt.cancel();
    assert_eq!(ptt.state(), PttState::Idle);
    assert_eq!(ptt.poll(), None);
    // Toggle: press, then release.
    ptt.set_provider(Some(provider(&server.url())));
    ptt.toggle();
    assert!(ptt.is_recording());
    ptt.toggle();
    assert_eq!(ptt.state(), PttState::Transcribing);
    let texts = drive(&mut ptt, |p| !p.is_busy());
    assert_eq!(texts.len(), 1);
}

#[test]
fn cpal_devices_without_a_sound_card_say_so() {
    let mut input = CpalInput::new(60.0);
    match input.unavailable() {
        None => {
            eprintln!("this machine has a microphone: the no-device path is not exercised here");
        }
        Some(e) => {
            let msg = e.to_string();
            eprintln!("without a microphone: {msg}");
            assert!(msg.starts_with("no microphone found (cpal: "), "{msg}");
            assert!(matches!(e, VoiceError::NoMicrophone(_)));
            assert_eq!(CpalInput::probe(), Err(e.clone()));
            // Starting fails with the same message; nothing else happens.
            assert!(matches!(input.start(), Err(VoiceError::NoMicrophone(_))));
            assert_eq!(input.stop(), Poll::Ready(Err(VoiceError::NotRecording)));
            assert_eq!(input.seconds(), 0.0);
            assert_eq!(input.level(), 0.0);

            let server = TestServer::script(vec![Reply::json(200, json!({"text": "x"}))]);
            let mut ptt = PushToTalk::new(Box::new(input), Some(provider(&server.url())));
            assert_eq!(ptt.status_text(), format!("voice input unavailable: {msg}"));
            assert!(!ptt.press());
            assert_eq!(
                ptt.state(),
                PttState::Failed(format!("voice input unavailable: {msg}"))
            );
            ptt.release();
            ptt.poll();
            assert_eq!(server.count(), 0);
        }
    }

    let mut output = CpalOutput::new();
    if let Some(e) = output.unavailable() {
        let msg = e.to_string();
        eprintln!("without an audio output: {msg}");
        assert!(msg.starts_with("no audio output found (cpal: "), "{msg}");
        let wav = encode_wav(&tone(300.0, 0.1, 16_000, 0.5)).unwrap();
        assert!(matches!(output.play(&wav), Err(VoiceError::NoSpeaker(_))));
        assert!(!output.is_playing());
        output.stop();
    }
    // Bad audio is reported before any device is touched.
    assert!(matches!(output.play(b"not audio"), Err(VoiceError::Wav(_))));
}

/// What the fake output was asked to play.
#[derive(Default)]
struct Played {
    wavs: Vec<Vec<u8>>,
    playing: bool,
    stops: usize,
}

struct FakeOutput {
    played: Rc<RefCell<Played>>,
    fail: Option<VoiceError>,
}

impl AudioOutput for FakeOutput {
    fn play(&mut self, wav: &[u8]) -> Result<(), VoiceError> {
        if let Some(e) = &self.fail {
            return Err(e.clone());
        }
        let mut p = self.played.borrow_mut();
        p.wavs.push(wav.to_vec());
        p.playing = true;
        Ok(())
    }
    fn is_playing(&mut self) -> bool {
        self.played.borrow().playing
    }
    fn stop(&mut self) {
        let mut p = self.played.borrow_mut();
        p.playing = false;
        p.stops += 1;
    }
}

fn drive_speaker(s: &mut Speaker, done: impl Fn(&Speaker) -> bool) {
    let end = Instant::now() + Duration::from_secs(10);
    while !done(s) && Instant::now() < end {
        s.poll();
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn read_aloud_requests_speech_and_plays_the_wav() {
    let speech = tone(220.0, 0.4, 24_000, 0.5);
    let speech_wav = encode_wav(&speech).unwrap();
    let body = speech_wav.clone();
    let server = TestServer::start(move |req, _| match req.path_only() {
        "/v1/audio/speech" => Reply::raw(200, "audio/wav", body.clone()),
        _ => Reply::error(404, "no route"),
    });
    let played = Rc::new(RefCell::new(Played::default()));
    let mut speaker = Speaker::new(
        Box::new(FakeOutput {
            played: played.clone(),
            fail: None,
        }),
        Some(provider(&server.url())),
    );

    // Off by default: nothing is requested.
    assert!(!speaker.enabled());
    assert_eq!(speaker.state(), SpeakerState::Off);
    assert_eq!(speaker.status_text(), "read-aloud is off");
    assert!(!speaker.speak("Here is your cup."));
    assert_eq!(server.count(), 0);

    speaker.set_enabled(true);
    assert_eq!(speaker.state(), SpeakerState::Idle);
    assert_eq!(
        speaker.status_text(),
        format!("read-aloud on ({DEFAULT_VOICE} voice, {DEFAULT_SPEECH_MODEL})")
    );
    assert!(!speaker.speak("   "), "blank text is not read");
    assert!(speaker.speak("Here is your cup."));
    assert_eq!(speaker.state(), SpeakerState::Synthesizing);
    assert_eq!(speaker.status_text(), "making speech…");
    drive_speaker(&mut speaker, |s| s.state() != SpeakerState::Synthesizing);
    assert_eq!(speaker.state(), SpeakerState::Playing);
    assert_eq!(speaker.status_text(), "reading aloud…");

    let req = &server.calls()[0];
    assert_eq!(req.path, "/v1/audio/speech");
    assert_eq!(req.header("authorization"), Some("Bearer k-voice"));
    assert_eq!(
        req.json(),
        json!({"model": "tts-1", "input": "Here is your cup.", "voice": "alloy", "response_format": "wav"})
    );
    let got = played.borrow().wavs[0].clone();
    assert_eq!(got, speech_wav);
    assert_eq!(decode_wav(&got).unwrap(), decode_wav(&speech_wav).unwrap());

    // Playback ends: back to idle.
    played.borrow_mut().playing = false;
    speaker.poll();
    assert_eq!(speaker.state(), SpeakerState::Idle);

    // Another voice and model; long text is cut at a word boundary below the limit.
    speaker.set_voice("nova");
    speaker.set_model("tts-local");
    let long = "word ".repeat(1500);
    assert!(speaker.speak(&long));
    drive_speaker(&mut speaker, |s| s.state() != SpeakerState::Synthesizing);
    let req = server.calls().pop().unwrap().json();
    assert_eq!(req["voice"], "nova");
    assert_eq!(req["model"], "tts-local");
    let input = req["input"].as_str().unwrap();
    assert!(input.chars().count() <= MAX_SPEECH_CHARS);
    assert!(input.ends_with("word"), "{}", &input[input.len() - 10..]);

    // Stop while playing.
    speaker.stop();
    assert!(!played.borrow().playing);
    assert_eq!(speaker.state(), SpeakerState::Idle);
    // Switching off stops and reports off.
    speaker.set_enabled(false);
    assert_eq!(speaker.state(), SpeakerState::Off);
}

#[test]
fn read_aloud_failures_are_text() {
    // The server fails.
    let server = TestServer::script(vec![Reply::error(503, "no voices today")]);
    let played = Rc::new(RefCell::new(Played::default()));
    let mut speaker = Speaker::new(
        Box::new(FakeOutput {
            played: played.clone(),
            fail: None,
        }),
        Some(provider(&server.url())),
    );
    speaker.set_enabled(true);
    assert!(speaker.speak("hello"));
    drive_speaker(&mut speaker, |s| !s.is_busy());
    assert_eq!(
        speaker.state(),
        SpeakerState::Failed(
            "speech failed: the model server answered HTTP 503: no voices today".into()
        )
    );
    assert!(played.borrow().wavs.is_empty());

    // The server answers JSON instead of audio.
    let server = TestServer::script(vec![Reply::json(
        200,
        json!({"error": {"message": "wrong format"}}),
    )]);
    speaker.set_provider(Some(provider(&server.url())));
    assert!(speaker.speak("hello"));
    drive_speaker(&mut speaker, |s| !s.is_busy());
    let s = speaker.status_text();
    assert!(s.starts_with("speech failed: the model server's reply could not be read: the speech reply is JSON, not audio"), "{s}");

    // The output cannot play.
    let wav = encode_wav(&tone(300.0, 0.2, 16_000, 0.5)).unwrap();
    let server = TestServer::script(vec![Reply::raw(200, "audio/wav", wav)]);
    let mut speaker = Speaker::new(
        Box::new(FakeOutput {
            played,
            fail: Some(VoiceError::NoSpeaker(
                "cpal: no default output device".into(),
            )),
        }),
        Some(provider(&server.url())),
    );
    speaker.set_enabled(true);
    assert!(speaker.speak("hello"));
    drive_speaker(&mut speaker, |s| !s.is_busy());
    assert_eq!(
        speaker.status_text(),
        "cannot play the speech: no audio output found (cpal: no default output device)"
    );

    // No server; a replay; stop while the speech is being made.
    let mut speaker = Speaker::new(
        Box::new(FakeOutput {
            played: Rc::new(RefCell::new(Played::default())),
            fail: None,
        }),
        None,
    );
    speaker.set_enabled(true);
    assert!(!speaker.speak("hello"));
    assert_eq!(
        speaker.status_text(),
        "cannot read aloud: no model server configured: set a base URL and model in the model settings"
    );
    speaker.set_provider(Some(Arc::new(Provider::replay(Recording::default()))));
    speaker.clear();
    assert_eq!(
        speaker.status_text(),
        "read-aloud unavailable: read-aloud needs a model server: a replay recording has no audio"
    );
    let slow = TestServer::start(|_, _| {
        Reply::raw(200, "audio/wav", vec![0u8; 8]).delay(Duration::from_secs(3))
    });
    speaker.set_provider(Some(provider(&slow.url())));
    assert!(speaker.speak("hello"));
    speaker.stop();
    assert_eq!(speaker.state(), SpeakerState::Idle);
    speaker.poll();
    assert_eq!(speaker.state(), SpeakerState::Idle);
}
