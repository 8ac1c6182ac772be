//! The full loop, run as a user runs it: `bt-builder plan` asks a (local, OpenAI-compatible) model for a
//! tree, `bt-builder check` verifies it, `bt-builder run --perception vlm` runs it on the simulated cafe
//! robot while every visual check goes to the model with the head-camera image.
//!
//! The model is the test server of `support::openai_server`. Planning requests (no image) get a
//! GPT-4o-style reply; visual-check requests are answered from the image they carry and nothing else: the
//! PNG is decoded and its pixels classified (`support::images`), and the reason cites the pixel counts.

use crate::support::images::{
    decode_png, held_view, png_of_data_url, table_view, Image, MIN_COFFEE,
};
use crate::support::openai_server::{Reply, Request, TestServer};
use serde_json::Value;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The model name the program must send.
const MODEL: &str = "gpt-4o-loop-test";

/// The paper's cafe instruction.
const INSTRUCTION: &str =
    "throw away all cups on the table; if a cup has liquid, pour it into the bucket first";

/// A reply as GPT-4o writes them: prose, the dictionary in a ```python block with MAIN_SEQUENCE as a
/// triple-single-quoted MDSL string, and more prose.
const PLAN_REPLY: &str = r#"To complete this task, the robot picks up one cup from the table, looks at it to decide whether it still holds liquid, empties it into the bucket if it does, and then throws it into the trash can. The template repeats this main sequence until the goal check at the table sees no cups left.

```python
{
    "MAIN_SEQUENCE": '''
action [PickUp, "cup", "table", "table_area"]
selector {
    sequence {
        condition [VisualCheck, "the cup contains liquid"]
        action [PourIntoBucket, "cup", "bucket", "bucket_area"]
    }
    condition [VisualCheck, "the cup is empty"]
}
action [ThrowAway, "cup", "trash_can", "trash_area"]
''',
    "ULTIMATE_GOAL": "there are no cups on the table",
    "WHERE_TO_CHECK_GOAL": "table_area"
}
```

Explanation:
1. **PickUp** drives to the table area and grasps a cup from the table.
2. The **selector** checks visually whether the cup contains liquid; if so, **PourIntoBucket** empties it into the bucket. Otherwise it confirms that the cup is empty.
3. **ThrowAway** drops the cup into the trash can.
"#;

/// A reply without WHERE_TO_CHECK_GOAL: it cannot be compiled into the template.
const REPLY_WITHOUT_LOCATION: &str = r#"Here is the plan for the robot:

```python
{
    "MAIN_SEQUENCE": '''
action [PickUp, "cup", "table", "table_area"]
action [ThrowAway, "cup", "trash_can", "trash_area"]
''',
    "ULTIMATE_GOAL": "there are no cups on the table"
}
```
"#;

/// A reply with no plan at all.
const REPLY_PROSE_ONLY: &str =
    "I'm sorry, but I need more details about the robot before I can make a plan.";

const GOAL: &str = "there are no cups on the table";
const LIQUID: &str = "the cup contains liquid";
const EMPTY: &str = "the cup is empty";

/// A held cup covers at least this many grey pixels around the gripper (measured 15,500-16,200 when a cup
/// is held; 889 in the table view, where only the fingers' edge shows).
const MIN_HELD_CUP: usize = 2000;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bt-vlm-loop-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create a temporary folder");
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

/// Runs the binary from the project root with only the model variables given in `env` (the caller's
/// OPENAI_* and BT_BUILDER_* are removed), and fails the test if it runs longer than `limit`.
fn bt(args: &[&str], env: &[(&str, &str)], limit: Duration) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_bt-builder"));
    cmd.current_dir(root())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for k in [
        "OPENAI_API_KEY",
        "OPENAI_BASE_URL",
        "OPENAI_API_VERSION",
        "BT_BUILDER_MODEL",
        "BT_BUILDER_PROMPTS",
    ] {
        cmd.env_remove(k);
    }
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().expect("start bt-builder");
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            let _ = r.read_to_end(&mut buf);
            buf
        })
    };
    let out = drain(Box::new(child.stdout.take().expect("stdout")));
    let err = drain(Box::new(child.stderr.take().expect("stderr")));
    let start = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait for bt-builder") {
            break st;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("bt-builder {args:?} ran longer than {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Output {
        status,
        stdout: out.join().expect("stdout reader"),
        stderr: err.join().expect("stderr reader"),
    }
}

