//! Differential conformance against the real Mistreevous 4.3.1 (the npm package, run by node).
//!
//! `tests/conformance/cases.json` holds valid definitions with scripted agent results and invalid definitions.
//! `tests/conformance/run.js` runs every case through Mistreevous; this file runs the same cases through
//! `format::mdsl::parse` and `exec::Executor` with the same scripts, random numbers and delta times, and
//! compares: every node's state after every step (nodes matched by pre-order position in the expanded tree,
//! the order of `getTreeNodeDetails()`), whether each step threw, and the full ordered log of agent calls
//! (actions, conditions, guards, callbacks with their arguments, random draws and delta-time reads).
//! Invalid definitions must be rejected by both, valid ones accepted by both.
//!
//! This is a real check: it fails, rather than skips, when node or npm is missing. The first run installs
//! Mistreevous with `npm install --no-audit --no-fund` in `tests/conformance`.

use bt_builder::exec::{
    Callback, Executor, InstanceId, LeafCtx, LeafStatus, Leaves, Options, Random, SplitMix64,
};
use bt_builder::format::mdsl;
use bt_builder::tree::{Arg, Call, NodeKind, Tree};
use serde_json::{json, Map, Value};
use std::cell::{Cell, RefCell};
use std::collections::{BTreeSet, HashMap};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::rc::Rc;
use std::sync::OnceLock;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/conformance")
}

fn cases() -> &'static Value {
    static CASES: OnceLock<Value> = OnceLock::new();
    CASES.get_or_init(|| {
        let text = std::fs::read_to_string(dir().join("cases.json")).expect("read cases.json");
        serde_json::from_str(&text).expect("cases.json is JSON")
    })
}

/// Installs Mistreevous in `tests/conformance` if it is not there yet (once per test binary run).
fn ensure_installed() {
    static INSTALLED: OnceLock<()> = OnceLock::new();
    INSTALLED.get_or_init(|| {
        let d = dir();
        if d.join("node_modules/mistreevous/package.json").exists() {
            return;
        }
        let st = Command::new("npm")
            .args(["install", "--no-audit", "--no-fund"])
            .current_dir(&d)
            .status()
            .unwrap_or_else(|e| {
                panic!(
                    "npm is required for the conformance test (npm install failed to start: {e})"
                )
            });
        assert!(st.success(), "npm install in {} failed: {st}", d.display());
    });
}

/// Runs a case set (`{"valid": [...], "invalid": [...]}`) through `run.js`, piping it on stdin.
fn run_node(cases: &Value) -> Value {
    ensure_installed();
    let mut child = Command::new("node")
        .args(["run.js", "-"])
        .current_dir(dir())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("node is required for the conformance test: {e}"));
    let input = cases.to_string();
    let mut stdin = child.stdin.take().expect("stdin");
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let out = child.wait_with_output().expect("wait for node");
    writer.join().expect("writer").expect("write cases to node");
    assert!(
        out.status.success(),
        "node run.js failed: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("run.js prints JSON")
}

/// Mistreevous's results for `cases.json`, computed once per test binary run.
fn mistreevous() -> &'static Value {
    static OUT: OnceLock<Value> = OnceLock::new();
    OUT.get_or_init(|| run_node(cases()))
}

fn definition(case: &Value) -> String {
    match &case["mdsl"] {
        Value::String(s) => s.clone(),
        Value::Array(lines) => lines
            .iter()
            .map(|l| l.as_str().expect("mdsl lines are strings"))
            .collect::<Vec<_>>()
            .join("\n"),
        other => panic!("case {}: bad mdsl {other}", case["name"]),
    }
}

/// Numbers compared by value: `1` from node equals `1.0` from Rust.
fn norm(v: &Value) -> Value {
    match v {
        Value::Number(n) => {
            let f = n.as_f64().unwrap_or(f64::NAN);
            if f.fract() == 0.0 && f.abs() < 9.0e15 {
                json!(f as i64)
            } else {
                json!(f)
            }
        }
        Value::Array(a) => Value::Array(a.iter().map(norm).collect()),
        Value::Object(o) => Value::Object(o.iter().map(|(k, v)| (k.clone(), norm(v))).collect()),
        other => other.clone(),
    }
}

/// The scripted agent, the Rust twin of the agent in `run.js`.
struct Scripted {
    script: Map<String, Value>,
    used: HashMap<String, usize>,
    props: Map<String, Value>,
    dt: Vec<f64>,
    step: Rc<Cell<u64>>,
    log: Rc<RefCell<Vec<Value>>>,
    /// Pending promises by instance: the step from which the result is seen, and the result.
    pending: HashMap<InstanceId, (u64, Result<LeafStatus, String>)>,
}

impl Scripted {
    fn arg(&self, a: &Arg) -> Value {
        match a {
            Arg::Null => Value::Null,
            Arg::Bool(b) => json!(b),
            Arg::Number(n) => json!(n),
            Arg::Str(s) => json!(s),
            Arg::PropRef(p) => self.props.get(p).cloned().unwrap_or(Value::Null),
        }
    }

    fn invoke(&mut self, name: &str, mut args: Vec<Value>, call: &Call) -> Value {
        args.extend(call.args.iter().map(|a| self.arg(a)));
        self.log
            .borrow_mut()
            .push(json!({"step": self.step.get(), "fn": name, "args": args}));
        let Some(Value::Array(list)) = self.script.get(name) else {
            return Value::Null;
        };
        if list.is_empty() {
            return Value::Null;
        }
        let k = self.used.entry(name.to_string()).or_insert(0);
        let r = list[(*k).min(list.len() - 1)].clone();
        *k += 1;
        r
    }
}

fn thrown(r: &Value) -> Option<String> {
    r.get("throw").map(|m| m.as_str().unwrap_or("").to_string())
}

fn action_result(r: &Value) -> Result<LeafStatus, String> {
    match r {
        Value::Null => Ok(LeafStatus::Running),
        Value::String(s) if s == "succeeded" => Ok(LeafStatus::Succeeded),
        Value::String(s) if s == "failed" => Ok(LeafStatus::Failed),
        Value::String(s) if s == "running" => Ok(LeafStatus::Running),
        _ => match r.get("value").and_then(Value::as_str) {
            Some("mistreevous.succeeded") => Ok(LeafStatus::Succeeded),
            Some("mistreevous.failed") => Ok(LeafStatus::Failed),
            Some("mistreevous.running") => Ok(LeafStatus::Running),
            _ => Err(format!("invalid action result {r}")),
        },
    }
}

fn bool_result(r: &Value) -> Result<bool, String> {
    match r {
        Value::Bool(b) => Ok(*b),
        _ => match r.get("value") {
            Some(Value::Bool(b)) => Ok(*b),
            _ => Err(thrown(r).unwrap_or_else(|| format!("not a boolean: {r}"))),
        },
    }
}

impl Leaves for Scripted {
    fn action(&mut self, ctx: &LeafCtx, call: &Call) -> Result<LeafStatus, String> {
        if ctx.first {
            self.pending.remove(&ctx.instance);
        }
        if let Some((due, result)) = self.pending.get(&ctx.instance) {
            if ctx.tick < *due {
                return Ok(LeafStatus::Running);
            }
            let result = result.clone();
            if result.is_ok() {
                self.pending.remove(&ctx.instance);
            }
            return result;
        }
        let r = self.invoke(&call.name, Vec::new(), call);
        if let Some(m) = thrown(&r) {
            return Err(m);
        }
        if let Some(n) = r.get("promise").and_then(Value::as_u64) {
            let result = match (r.get("resolve"), r.get("reject")) {
                (_, Some(m)) => Err(format!("promise rejected with {m}")),
                (Some(Value::String(s)), _) if s == "succeeded" => Ok(LeafStatus::Succeeded),
                (Some(Value::String(s)), _) if s == "failed" => Ok(LeafStatus::Failed),
                (v, _) => Err(format!("promise resolved with an invalid value {v:?}")),
            };
            self.pending.insert(ctx.instance, (ctx.tick + n, result));
            return Ok(LeafStatus::Running);
        }
        action_result(&r)
    }

    fn abort(&mut self, ctx: &LeafCtx, _call: &Call) {
        self.pending.remove(&ctx.instance);
    }

    fn condition(&mut self, _ctx: &LeafCtx, call: &Call) -> Result<bool, String> {
        let r = self.invoke(&call.name, Vec::new(), call);
        bool_result(&r)
    }

    fn callback(&mut self, _ctx: &LeafCtx, kind: Callback, call: &Call) -> Result<(), String> {
        let first = match kind {
            Callback::Exit { succeeded, aborted } => {
                vec![json!({"succeeded": succeeded, "aborted": aborted})]
            }
            _ => Vec::new(),
        };
        let r = self.invoke(&call.name, first, call);
        thrown(&r).map_or(Ok(()), Err)
    }