fn text(o: &Output) -> String {
    format!(
        "--- stdout\n{}--- stderr\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

// ---------------------------------------------------------------------------------------------------------
// The stand-in VLM.

/// The `image_url` part of the request's last message, if it has one.
fn image_url(body: &Value) -> Option<String> {
    body["messages"]
        .as_array()?
        .last()?
        .get("content")?
        .as_array()?
        .iter()
        .find(|p| p["type"] == "image_url")
        .and_then(|p| p["image_url"]["url"].as_str())
        .map(str::to_string)
}

/// The statement in a self-prompt: the line that is one double-quoted string.
fn question_of(prompt: &str) -> Option<String> {
    prompt
        .lines()
        .map(str::trim)
        .find(|l| l.len() > 2 && l.starts_with('"') && l.ends_with('"'))
        .map(|l| l[1..l.len() - 1].to_string())
}

/// Judges a statement from the pixels of the image: `(holds, reason)`, or `None` for a statement this
/// classifier cannot judge.
fn judge(question: &str, img: &Image) -> Option<(bool, String)> {
    let q = question.to_lowercase();
    if q.contains("no cups on the table") {
        let v = table_view(img);
        let cups = v.cups();
        if v.table_pixels < img.width * img.height / 20 {
            return Some((
                false,
                format!(
                    "the table is hardly in view ({} table-brown pixels), so I cannot confirm it is clear",
                    v.table_pixels
                ),
            ));
        }
        return Some(if cups.is_empty() {
            (
                true,
                format!(
                    "no grey-white cup blob inside the brown table region ({} table pixels; largest grey blob there {} px)",
                    v.table_pixels,
                    v.blobs.first().map_or(0, |b| b.pixels)
                ),
            )
        } else {
            let list: Vec<String> = cups
                .iter()
                .map(|b| {
                    format!(
                        "{} px at x {}-{}, y {}-{}",
                        b.pixels, b.x0, b.x1, b.y0, b.y1
                    )
                })
                .collect();
            (
                false,
                format!(
                    "{} grey-white cup blob(s) inside the brown table region: {}",
                    cups.len(),
                    list.join("; ")
                ),
            )
        });
    }
    let liquid = q.contains("contains liquid");
    let empty = q.contains("is empty");
    if !liquid && !empty {
        return None;
    }
    let h = held_view(img);
    let Some((x0, x1, y0, y1)) = h.region.filter(|_| h.cup_pixels >= MIN_HELD_CUP) else {
        return Some((
            false,
            format!(
                "no held cup in view ({} gripper-blue pixels, {} grey cup pixels near them)",
                h.gripper_pixels, h.cup_pixels
            ),
        ));
    };
    let has = h.coffee_pixels >= MIN_COFFEE;
    let seen = if has {
        format!(
            "{} very dark brown coffee-coloured pixels inside the held cup (x {x0}-{x1}, y {y0}-{y1}, {} grey cup pixels)",
            h.coffee_pixels, h.cup_pixels
        )
    } else {
        format!(
            "only {} coffee-coloured pixels inside the held cup (x {x0}-{x1}, y {y0}-{y1}, {} grey cup pixels): its inside is plain grey",
            h.coffee_pixels, h.cup_pixels
        )
    };
    Some((if liquid { has } else { !has }, seen))
}

/// Splits a text into streamed pieces of about `n` bytes (on character boundaries).
fn pieces(t: &str, n: usize) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = t;
    while !rest.is_empty() {
        let mut end = rest.len().min(n);
        while !rest.is_char_boundary(end) {
            end += 1;
        }
        out.push(&rest[..end]);
        rest = &rest[end..];
    }
    out
}

/// A chat reply with this text, streamed when the request asked for a stream.
fn chat_reply(req: &Request, text: &str) -> Reply {
    if req.json()["stream"] == true {
        Reply::sse_deltas(&pieces(text, 48), true)
    } else {
        Reply::completion(text)
    }
}

/// The server's handler: visual checks answered from the image; planning requests with
/// `plan(request index among planning requests)`.
fn vlm_handler(
    plan: impl Fn(usize) -> &'static str + Send + Sync + 'static,
) -> impl Fn(&Request, usize) -> Reply + Send + Sync + 'static {
    let plans = std::sync::atomic::AtomicUsize::new(0);
    move |req, _| {
        let body = req.json();
        let Some(url) = image_url(&body) else {
            let k = plans.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            return chat_reply(req, plan(k));
        };
        let img = match png_of_data_url(&url).and_then(|b| decode_png(&b)) {
            Ok(i) => i,
            Err(e) => return Reply::error(400, &format!("unreadable image: {e}")),
        };
        let answer = question_of(&req.last_message_text())
            .and_then(|q| judge(&q, &img))
            .map(|(yes, reason)| {
                serde_json::json!({"answer": if yes { "yes" } else { "no" }, "reason": reason})
            })
            .unwrap_or_else(
                || serde_json::json!({"answer": "no", "reason": "I cannot judge this statement"}),
            );
        chat_reply(req, &answer.to_string())
    }
}