    fn delta_time(&mut self) -> f64 {
        let step = self.step.get();
        self.log
            .borrow_mut()
            .push(json!({"step": step, "fn": "<dt>", "args": []}));
        let k = (step.max(1) - 1) as usize;
        self.dt[k.min(self.dt.len() - 1)]
    }
}

/// What one side reports for a valid case, in the shape `run.js` prints.
struct Run {
    nodes: Vec<(String, String)>,
    steps: Vec<(String, Vec<String>, Option<String>)>,
    calls: Vec<Value>,
}

fn run_rust(case: &Value, tree: &Tree) -> Result<Run, String> {
    let nums = |key: &str, default: f64| -> Vec<f64> {
        let v: Vec<f64> = case[key]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default();
        if v.is_empty() {
            vec![default]
        } else {
            v
        }
    };
    let randoms = nums("random", 0.5);
    let step = Rc::new(Cell::new(0u64));
    let log = Rc::new(RefCell::new(Vec::new()));
    let (rs, rl) = (step.clone(), log.clone());
    let mut next = 0usize;
    let random = Random::custom(move || {
        rl.borrow_mut()
            .push(json!({"step": rs.get(), "fn": "<random>", "args": []}));
        let v = randoms[next % randoms.len()];
        next += 1;
        v
    });
    let mut exec = Executor::new(tree, Options { random }).map_err(|e| e.to_string())?;
    let mut leaves = Scripted {
        script: case["script"].as_object().cloned().unwrap_or_default(),
        used: HashMap::new(),
        props: case["props"].as_object().cloned().unwrap_or_default(),
        dt: nums("dt", 0.0),
        step: step.clone(),
        log: log.clone(),
        pending: HashMap::new(),
    };
    let nodes = exec
        .instances()
        .iter()
        .map(|i| {
            let name = i.kind.call().map(|c| c.name.clone()).unwrap_or_default();
            (i.kind.keyword().to_string(), name)
        })
        .collect();
    let mut steps = Vec::new();
    for k in 1..=case["steps"].as_u64().expect("steps") {
        step.set(k);
        let report = exec.step(&mut leaves);
        let states = exec.states().iter().map(|s| s.to_string()).collect();
        steps.push((
            report.root.to_string(),
            states,
            report.error.map(|e| e.to_string()),
        ));
    }
    let calls = log.borrow().iter().map(norm).collect();
    Ok(Run {
        nodes,
        steps,
        calls,
    })
}

fn js_run(js: &Value) -> Run {
    let s = |v: &Value| v.as_str().unwrap_or("").to_string();
    Run {
        nodes: js["nodes"]
            .as_array()
            .expect("nodes")
            .iter()
            .map(|n| {
                let t = s(&n["type"]);
                let name = if t == "action" || t == "condition" {
                    s(&n["name"])
                } else {
                    String::new()
                };
                (t, name)
            })
            .collect(),
        steps: js["steps"]
            .as_array()
            .expect("steps")
            .iter()
            .map(|st| {
                (
                    s(&st["root"]),
                    st["states"]
                        .as_array()
                        .expect("states")
                        .iter()
                        .map(s)
                        .collect(),
                    st["error"].as_str().map(str::to_string),
                )
            })
            .collect(),
        calls: js["calls"]
            .as_array()
            .expect("calls")
            .iter()
            .map(norm)
            .collect(),
    }
}

/// A readable account of the first difference between the two runs, or `None` if they agree.
fn diff(js: &Run, rs: &Run) -> Option<String> {
    let mut out = String::new();
    if js.nodes != rs.nodes {
        let _ = writeln!(out, "  expanded trees differ:");
        for k in 0..js.nodes.len().max(rs.nodes.len()) {
            let _ = writeln!(
                out,
                "    {k:>3}  mistreevous {:<28} ours {}",
                js.nodes
                    .get(k)
                    .map_or("-".into(), |(t, n)| format!("{t} {n}")),
                rs.nodes
                    .get(k)
                    .map_or("-".into(), |(t, n)| format!("{t} {n}"))
            );
        }
        return Some(out);
    }
    for (k, (a, b)) in js.steps.iter().zip(&rs.steps).enumerate() {
        if a.0 != b.0 || a.1 != b.1 || a.2.is_some() != b.2.is_some() {
            let _ = writeln!(out, "  after step {}:", k + 1);
            let _ = writeln!(out, "    root: mistreevous {} / ours {}", a.0, b.0);
            let _ = writeln!(out, "    error: mistreevous {:?} / ours {:?}", a.2, b.2);
            for (i, (t, n)) in js.nodes.iter().enumerate() {
                let (x, y) = (&a.1[i], b.1.get(i).map_or("-", String::as_str));
                let mark = if x == y { " " } else { "*" };
                let _ = writeln!(
                    out,
                    "    {mark} {i:>3} {t:<10} {n:<12} mistreevous {x:<10} ours {y}"
                );
            }
            return Some(out);
        }
    }
    if js.calls != rs.calls {
        let k = js
            .calls
            .iter()
            .zip(&rs.calls)
            .position(|(a, b)| a != b)
            .unwrap_or(js.calls.len().min(rs.calls.len()));
        let _ = writeln!(out, "  agent call logs differ at call {k}:");
        for i in k.saturating_sub(3)..(k + 4) {
            let show = |v: Option<&Value>| v.map_or("-".to_string(), Value::to_string);
            let _ = writeln!(
                out,
                "    {}{i:>3} mistreevous {:<50} ours {}",
                if i == k { "*" } else { " " },
                show(js.calls.get(i)),
                show(rs.calls.get(i))
            );
        }
        return Some(out);
    }
    None
}