fn has_image(r: &Request) -> bool {
    image_url(&r.json()).is_some()
}

// ---------------------------------------------------------------------------------------------------------
// Reading files.

fn read_json_lines(p: &Path) -> Vec<Value> {
    std::fs::read_to_string(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("trace line {l:.80}: {e}")))
        .collect()
}

fn vlm_lines(trace: &[Value]) -> Vec<&Value> {
    trace.iter().filter(|v| v["type"] == "vlm").collect()
}

fn cafe_environment() -> Value {
    let t =
        std::fs::read_to_string(root().join("scenes/cafe/environment.json")).expect("environment");
    serde_json::from_str(&t).expect("environment JSON")
}

/// The self-prompt file's turns: (role, text) with the text trimmed, as the prompt files are read.
fn self_prompt_turns() -> Vec<(String, String)> {
    let t =
        std::fs::read_to_string(root().join("prompts/self_prompt.txt")).expect("self_prompt.txt");
    let mut turns: Vec<(String, Vec<&str>)> = Vec::new();
    for line in t.lines() {
        let l = line.trim();
        if l.starts_with('[') && l.ends_with(']') && !l.contains(' ') {
            turns.push((l[1..l.len() - 1].to_string(), Vec::new()));
        } else if let Some(last) = turns.last_mut() {
            last.1.push(line);
        }
    }
    turns
        .into_iter()
        .map(|(r, ls)| (r, ls.join("\n").trim().to_string()))
        .collect()
}

/// The MDSL lines of MAIN_SEQUENCE in a reply constant (between the triple quotes).
fn main_sequence_lines(reply: &str) -> Vec<String> {
    let start = reply.find("'''").expect("MAIN_SEQUENCE opens") + 3;
    let end = reply[start..].find("'''").expect("MAIN_SEQUENCE closes") + start;
    reply[start..end]
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect()
}

fn plan_args<'a>(tree: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "plan",
        "--scene",
        "scenes/cafe",
        "--instruction",
        INSTRUCTION,
        "-o",
        tree,
    ];
    v.extend_from_slice(extra);
    v
}

fn run_args<'a>(tree: &'a str, trace: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "run",
        "--scene",
        "scenes/cafe",
        "--tree",
        tree,
        "--perception",
        "vlm",
        "--trace",
        trace,
        "--trials",
        "1",
        "--jobs",
        "1",
        "--max-ticks",
        "3000",
    ];
    v.extend_from_slice(extra);
    v
}

const PLAN_LIMIT: Duration = Duration::from_secs(60);
const RUN_LIMIT: Duration = Duration::from_secs(240);

// ---------------------------------------------------------------------------------------------------------
// The tests.