/// Shows a definition on one line of a report, with carriage returns visible.
fn shown(text: &str) -> String {
    text.replace('\r', "\\r")
}

/// Compares valid cases with Mistreevous's results; returns how many differ and a report of each.
fn compare_valid(cases: &[Value], results: &[Value], max_reports: usize) -> (usize, String) {
    assert_eq!(cases.len(), results.len());
    let mut failures = String::new();
    let mut failed = 0;
    for (case, js) in cases.iter().zip(results) {
        let name = case["name"].as_str().unwrap_or("?");
        let text = definition(case);
        let outcome = if js["ok"] != json!(true) {
            Some(format!(
                "  Mistreevous rejects this valid case: {}\n",
                js["error"]
            ))
        } else {
            match mdsl::parse(&text) {
                Err(e) => Some(format!("  our parser rejects it: {e}\n")),
                Ok(tree) => match run_rust(case, &tree) {
                    Err(e) => Some(format!("  our executor rejects it: {e}\n")),
                    Ok(rs) => diff(&js_run(js), &rs),
                },
            }
        };
        if let Some(msg) = outcome {
            failed += 1;
            if failed <= max_reports {
                let _ = write!(
                    failures,
                    "case {name}:\n  definition: {}\n{msg}",
                    shown(&text)
                );
                if case.get("script").is_some() {
                    let _ = writeln!(failures, "  script: {}", case["script"]);
                }
            }
        }
    }
    (failed, failures)
}

#[test]
fn conformance_valid_cases_match_mistreevous() {
    let js = mistreevous();
    let cases = cases()["valid"].as_array().expect("valid cases");
    let results = js["valid"].as_array().expect("valid results");
    let (failed, report) = compare_valid(cases, results, usize::MAX);
    assert!(
        failed == 0,
        "{failed} of {} valid cases differ from Mistreevous 4.3.1:\n{report}",
        cases.len()
    );
}

/// Random valid definitions with random scripts, built from a seed (see [`generated_cases`]).
struct Gen {
    rng: SplitMix64,
    named: usize,
}

impl Gen {
    fn pick(&mut self, n: usize) -> usize {
        (self.rng.next_u64() % n as u64) as usize
    }

    fn chance(&mut self, p: f64) -> bool {
        self.rng.next_f64() < p
    }

    fn count(&mut self, max: u64) -> String {
        match self.pick(6) {
            0 => String::new(),
            1 | 2 => format!(" [{}]", self.pick(max as usize + 1)),
            _ => {
                let a = self.pick(max as usize + 1);
                format!(" [{a}, {}]", a + self.pick(3))
            }
        }
    }

    fn attrs(&mut self) -> String {
        let mut s = String::new();
        for guard in ["while", "until"] {
            if self.chance(0.12) {
                let _ = write!(s, " {guard}(G{})", self.pick(3));
                if self.chance(0.4) {
                    s.push_str(if self.chance(0.5) {
                        " then succeed"
                    } else {
                        " then fail"
                    });
                }
            }
        }
        for (cb, p, chance) in [
            ("entry", "E", 0.12),
            ("step", "S", 0.12),
            ("exit", "X", 0.3),
        ] {
            if self.chance(chance) {
                let _ = write!(s, " {cb}({p}{})", self.pick(2));
            }
        }
        s
    }