/// Plan, check and run the cafe task against a model that judges visual checks from the camera image.
///
/// Both kinds of visual check in the paper's tree are decidable from the pixels here, so the plan keeps
/// them: "there are no cups on the table" from grey-white blobs inside the brown table region (two cups:
/// 2919 and 2722 px, one: 2809, none: only specks of at most 5 px), and "the cup contains liquid" / "the
/// cup is empty" from coffee-coloured pixels (B/R <= 0.40, G/R <= 0.70, darker than R 100; no table shadow
/// comes below B/R 0.47) around the gripper: 48 such pixels in the held cup with coffee, though a finger
/// hides part of its surface, and 0 in the held empty cup. The renders are deterministic, so these margins
/// hold on every run; the test also re-judges every image in the trace and fails if the classifier's
/// cup count of the first table view differs from the scene's cups.
#[test]
fn plan_check_and_run_with_visual_checks_judged_from_the_camera_image() {
    let dir = temp_dir("full");
    let tree = dir.join("tree.mdsl");
    let trace = dir.join("trace.jsonl");
    let server = TestServer::start(vlm_handler(|_| PLAN_REPLY));
    let url = server.url();
    let env = [
        ("OPENAI_BASE_URL", url.as_str()),
        ("BT_BUILDER_MODEL", MODEL),
    ];

    // Plan: one streamed request, a verified tree written.
    let o = bt(&plan_args(s(&tree), &[]), &env, PLAN_LIMIT);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let mdsl = std::fs::read_to_string(&tree).expect("plan wrote the tree");
    for l in main_sequence_lines(PLAN_REPLY) {
        assert!(mdsl.contains(&l), "the tree lacks `{l}`:\n{mdsl}");
    }
    let goal_node = format!("action [GoalCheck, \"{GOAL}\", \"table_area\"]");
    assert_eq!(mdsl.matches(&goal_node).count(), 2, "{mdsl}");
    assert!(mdsl.contains("retry ["), "{mdsl}");
    let plans: Vec<Request> = server.calls();
    assert_eq!(plans.len(), 1, "one planning request");
    let p = &plans[0];
    assert_eq!(p.method, "POST");
    assert_eq!(p.path_only(), "/v1/chat/completions");
    assert_eq!(p.header("authorization"), None, "no key was set");
    let body = p.json();
    assert_eq!(body["model"], MODEL);
    assert_eq!(body["stream"], true, "plan streams unless --no-stream");
    assert!(!has_image(p));
    let msgs = body["messages"].as_array().expect("messages");
    assert_eq!(msgs[0]["role"], "system");
    assert!(
        p.last_message_text().contains(INSTRUCTION),
        "{}",
        p.last_message_text()
    );

    // Check: the written tree is clean.
    let o = bt(
        &["check", s(&tree), "--scene", "scenes/cafe"],
        &[],
        PLAN_LIMIT,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));

    // Run with the model as the robot's eyes.
    let t0 = Instant::now();
    let o = bt(&run_args(s(&tree), s(&trace), &[]), &env, RUN_LIMIT);
    let run_time = t0.elapsed();
    assert_eq!(
        o.status.code(),
        Some(0),
        "every criterion met: {}",
        text(&o)
    );
    let lines = read_json_lines(&trace);
    let end = lines.last().expect("trace end");
    assert_eq!(end["type"], "end");
    assert_eq!(end["root"], "succeeded", "{end}");

    // The cups end in the trash can (its cylinder in the scene's ground truth).
    let envj = cafe_environment();
    let sim = &envj["simulation"];
    let can = &sim["assets"]["trash_can"];
    let (cx, cy) = (
        can["position"][0].as_f64().unwrap(),
        can["position"][1].as_f64().unwrap(),
    );
    let radius = can["size"][0].as_f64().unwrap() / 2.0;
    let height = can["size"][2].as_f64().unwrap();
    let cups: Vec<(&String, &Value)> = sim["instances"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(_, v)| v["type"] == "cup")
        .collect();
    assert!(cups.len() >= 2, "the cafe scene has several cups");
    for (name, _) in &cups {
        let f = lines
            .iter()
            .find(|v| v["type"] == "final" && v["object"] == name.as_str())
            .unwrap_or_else(|| panic!("no final pose of {name}"));
        let pos: Vec<f64> = f["position"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let d = ((pos[0] - cx).powi(2) + (pos[1] - cy).powi(2)).sqrt();
        assert!(
            d <= radius && pos[2] >= -0.01 && pos[2] <= height,
            "{name} is not in the trash can: {f}"
        );
    }

    // The trace: each visual check with the image it was judged on, and the answer that image gives.
    let vlm = vlm_lines(&lines);
    assert!(!vlm.is_empty(), "the run asked the model");
    let mut goal_answers = Vec::new();
    let mut goal_cups = Vec::new();
    let mut liquid_yes = 0;
    for v in &vlm {
        let q = v["question"].as_str().expect("question");
        assert!(
            [GOAL, LIQUID, EMPTY].contains(&q),
            "unexpected question {q}"
        );
        let url = v["image"].as_str().expect("every vlm line has its image");
        let img = decode_png(&png_of_data_url(url).expect("a PNG data URL")).expect("a PNG");
        assert_eq!((img.width, img.height), (512, 384));
        let (yes, reason) = judge(q, &img).expect("a question the classifier judges");
        assert_eq!(v["answer"], if yes { "yes" } else { "no" }, "{q}: {reason}");
        assert_eq!(v["reason"], reason.as_str());
        assert!(
            reason.contains("px") || reason.contains("pixels"),
            "{reason}"
        );
        if q == GOAL {
            goal_answers.push(v["answer"].as_str().unwrap().to_string());
            goal_cups.push(table_view(&img).cups().len());
        }
        if q == LIQUID && yes {
            liquid_yes += 1;
        }
    }
    // The goal check: "no" while cups stood on the table, then "yes", once.
    assert!(goal_answers.len() >= 2, "{goal_answers:?}");
    assert_eq!(goal_answers.first().map(String::as_str), Some("no"));
    assert_eq!(goal_answers.last().map(String::as_str), Some("yes"));
    let changes = goal_answers.windows(2).filter(|w| w[0] != w[1]).count();
    assert_eq!(changes, 1, "{goal_answers:?}");
    assert_eq!(
        goal_cups[0],
        cups.len(),
        "cups seen on the table at first: {goal_cups:?}"
    );
    assert!(
        goal_cups.windows(2).all(|w| w[1] < w[0]),
        "each round clears a cup: {goal_cups:?}"
    );
    let with_liquid = cups
        .iter()
        .filter(|(_, v)| v["hidden"]["contains_liquid"] == true)
        .count();
    assert_eq!(
        liquid_yes, with_liquid,
        "liquid seen in exactly the cups that hold it"
    );

    // The requests the model saw for the visual checks: model, self-prompt with the question, PNG.
    let visual: Vec<Request> = server.calls().into_iter().filter(has_image).collect();
    assert_eq!(visual.len(), vlm.len(), "one request per visual check");
    let turns = self_prompt_turns();
    assert_eq!(
        turns.iter().map(|(r, _)| r.as_str()).collect::<Vec<_>>(),
        ["system", "user"]
    );
    for (r, v) in visual.iter().zip(&vlm) {
        let q = v["question"].as_str().unwrap();
        let b = r.json();
        assert_eq!(b["model"], MODEL);
        assert_eq!(b["stream"], false);
        assert_eq!(b["temperature"], 0.0);
        let m = b["messages"].as_array().expect("messages");
        assert_eq!(m.len(), 2, "{b}");
        assert_eq!(m[0]["role"], "system");
        assert_eq!(m[0]["content"], turns[0].1.as_str());
        assert_eq!(m[1]["role"], "user");
        let parts = m[1]["content"].as_array().expect("text and image parts");
        assert_eq!(parts.len(), 2, "{}", m[1]);
        assert_eq!(parts[0]["type"], "text");
        assert_eq!(
            parts[0]["text"],
            turns[1].1.replace("{{question}}", q).as_str()
        );
        assert_eq!(parts[1]["type"], "image_url");
        let url = parts[1]["image_url"]["url"].as_str().unwrap();
        assert!(url.starts_with("data:image/png;base64,"), "{:.40}", url);
        assert_eq!(
            url,
            v["image"].as_str().unwrap(),
            "the trace keeps the image sent"
        );
        let img = decode_png(&png_of_data_url(url).unwrap()).unwrap();
        assert_eq!((img.width, img.height), (512, 384));
    }
    eprintln!(
        "full loop: {} visual checks, goal answers {goal_answers:?}, cups seen {goal_cups:?}, run {:.1} s",
        vlm.len(),
        run_time.as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A reply that cannot be compiled: `plan` exits 1 with the reason and writes nothing; with `--feedback 1`
/// the reason goes back to the model and a good second reply gives the tree.
#[test]
fn unusable_reply_exits_one_and_feedback_sends_the_reasons_back() {
    let dir = temp_dir("feedback");
    let tree = dir.join("tree.mdsl");

    // No feedback: exit 1, the reason printed, no file.
    let server = TestServer::start(vlm_handler(|_| REPLY_WITHOUT_LOCATION));
    let url = server.url();
    let env = [
        ("OPENAI_BASE_URL", url.as_str()),
        ("BT_BUILDER_MODEL", MODEL),
    ];
    let o = bt(&plan_args(s(&tree), &[]), &env, PLAN_LIMIT);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = stderr(&o);
    let reason = err
        .split("the model's reply gave no usable tree:\n")
        .nth(1)
        .and_then(|r| r.lines().next())
        .unwrap_or_else(|| panic!("no reason printed: {err}"))
        .trim()
        .to_string();
    assert!(reason.contains("WHERE_TO_CHECK_GOAL"), "{reason}");
    assert!(!tree.exists(), "no tree is written for an unusable reply");
    assert_eq!(
        server.count(),
        1,
        "without --feedback the model is asked once"
    );
    drop(server);

    // --feedback 1: the second request carries the reason and the first reply; its good reply is used.
    let server = TestServer::start(vlm_handler(|k| {
        if k == 0 {
            REPLY_WITHOUT_LOCATION
        } else {
            PLAN_REPLY
        }
    }));
    let url = server.url();
    let env = [
        ("OPENAI_BASE_URL", url.as_str()),
        ("BT_BUILDER_MODEL", MODEL),
    ];
    let o = bt(
        &plan_args(s(&tree), &["--feedback", "1", "--no-stream"]),
        &env,
        PLAN_LIMIT,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(stderr(&o).contains(&reason), "{}", text(&o));
    let mdsl = std::fs::read_to_string(&tree).expect("the tree of the second reply");
    assert!(mdsl.contains("PourIntoBucket"), "{mdsl}");
    let calls = server.calls();
    assert_eq!(calls.len(), 2);
    let (first, second) = (calls[0].json(), calls[1].json());
    assert_eq!(second["model"], MODEL);
    assert_eq!(second["stream"], false, "--no-stream");
    let last = calls[1].last_message_text();
    assert!(
        last.contains(&reason),
        "the feedback carries the reason: {last}"
    );
    let m2 = second["messages"].as_array().unwrap();
    let m1 = first["messages"].as_array().unwrap();
    assert_eq!(
        m2.len(),
        m1.len() + 2,
        "the first reply and the feedback are added"
    );
    assert_eq!(&m2[..m1.len()], &m1[..], "the conversation so far is kept");
    assert_eq!(m2[m1.len()]["role"], "assistant");
    assert_eq!(m2[m1.len()]["content"], REPLY_WITHOUT_LOCATION);
    drop(server);

    // Feedback rounds are bounded: two unusable replies with --feedback 1 give exit 1 after two requests.
    let _ = std::fs::remove_file(&tree);
    let server = TestServer::start(vlm_handler(|_| REPLY_PROSE_ONLY));
    let url = server.url();
    let env = [
        ("OPENAI_BASE_URL", url.as_str()),
        ("BT_BUILDER_MODEL", MODEL),
    ];
    let o = bt(&plan_args(s(&tree), &["--feedback", "1"]), &env, PLAN_LIMIT);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(server.count(), 2);
    assert!(!tree.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--record` keeps the exchanges without the key; `replay:` serves them with no server running and gives
/// the same tree and the same visual answers.
#[test]
fn recorded_exchanges_replay_without_a_server_and_without_the_key() {
    let dir = temp_dir("replay");
    let (tree1, tree2) = (dir.join("recorded.mdsl"), dir.join("replayed.mdsl"));
    let (rec_plan, rec_run) = (dir.join("plan.json"), dir.join("run.json"));
    let (trace1, trace2) = (dir.join("recorded.jsonl"), dir.join("replayed.jsonl"));
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let marker = format!("sk-loopmarker{}x{nanos}", std::process::id());

    let server = TestServer::start(vlm_handler(|_| PLAN_REPLY));
    let url = server.url();
    let env = [
        ("OPENAI_BASE_URL", url.as_str()),
        ("BT_BUILDER_MODEL", MODEL),
        ("OPENAI_API_KEY", marker.as_str()),
    ];
    let o = bt(
        &plan_args(s(&tree1), &["--record", s(&rec_plan)]),
        &env,
        PLAN_LIMIT,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = bt(
        &run_args(s(&tree1), s(&trace1), &["--record", s(&rec_run)]),
        &env,
        RUN_LIMIT,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let calls = server.calls();
    assert!(
        calls.len() >= 2 && calls.iter().any(has_image),
        "{} calls",
        calls.len()
    );
    for c in &calls {
        assert_eq!(
            c.header("authorization"),
            Some(format!("Bearer {marker}").as_str()),
            "the key goes to the server"
        );
    }
    let visual_calls = calls.iter().filter(|c| has_image(c)).count();
    drop(server);

    // Nothing the program wrote holds the key; the recordings hold the exchanges.
    for f in [&rec_plan, &rec_run, &trace1, &tree1] {
        let t = std::fs::read_to_string(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(!t.contains(&marker), "{} contains the API key", f.display());
    }
    let plan_rec: Value =
        serde_json::from_str(&std::fs::read_to_string(&rec_plan).unwrap()).expect("JSON recording");
    assert_eq!(plan_rec["exchanges"].as_array().map(Vec::len), Some(1));
    assert!(plan_rec.to_string().contains(INSTRUCTION));
    let run_rec: Value =
        serde_json::from_str(&std::fs::read_to_string(&rec_run).unwrap()).expect("JSON recording");
    assert_eq!(
        run_rec["exchanges"].as_array().map(Vec::len),
        Some(visual_calls)
    );

    // Replay with nothing listening: same tree, same answers on the same images.
    let closed = TestServer::closed_url();
    let env = [
        ("OPENAI_BASE_URL", closed.as_str()),
        ("BT_BUILDER_MODEL", MODEL),
    ];
    let replay_plan = format!("replay:{}", s(&rec_plan));
    let o = bt(
        &plan_args(s(&tree2), &["--provider", &replay_plan]),
        &env,
        PLAN_LIMIT,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(&tree2).expect("replayed tree"),
        std::fs::read_to_string(&tree1).unwrap()
    );
    let replay_run = format!("replay:{}", s(&rec_run));
    let o = bt(
        &run_args(s(&tree2), s(&trace2), &["--provider", &replay_run]),
        &env,
        RUN_LIMIT,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let (l1, l2) = (read_json_lines(&trace1), read_json_lines(&trace2));
    let key = |v: &&Value| {
        (
            v["tick"].clone(),
            v["question"].clone(),
            v["answer"].clone(),
            v["reason"].clone(),
            v["image"].clone(),
        )
    };
    let (v1, v2) = (vlm_lines(&l1), vlm_lines(&l2));
    assert_eq!(v1.len(), visual_calls);
    assert_eq!(
        v1.iter().map(key).collect::<Vec<_>>(),
        v2.iter().map(key).collect::<Vec<_>>()
    );
    assert_eq!(l1.last(), l2.last(), "the replayed run ends the same way");
    for f in [&trace2, &tree2] {
        assert!(!std::fs::read_to_string(f).unwrap().contains(&marker));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Nothing listens at the endpoint: `plan` exits 2 naming the connection problem; a run with VLM
/// perception stops the trial with a note and a non-zero exit instead of hanging.
#[test]
fn unreachable_model_server_fails_plan_with_two_and_stops_the_run() {
    let dir = temp_dir("unreachable");
    let tree = dir.join("tree.mdsl");
    let trace = dir.join("trace.jsonl");
    let closed = TestServer::closed_url();
    let env = [
        ("OPENAI_BASE_URL", closed.as_str()),
        ("BT_BUILDER_MODEL", MODEL),
    ];

    let o = bt(&plan_args(s(&tree), &[]), &env, PLAN_LIMIT);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = stderr(&o);
    assert!(err.contains("cannot reach the model server"), "{err}");
    assert!(err.to_lowercase().contains("connect"), "{err}");
    assert!(!tree.exists());

    let o = bt(
        &run_args("scenes/cafe/trees/clear_cups.mdsl", s(&trace), &[]),
        &env,
        RUN_LIMIT,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let all = text(&o);
    assert!(
        all.contains("could not be evaluated") && all.contains("cannot reach the model server"),
        "{all}"
    );
    assert!(all.contains(GOAL), "the note names the check: {all}");
    let lines = read_json_lines(&trace);
    assert_ne!(lines.last().unwrap()["root"], "succeeded");
    assert!(vlm_lines(&lines).is_empty(), "no answer was made up");
    let _ = std::fs::remove_dir_all(&dir);
}