    fn node(&mut self, depth: usize, root: usize, out: &mut String) {
        let leaf = depth >= 4 || self.chance(0.35);
        if leaf {
            let can_branch = root < self.named;
            match self.pick(if can_branch { 20 } else { 18 }) {
                0..=9 => {
                    let args = if self.chance(0.15) {
                        ", 1, \"s\", true, null, $p"
                    } else {
                        ""
                    };
                    let _ = write!(out, "action [A{}{args}]", self.pick(5));
                }
                10..=13 => {
                    let _ = write!(out, "condition [C{}]", self.pick(3));
                }
                14..=17 => {
                    let d = if self.chance(0.1) {
                        String::new()
                    } else {
                        self.count(300)
                    };
                    let d = if d.is_empty() && self.chance(0.7) {
                        " [100]".into()
                    } else {
                        d
                    };
                    let _ = write!(out, "wait{d}");
                }
                _ => {
                    let target = root + 1 + self.pick(self.named - root);
                    let _ = write!(out, "branch [R{target}]");
                    return;
                }
            }
            out.push_str(&self.attrs());
            return;
        }
        let head = match self.pick(12) {
            0 | 1 => "sequence".to_string(),
            2 | 3 => "selector".to_string(),
            4 => "parallel".to_string(),
            5 => "race".to_string(),
            6 => "all".to_string(),
            7 => {
                let n = 1 + self.pick(3);
                if self.chance(0.5) {
                    let w: Vec<String> = (0..n).map(|_| self.pick(4).to_string()).collect();
                    format!("lotto [{}]", w.join(", "))
                } else {
                    format!("lotto#{n}")
                }
            }
            8 => format!("repeat{}", self.count(3)),
            9 => format!("retry{}", self.count(3)),
            10 => ["flip", "succeed", "fail"][self.pick(3)].to_string(),
            _ => "sequence".to_string(),
        };
        let (head, children) = if let Some(n) = head.strip_prefix("lotto#") {
            ("lotto".to_string(), n.parse().unwrap())
        } else if head.starts_with("lotto [") {
            let n = head.matches(',').count() + 1;
            (head, n)
        } else if ["repeat", "retry", "flip", "succeed", "fail"]
            .iter()
            .any(|k| head.starts_with(k))
        {
            (head, 1)
        } else {
            (head, 1 + self.pick(3))
        };
        let _ = write!(out, "{head}{} {{ ", self.attrs());
        for _ in 0..children {
            self.node(depth + 1, root, out);
            out.push(' ');
        }
        out.push('}');
    }

    fn results(&mut self, n: usize, f: impl Fn(&mut Gen) -> Value) -> Value {
        Value::Array((0..1 + self.pick(n)).map(|_| f(self)).collect())
    }

    fn case(&mut self, index: usize) -> Value {
        self.named = self.pick(3);
        let mut mdsl = String::from("root { ");
        self.node(1, 0, &mut mdsl);
        mdsl.push_str(" }");
        for r in 1..=self.named {
            let _ = write!(mdsl, "\nroot [R{r}] {{ ");
            self.node(1, r, &mut mdsl);
            mdsl.push_str(" }");
        }
        let mut script = Map::new();
        for a in 0..5 {
            let list = self.results(5, |g| match g.pick(100) {
                0..=34 => json!("succeeded"),
                35..=59 => json!("failed"),
                60..=84 => json!("running"),
                85..=89 => Value::Null,
                90..=97 => json!({"promise": 1, "resolve": if g.chance(0.5) { "succeeded" } else { "failed" }}),
                _ => json!({"throw": "scripted failure"}),
            });
            script.insert(format!("A{a}"), list);
        }
        for c in 0..3 {
            let list = self.results(4, |g| match g.pick(50) {
                0 => json!({"throw": "scripted failure"}),
                k => json!(k % 2 == 0),
            });
            script.insert(format!("C{c}"), list);
            let list = self.results(6, |g| json!(g.chance(0.85)));
            script.insert(format!("G{c}"), list);
        }
        if self.chance(0.1) {
            script.insert("X0".into(), json!([null, {"throw": "exit failure"}, null]));
        }
        let dt: Vec<Value> = (0..4)
            .map(|_| json!([0.0, 0.05, 0.1, 0.3][self.pick(4)]))
            .collect();
        let random: Vec<Value> = (0..5)
            .map(|_| json!(self.pick(1000) as f64 / 1000.0))
            .collect();
        json!({
            "name": format!("generated_{index}"),
            "mdsl": mdsl,
            "steps": 6 + self.pick(7),
            "script": script,
            "dt": dt,
            "random": random,
            "props": {"p": 7},
        })
    }
}

/// `count` random cases from `seed`. Promises resolve one step later: a longer delay could let an aborted
/// action's old promise be picked up by its next run in Mistreevous, which polling cannot express.
fn generated_cases(seed: u64, count: usize) -> Vec<Value> {
    let mut g = Gen {
        rng: SplitMix64::new(seed),
        named: 0,
    };
    (0..count).map(|i| g.case(i)).collect()
}

/// Random trees and scripts, run by both. `BT_CONFORMANCE_SEED` and `BT_CONFORMANCE_COUNT` explore more.
#[test]
fn conformance_generated_cases_match_mistreevous() {
    let env = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let seed = env("BT_CONFORMANCE_SEED", 20_240_531);
    let count = env("BT_CONFORMANCE_COUNT", 400) as usize;
    let cases = generated_cases(seed, count);
    let js = run_node(&json!({"valid": cases, "invalid": []}));
    let results = js["valid"].as_array().expect("valid results");
    let (failed, report) = compare_valid(&cases, results, 5);
    assert!(
        failed == 0,
        "{failed} of {count} generated cases (seed {seed}) differ from Mistreevous 4.3.1; the first ones:\n{report}"
    );
}

#[test]
fn conformance_invalid_cases_rejected_by_both() {
    let js = mistreevous();
    let cases = cases()["invalid"].as_array().expect("invalid cases");
    let results = js["invalid"].as_array().expect("invalid results");
    assert_eq!(cases.len(), results.len());
    let mut failures = String::new();
    for (case, js) in cases.iter().zip(results) {
        let name = case["name"].as_str().unwrap_or("?");
        let text = definition(case);
        if js["accepted"] != json!(false) {
            let _ = writeln!(
                failures,
                "case {name}: Mistreevous accepts it: {}",
                shown(&text)
            );
        }
        let ours = match mdsl::parse(&text) {
            Err(e) => Err(format!("parser: {e}")),
            Ok(tree) => Executor::new(&tree, Options::default())
                .map(|_| ())
                .map_err(|e| format!("executor: {e}")),
        };
        if ours.is_ok() {
            let _ = writeln!(
                failures,
                "case {name}: we accept it, Mistreevous says: {}\n  definition: {}",
                js["error"],
                shown(&text)
            );
        }
    }
    assert!(
        failures.is_empty(),
        "invalid definitions not rejected:\n{failures}"
    );
}

#[test]
fn conformance_cases_cover_every_node_type_and_attribute() {
    let valid = cases()["valid"].as_array().expect("valid cases");
    let invalid = cases()["invalid"].as_array().expect("invalid cases");
    assert!(valid.len() >= 40, "only {} valid cases", valid.len());
    assert!(invalid.len() >= 40, "only {} invalid cases", invalid.len());
    let mut seen = BTreeSet::new();
    for case in valid {
        let text = definition(case);
        let tree = mdsl::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", case["name"]));
        for id in tree.all_preorder() {
            let n = tree.node(id);
            seen.insert(n.kind.keyword().to_string());
            let a = &n.attrs;
            for (set, what) in [
                (a.while_.is_some(), "while"),
                (a.until.is_some(), "until"),
                (a.entry.is_some(), "entry"),
                (a.exit.is_some(), "exit"),
                (a.step.is_some(), "step"),
                (
                    a.while_.iter().chain(&a.until).any(|g| g.succeed_on_abort),
                    "then succeed",
                ),
            ] {
                if set {
                    seen.insert(what.to_string());
                }
            }
            if let NodeKind::Lotto { weights: Some(_) } = n.kind {
                seen.insert("lotto weights".into());
            }
        }
        let script = case["script"].to_string();
        if script.contains("\"promise\"") {
            seen.insert("promise".into());
        }
        if script.contains("\"running\"") {
            seen.insert("running".into());
        }
    }
    let want = [
        "root",
        "sequence",
        "selector",
        "parallel",
        "race",
        "all",
        "lotto",
        "repeat",
        "retry",
        "flip",
        "succeed",
        "fail",
        "action",
        "condition",
        "wait",
        "branch",
        "while",
        "until",
        "entry",
        "exit",
        "step",
        "then succeed",
        "lotto weights",
        "promise",
        "running",
    ];
    let missing: Vec<_> = want.iter().filter(|w| !seen.contains(**w)).collect();
    assert!(missing.is_empty(), "no valid case covers {missing:?}");
}
