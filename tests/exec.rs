//! Executor tests: every composite and decorator, guards, callbacks, async actions, randomness, errors,
//! branch instances, and traces (JSON lines round trip and replay).

use bt_builder::exec::{
    text_hash, Callback, Event, Executor, InstanceId, LeafCtx, LeafStatus, Leaves, Options, Random,
    SplitMix64, State, StepReport, Trace,
};
use bt_builder::format::mdsl;
use bt_builder::tree::{Call, Node, NodeId, NodeKind, Tree};
use std::collections::HashMap;

use State::{Failed as F, Ready as Z, Running as R, Succeeded as S};

/// A scripted agent: per function name a list of answers, one per call (the last one repeats), and a log
/// of every call in order.
#[derive(Default)]
struct Agent {
    actions: HashMap<String, Vec<Result<LeafStatus, String>>>,
    bools: HashMap<String, Vec<Result<bool, String>>>,
    used: HashMap<String, usize>,
    log: Vec<String>,
    dt: f64,
}

impl Agent {
    fn new() -> Self {
        Agent::default()
    }

    fn act(mut self, name: &str, answers: &[LeafStatus]) -> Self {
        self.actions
            .insert(name.into(), answers.iter().cloned().map(Ok).collect());
        self
    }

    fn act_err(mut self, name: &str, answers: Vec<Result<LeafStatus, String>>) -> Self {
        self.actions.insert(name.into(), answers);
        self
    }

    fn cond(mut self, name: &str, answers: &[bool]) -> Self {
        self.bools
            .insert(name.into(), answers.iter().copied().map(Ok).collect());
        self
    }

    fn dt(mut self, dt: f64) -> Self {
        self.dt = dt;
        self
    }

    fn next<T: Clone>(
        used: &mut HashMap<String, usize>,
        table: &HashMap<String, Vec<T>>,
        name: &str,
    ) -> Option<T> {
        let list = table.get(name)?;
        let k = used.entry(name.to_string()).or_insert(0);
        let v = list.get((*k).min(list.len().saturating_sub(1))).cloned();
        *k += 1;
        v
    }

    fn calls(&self) -> Vec<&str> {
        self.log.iter().map(String::as_str).collect()
    }
}

use LeafStatus::{Failed as LF, Running as LR, Succeeded as LS};

impl Leaves for Agent {
    fn action(&mut self, ctx: &LeafCtx, call: &Call) -> Result<LeafStatus, String> {
        let first = if ctx.first { "" } else { "~" };
        self.log.push(format!("{first}{}", call.name));
        Agent::next(&mut self.used, &self.actions, &call.name)
            .unwrap_or_else(|| Err(format!("no script for {}", call.name)))
    }

    fn abort(&mut self, _ctx: &LeafCtx, call: &Call) {
        self.log.push(format!("abort {}", call.name));
    }

    fn condition(&mut self, _ctx: &LeafCtx, call: &Call) -> Result<bool, String> {
        self.log.push(format!("?{}", call.name));
        Agent::next(&mut self.used, &self.bools, &call.name)
            .unwrap_or_else(|| Err(format!("no script for {}", call.name)))
    }

    fn callback(&mut self, _ctx: &LeafCtx, kind: Callback, call: &Call) -> Result<(), String> {
        let entry = match kind {
            Callback::Entry => format!("entry {}", call.name),
            Callback::Step => format!("step {}", call.name),
            Callback::Exit { succeeded, aborted } => {
                let how = match (succeeded, aborted) {
                    (_, true) => "aborted",
                    (true, _) => "succeeded",
                    _ => "failed",
                };
                format!("exit {} {how}", call.name)
            }
        };
        self.log.push(entry);
        Ok(())
    }

    fn delta_time(&mut self) -> f64 {
        self.log.push("dt".into());
        self.dt
    }
}

fn tree(text: &str) -> Tree {
    mdsl::parse(text).unwrap_or_else(|e| panic!("parse {text}: {e}"))
}

fn exec(text: &str) -> Executor {
    Executor::new(&tree(text), Options::seeded(1)).expect("build")
}

/// Steps `n` times and returns the states of all instances after each step.
fn run(ex: &mut Executor, agent: &mut Agent, n: usize) -> Vec<Vec<State>> {
    (0..n)
        .map(|_| {
            let r = ex.step(agent);
            assert!(r.error.is_none(), "step {}: {:?}", r.tick, r.error);
            ex.states().to_vec()
        })
        .collect()
}

#[test]
fn exec_sequence_skips_resolved_children_and_stops_at_running() {
    let mut ex = exec("root { sequence { condition [C] action [A] action [B] } }");
    let mut ag = Agent::new()
        .cond("C", &[true])
        .act("A", &[LR, LS])
        .act("B", &[LS]);
    let states = run(&mut ex, &mut ag, 3);
    assert_eq!(states[0], vec![R, R, S, R, Z]);
    assert_eq!(states[1], vec![S, S, S, S, S]);
    // A resolved tree is reset when stepped again, and the condition is asked again.
    assert_eq!(states[2], vec![S, S, S, S, S]);
    assert_eq!(ag.calls(), ["?C", "A", "~A", "B", "?C", "A", "B"]);
}

#[test]
fn exec_sequence_fails_on_first_failure() {
    let mut ex = exec("root { sequence { action [A] action [B] action [C] } }");
    let mut ag = Agent::new().act("A", &[LS]).act("B", &[LF]).act("C", &[LS]);
    assert_eq!(run(&mut ex, &mut ag, 1)[0], vec![F, F, S, F, Z]);
    assert_eq!(ag.calls(), ["A", "B"]);
}

#[test]
fn exec_selector_takes_first_success() {
    let mut ex = exec("root { selector { action [A] action [B] action [C] } }");
    let mut ag = Agent::new()
        .act("A", &[LF])
        .act("B", &[LR, LS])
        .act("C", &[LS]);
    let states = run(&mut ex, &mut ag, 2);
    assert_eq!(states[0], vec![R, R, F, R, Z]);
    assert_eq!(states[1], vec![S, S, F, S, Z]);
    let mut ex = exec("root { selector { action [A] action [B] } }");
    let mut ag = Agent::new().act("A", &[LF]).act("B", &[LF]);
    assert_eq!(run(&mut ex, &mut ag, 1)[0], vec![F, F, F, F]);
}

#[test]
fn exec_parallel_failure_aborts_running_children_with_exit_aborted() {
    let mut ex = exec(
        "root { parallel exit(XP) { action [A] exit(XA) action [B] exit(XB) action [C] exit(XC) } }",
    );
    let mut ag = Agent::new()
        .act("A", &[LR])
        .act("B", &[LR, LF])
        .act("C", &[LS]);
    let states = run(&mut ex, &mut ag, 2);
    assert_eq!(states[0], vec![R, R, R, R, S]);
    assert_eq!(states[1], vec![F, F, Z, F, S]);
    assert_eq!(
        ag.calls(),
        [
            "A",
            "B",
            "C",
            "exit XC succeeded",
            "~A",
            "~B",
            "exit XB failed",
            "abort A",
            "exit XA aborted",
            "exit XP failed",
        ]
    );
}

#[test]
fn exec_parallel_succeeds_when_all_succeed() {
    let mut ex = exec("root { parallel { action [A] action [B] } }");
    let mut ag = Agent::new().act("A", &[LR, LS]).act("B", &[LS]);
    let states = run(&mut ex, &mut ag, 2);
    assert_eq!(states[0], vec![R, R, R, S]);
    assert_eq!(states[1], vec![S, S, S, S]);
}

#[test]
fn exec_race_success_aborts_the_rest_and_all_failures_fail() {
    let mut ex = exec("root { race { action [A] exit(XA) action [B] } }");
    let mut ag = Agent::new().act("A", &[LR]).act("B", &[LR, LS]);
    let states = run(&mut ex, &mut ag, 2);
    assert_eq!(states[1], vec![S, S, Z, S]);
    assert!(ag.calls().contains(&"exit XA aborted"));
    let mut ex = exec("root { race { action [A] action [B] } }");
    let mut ag = Agent::new().act("A", &[LF]).act("B", &[LR, LF]);
    let states = run(&mut ex, &mut ag, 2);
    assert_eq!(states[0], vec![R, R, F, R]);
    assert_eq!(states[1], vec![F, F, F, F]);
}

#[test]
fn exec_all_waits_for_every_child_and_succeeds_if_any_did() {
    let mut ex = exec("root { all { action [A] action [B] } }");
    let mut ag = Agent::new().act("A", &[LF]).act("B", &[LR, LR, LS]);
    let states = run(&mut ex, &mut ag, 3);
    assert_eq!(states[0], vec![R, R, F, R]);
    assert_eq!(states[1], vec![R, R, F, R]);
    assert_eq!(states[2], vec![S, S, F, S]);
    let mut ex = exec("root { all { action [A] action [B] } }");
    let mut ag = Agent::new().act("A", &[LF]).act("B", &[LF]);
    assert_eq!(run(&mut ex, &mut ag, 1)[0], vec![F, F, F, F]);
}

#[test]
fn exec_flip_succeed_fail() {
    let mut ex = exec(
        "root { sequence { flip { action [A] } succeed { action [B] } fail { action [C] } } }",
    );
    let mut ag = Agent::new().act("A", &[LF]).act("B", &[LF]).act("C", &[LS]);
    assert_eq!(run(&mut ex, &mut ag, 1)[0], vec![F, F, S, F, S, F, F, S]);
    let mut ex = exec("root { flip { action [A] } }");
    let mut ag = Agent::new().act("A", &[LR, LS]);
    let states = run(&mut ex, &mut ag, 2);
    assert_eq!(states[0], vec![R, R, R]);
    assert_eq!(states[1], vec![F, F, S]);
}

#[test]
fn exec_repeat_runs_child_once_per_step_and_counts_successes() {
    let mut ex = exec("root { repeat [3] { action [A] } }");
    let mut ag = Agent::new().act("A", &[LS]);
    let states = run(&mut ex, &mut ag, 4);
    assert_eq!(states[0], vec![R, R, S]);
    assert_eq!(states[1], vec![R, R, S]);
    assert_eq!(states[2], vec![R, R, S]);
    assert_eq!(states[3], vec![S, S, S]);
    assert_eq!(ag.calls(), ["A", "A", "A"]);
    let mut ex = exec("root { repeat { action [A] } }");
    let mut ag = Agent::new().act("A", &[LS, LS, LS, LS, LF]);
    let states = run(&mut ex, &mut ag, 5);
    assert!(states[..4].iter().all(|s| s[0] == R));
    assert_eq!(states[4], vec![F, F, F]);
}

#[test]
fn exec_retry_three_is_running_three_steps_and_fails_on_the_fourth() {
    let mut ex = exec("root { retry [3] { action [A] } }");
    let mut ag = Agent::new().act("A", &[LF]);
    let states = run(&mut ex, &mut ag, 4);
    for s in &states[..3] {
        assert_eq!(s, &vec![R, R, F]);
    }
    assert_eq!(states[3], vec![F, F, F]);
    assert_eq!(ag.calls(), ["A", "A", "A"]);
    let mut ex = exec("root { retry { action [A] } }");
    let mut ag = Agent::new().act("A", &[LF, LF, LF, LF, LF, LS]);
    let states = run(&mut ex, &mut ag, 6);
    assert!(states[..5].iter().all(|s| s[0] == R));
    assert_eq!(states[5], vec![S, S, S]);
}

#[test]
fn exec_ranges_draw_from_the_random_source() {
    // floor(r * (max - min + 1) + min): 0.0 -> 2 attempts, 0.99 -> 4.
    for (r, steps_running) in [(0.0, 2), (0.99, 4)] {
        let t = tree("root { retry [2, 4] { action [A] } }");
        let mut ex = Executor::new(
            &t,
            Options {
                random: Random::custom(move || r),
            },
        )
        .unwrap();
        let mut ag = Agent::new().act("A", &[LF]);
        let states = run(&mut ex, &mut ag, steps_running + 1);
        assert!(states[..steps_running].iter().all(|s| s[0] == R));
        assert_eq!(states[steps_running][0], F, "r = {r}");
    }
}

#[test]
fn exec_lotto_uses_weights_and_custom_random() {
    // Tickets [1, 3, 1] (weight 0 counts as 1): 0.1 -> A, 0.3 -> B, 0.7 -> B, 0.9 -> C.
    let t = tree("root { lotto [1, 3, 0] { action [A] action [B] action [C] } }");
    let picks = [0.1, 0.3, 0.7, 0.9];
    let mut k = 0;
    let mut ex = Executor::new(
        &t,
        Options {
            random: Random::custom(move || {
                k += 1;
                picks[k - 1]
            }),
        },
    )
    .unwrap();
    let mut ag = Agent::new().act("A", &[LS]).act("B", &[LS]).act("C", &[LS]);
    run(&mut ex, &mut ag, 4);
    assert_eq!(ag.calls(), ["A", "B", "B", "C"]);
}

#[test]
fn exec_lotto_rejects_random_numbers_outside_unit_interval() {
    let t = tree("root { lotto { action [A] action [B] } }");
    let mut ex = Executor::new(
        &t,
        Options {
            random: Random::custom(|| 1.0),
        },
    )
    .unwrap();
    let r = ex.step(&mut Agent::new());
    let e = r.error.expect("error");
    assert!(e.message.contains("between 0 (inclusive) and 1"), "{e}");
    assert_eq!(e.instance, Some(InstanceId(1)));
}

#[test]
fn exec_seeded_runs_are_deterministic() {
    let text = "root { repeat [30] { lotto { action [A] action [B] action [C] } } }";
    let picks = |seed: u64| {
        let mut ex = Executor::new(&tree(text), Options::seeded(seed)).unwrap();
        let mut ag = Agent::new().act("A", &[LS]).act("B", &[LS]).act("C", &[LS]);
        run(&mut ex, &mut ag, 31);
        ag.log
    };
    let a = picks(7);
    assert_eq!(a.len(), 30);
    assert_eq!(a, picks(7));
    for name in ["A", "B", "C"] {
        assert!(
            a.iter().any(|c| c == name),
            "seed 7 never picks {name}: {a:?}"
        );
    }
    assert_ne!(a, picks(8));
    let mut g = SplitMix64::new(42);
    for _ in 0..1000 {
        let x = g.next_f64();
        assert!((0.0..1.0).contains(&x));
    }
    // SplitMix64's published first output for seed 0.
    assert_eq!(SplitMix64::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
}

#[test]
fn exec_wait_uses_caller_delta_time() {
    let mut ex = exec("root { sequence { wait [1000] action [A] } }");
    let mut ag = Agent::new().act("A", &[LS]).dt(0.3);
    let states = run(&mut ex, &mut ag, 4);
    assert_eq!(states[2], vec![R, R, R, Z]);
    assert_eq!(states[3], vec![S, S, S, S]);
    assert_eq!(ag.calls(), ["dt", "dt", "dt", "dt", "A"]);
    // An unbounded wait never asks for time and never ends.
    let mut ex = exec("root { wait }");
    let mut ag = Agent::new();
    let states = run(&mut ex, &mut ag, 3);
    assert_eq!(states[2], vec![R, R]);
    assert!(ag.log.is_empty());
    // NaN time is an error, as in Mistreevous.
    let mut ex = exec("root { wait [10] }");
    let r = ex.step(&mut Agent::new().dt(f64::NAN));
    assert!(r.error.unwrap().message.contains("NaN"));
}

#[test]
fn exec_guard_aborts_running_subtree_deepest_first() {
    let mut ex = exec(
        "root { selector { sequence while(Ok) exit(XS) { action [A] exit(XA) action [B] exit(XB) } action [C] } }",
    );
    let mut ag = Agent::new()
        .cond("Ok", &[true, true, true, true, true, false])
        .act("A", &[LS])
        .act("B", &[LR])
        .act("C", &[LS]);
    let states = run(&mut ex, &mut ag, 3);
    assert_eq!(states[1], vec![R, R, R, S, R, Z]);
    assert_eq!(states[2], vec![S, S, F, Z, Z, S]);
    let step3: Vec<&str> =
        ag.calls()[ag.calls().iter().rposition(|c| *c == "~B").unwrap() + 1..].to_vec();
    assert_eq!(
        step3,
        ["?Ok", "abort B", "exit XB aborted", "exit XS aborted", "C"]
    );
}

#[test]
fn exec_guard_then_succeed_and_until() {
    let mut ex =
        exec("root { sequence { action [A] until(Done) then succeed exit(X) action [B] } }");
    let mut ag = Agent::new()
        .cond("Done", &[false, false, true])
        .act("A", &[LR])
        .act("B", &[LS]);
    let states = run(&mut ex, &mut ag, 3);
    assert_eq!(states[1], vec![R, R, R, Z]);
    assert_eq!(states[2], vec![S, S, S, S]);
    assert!(ag.calls().contains(&"exit X aborted"));
}

#[test]
fn exec_guards_are_checked_outermost_first_on_every_update() {
    let mut ex = exec("root { sequence while(Outer) { action [A] until(Inner) } }");
    let mut ag = Agent::new()
        .cond("Outer", &[true])
        .cond("Inner", &[false])
        .act("A", &[LR]);
    run(&mut ex, &mut ag, 2);
    assert_eq!(
        ag.calls(),
        ["?Outer", "?Outer", "?Inner", "A", "?Outer", "?Outer", "?Inner", "~A"]
    );
}

#[test]
fn exec_failing_guard_on_a_ready_node_skips_entry_and_exit() {
    let mut ex = exec("root { selector { action [A] while(G) entry(E) exit(X) action [B] } }");
    let mut ag = Agent::new()
        .cond("G", &[false])
        .act("A", &[LS])
        .act("B", &[LS]);
    assert_eq!(run(&mut ex, &mut ag, 1)[0], vec![S, S, F, S]);
    assert_eq!(ag.calls(), ["?G", "B"]);
}

#[test]
fn exec_callbacks_entry_step_exit_order() {
    let mut ex = exec(
        "root entry(RE) exit(RX) { sequence step(SS) { action [A] entry(AE) step(AS) exit(AX) } }",
    );
    let mut ag = Agent::new().act("A", &[LR, LS]);
    run(&mut ex, &mut ag, 2);
    assert_eq!(
        ag.calls(),
        [
            "entry RE",
            "step SS",
            "entry AE",
            "step AS",
            "A",
            "step SS",
            "step AS",
            "~A",
            "exit AX succeeded",
            "exit RX succeeded",
        ]
    );
}

#[test]
fn exec_async_action_is_polled_and_never_blocks() {
    // A long action: started once (first = true), then polled until it answers.
    let mut ex = exec("root { sequence { action [Move] action [Grab] } }");
    let mut ag = Agent::new()
        .act("Move", &[LR, LR, LR, LS])
        .act("Grab", &[LS]);
    let states = run(&mut ex, &mut ag, 4);
    assert!(states[..3].iter().all(|s| s[2] == R && s[3] == Z));
    assert_eq!(states[3], vec![S, S, S, S]);
    assert_eq!(ag.calls(), ["Move", "~Move", "~Move", "~Move", "Grab"]);
}

#[test]
fn exec_running_action_is_told_when_reset() {
    let mut ex = exec("root { action [A] }");
    let mut ag = Agent::new().act("A", &[LR]);
    run(&mut ex, &mut ag, 1);
    let events = ex.reset(&mut ag);
    assert_eq!(ag.calls(), ["A", "abort A"]);
    assert!(events.iter().all(|e| e.tick == 2 && e.to == Z));
    assert_eq!(ex.states(), [Z, Z]);
}

#[test]
fn exec_leaf_errors_stop_the_step_and_keep_states() {
    let mut ex = exec("root { sequence { action [A] action [B] entry(EB) } }");
    let mut ag = Agent::new()
        .act("A", &[LS])
        .act_err("B", vec![Err("arm jammed".into()), Ok(LS)]);
    let r = ex.step(&mut ag);
    let e = r.error.expect("error");
    assert_eq!(e.instance, Some(InstanceId(3)));
    assert!(
        e.message.contains("arm jammed") && e.message.contains("'B'"),
        "{e}"
    );
    assert!(e.to_string().starts_with("error stepping tree: "));
    // A resolved, B never got a state, and nothing above was updated.
    assert_eq!(ex.states(), [Z, Z, S, Z]);
    let r = ex.step(&mut ag);
    assert!(r.error.is_none());
    assert_eq!(ex.states(), [S, S, S, S]);
    // B was Ready again, so its entry callback ran on both attempts.
    assert_eq!(ag.calls(), ["A", "entry EB", "B", "entry EB", "B"]);
    let mut ex = exec("root { condition [C] }");
    let r = ex.step(&mut Agent::new());
    assert!(r.error.unwrap().message.contains("no script for C"));
}

#[test]
fn exec_failure_reason_is_recorded_on_the_event() {
    let mut ex = exec("root { action [A] }");
    let mut ag = Agent::new().act("A", &[LeafStatus::FailedWith("cup not found".into())]);
    let r = ex.step(&mut ag);
    let ev = r
        .events
        .iter()
        .find(|e| e.instance == InstanceId(1))
        .unwrap();
    assert_eq!((ev.from, ev.to), (Z, F));
    assert_eq!(ev.reason.as_deref(), Some("cup not found"));
}

#[test]
fn exec_events_list_every_change_in_order() {
    let mut ex = exec("root { sequence { action [A] action [B] } }");
    let mut ag = Agent::new().act("A", &[LS]).act("B", &[LR, LS]);
    let r1 = ex.step(&mut ag);
    let pairs = |r: &StepReport| -> Vec<(u32, State, State)> {
        r.events
            .iter()
            .map(|e| (e.instance.0, e.from, e.to))
            .collect()
    };
    assert_eq!(r1.tick, 1);
    assert_eq!(r1.root, R);
    assert_eq!(pairs(&r1), [(2, Z, S), (3, Z, R), (1, Z, R), (0, Z, R)]);
    let r2 = ex.step(&mut ag);
    assert_eq!(pairs(&r2), [(3, R, S), (1, R, S), (0, R, S)]);
    let r3 = ex.step(&mut ag);
    // Stepping a resolved tree resets it first: root, then children in pre-order.
    assert_eq!(
        &pairs(&r3)[..4],
        [(0, S, Z), (1, S, Z), (2, S, Z), (3, S, Z)]
    );
}

#[test]
fn exec_branch_instances_and_node_ids() {
    let t = tree(
        "root { sequence { branch [Sub] branch [Sub] } } root [Sub] entry(Never) { action [A] }",
    );
    let mut ex = Executor::new(&t, Options::default()).unwrap();
    // root, sequence, A (first branch), A (second branch): the named root itself is not instantiated.
    assert_eq!(ex.instances().len(), 4);
    let seq = t.children(t.main_root().unwrap())[0];
    let branches = t.children(seq).to_vec();
    let sub = t.named_root("Sub").unwrap();
    let action = t.children(sub)[0];
    assert_eq!(ex.instances_of(action), [InstanceId(2), InstanceId(3)]);
    assert_eq!(ex.instances_of(branches[0]), [InstanceId(2)]);
    assert_eq!(ex.instances_of(branches[1]), [InstanceId(3)]);
    assert_eq!(ex.instance(InstanceId(3)).branches, vec![branches[1]]);
    assert_eq!(ex.instance(InstanceId(3)).parent, Some(InstanceId(1)));
    assert!(ex.instances_of(sub).is_empty());
    let mut ag = Agent::new().act("A", &[LS, LR]);
    run(&mut ex, &mut ag, 1);
    assert_eq!(ex.state(branches[0]), Some(S));
    assert_eq!(ex.state(branches[1]), Some(R));
    assert_eq!(ex.state(action), Some(S));
    assert_eq!(ex.state(sub), None);
    // The named root's entry callback is dropped, as in Mistreevous.
    assert_eq!(ag.calls(), ["A", "A"]);
}

#[test]
fn exec_trace_node_states_follow_branch_instances() {
    let t = tree("root { sequence { branch [Sub] branch [Sub] } } root [Sub] { action [A] }");
    let mut ex = Executor::new(&t, Options::default()).unwrap();
    let mut trace = Trace::new(ex.trace_header());
    let mut ag = Agent::new().act("A", &[LS, LR]);
    trace.push_step(&ex.step(&mut ag));
    let trace = Trace::from_jsonl(&trace.to_jsonl()).unwrap();
    assert_eq!(trace.header.instances[3].branches.len(), 1);
    let seq = t.children(t.main_root().unwrap())[0];
    let branches = t.children(seq).to_vec();
    let action = t.children(t.named_root("Sub").unwrap())[0];
    let at1 = trace.node_states_at(1);
    assert_eq!(at1[&branches[0]], S);
    assert_eq!(at1[&branches[1]], R);
    assert_eq!(at1[&action], S);
    assert_eq!(at1[&seq], R);
    assert!(!at1.contains_key(&t.named_root("Sub").unwrap()));
    assert!(trace.node_states_at(0).values().all(|&s| s == Z));
}

fn add(t: &mut Tree, parent: Option<NodeId>, kind: NodeKind) -> NodeId {
    let id = t.alloc(Node::new(kind));
    match parent {
        Some(p) => t.attach(p, id),
        None => t.add_root(id),
    }
    id
}

fn branch(to: &str) -> NodeKind {
    NodeKind::Branch {
        reference: to.into(),
    }
}

fn named(name: &str) -> NodeKind {
    NodeKind::Root {
        name: Some(name.into()),
    }
}

#[test]
fn exec_build_errors_for_references() {
    // Built in code: these trees never come from text the parser accepts.
    let mut t = Tree::new();
    let main = add(&mut t, None, NodeKind::Root { name: None });
    add(&mut t, Some(main), branch("A"));
    let a = add(&mut t, None, named("A"));
    add(&mut t, Some(a), branch("B"));
    let b = add(&mut t, None, named("B"));
    let back = add(&mut t, Some(b), branch("A"));
    let e = Executor::new(&t, Options::default()).unwrap_err();
    assert_eq!(
        e.message,
        "circular dependency found in branch node references: A => B => A"
    );
    assert_eq!(e.node, Some(a));
    // Pointing B somewhere that does not exist is a missing reference instead.
    t.get_mut(back).unwrap().kind = branch("Nope");
    let e = Executor::new(&t, Options::default()).unwrap_err();
    assert_eq!(e.node, Some(back));
    assert_eq!(
        e.message,
        "subtree 'B' has branch node that references root node 'Nope' which has not been defined"
    );
    // Named roots that no branch reaches are not followed, as in Mistreevous.
    let mut t = Tree::new();
    let main = add(&mut t, None, NodeKind::Root { name: None });
    add(&mut t, Some(main), NodeKind::Action(Call::new("A", vec![])));
    let x = add(&mut t, None, named("X"));
    add(&mut t, Some(x), branch("X"));
    assert!(Executor::new(&t, Options::default()).is_ok());
    let y = add(&mut t, None, named("X"));
    add(&mut t, Some(y), NodeKind::Action(Call::new("B", vec![])));
    let e = Executor::new(&t, Options::default()).unwrap_err();
    assert_eq!(
        e.message,
        "multiple root nodes found with duplicate name 'X'"
    );
}

#[test]
fn exec_build_checks_trees_made_in_code() {
    let mut t = Tree::new();
    let root = t.alloc(Node::new(NodeKind::Root { name: None }));
    t.add_root(root);
    let flip = t.alloc(Node::new(NodeKind::Flip));
    t.attach(root, flip);
    for name in ["A", "B"] {
        let a = t.alloc(Node::new(NodeKind::Action(Call::new(name, vec![]))));
        t.attach(flip, a);
    }
    let e = Executor::new(&t, Options::default()).unwrap_err();
    assert_eq!(e.node, Some(flip));
    assert!(e.message.contains("single child"), "{e}");
    // Fixed, the same tree runs.
    let mut t2 = Tree::new();
    let root = t2.alloc(Node::new(NodeKind::Root { name: None }));
    t2.add_root(root);
    let a = t2.alloc(Node::new(NodeKind::Action(Call::new("A", vec![]))));
    t2.attach(root, a);
    let mut ex = Executor::new(&t2, Options::default()).unwrap();
    let _ = ex.step(&mut Agent::new().act("A", &[LS]));
    assert_eq!(ex.root_state(), S);
    assert!(!ex.is_running());
    assert!(Executor::new(&Tree::new(), Options::default()).is_err());
}

fn traced_run(seed: u64) -> (Trace, Vec<Vec<State>>) {
    let text = "root { sequence { lotto { action [A] action [B] } parallel { retry [2] { action [C] } wait [500] } } }";
    let mut ex = Executor::new(&tree(text), Options::seeded(seed)).unwrap();
    let mut header = ex.trace_header();
    header.tree_hash = Some(text_hash(text));
    let mut trace = Trace::new(header);
    let mut ag = Agent::new()
        .act("A", &[LR, LS])
        .act("B", &[LS])
        .act_err("C", vec![Ok(LF), Err("gripper offline".into()), Ok(LS)])
        .dt(0.2);
    let mut snapshots = vec![ex.states().to_vec()];
    for _ in 0..8 {
        let r = ex.step(&mut ag);
        trace.push_step(&r);
        snapshots.push(ex.states().to_vec());
    }
    (trace, snapshots)
}

#[test]
fn exec_trace_round_trip_and_replay() {
    let (trace, snapshots) = traced_run(3);
    assert_eq!(trace.header.seed, Some(3));
    assert!(trace.steps.iter().any(|s| s.error.is_some()));
    let text = trace.to_jsonl();
    assert_eq!(
        text.lines().count(),
        1 + trace.events.len() + trace.steps.len()
    );
    assert!(text
        .lines()
        .next()
        .unwrap()
        .starts_with(r#"{"type":"header","version":1"#));
    let back = Trace::from_jsonl(&text).expect("parse back");
    assert_eq!(back, trace);
    for (tick, snap) in snapshots.iter().enumerate() {
        assert_eq!(&back.states_at(tick as u64), snap, "tick {tick}");
    }
    assert_eq!(back.last_tick(), 8);
    assert!(back.events_at(1).iter().all(|e| e.tick == 1));
    // Same seed, same run, byte for byte.
    assert_eq!(traced_run(3).0.to_jsonl(), text);
}

#[test]
fn exec_trace_errors_name_the_line() {
    let (trace, _) = traced_run(3);
    let text = trace.to_jsonl();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[2] = "{\"type\":\"event\",\"tick\":1,".into();
    let e = Trace::from_jsonl(&lines.join("\n")).unwrap_err();
    assert_eq!(e.line, 3);
    // An event whose `from` disagrees with the replayed state.
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let k = lines
        .iter()
        .position(|l| l.contains("\"from\":\"ready\""))
        .unwrap();
    lines[k] = lines[k].replace("\"from\":\"ready\"", "\"from\":\"failed\"");
    let e = Trace::from_jsonl(&lines.join("\n")).unwrap_err();
    assert_eq!(e.line, k + 1);
    assert!(e.message.contains("not failed"), "{}", e.message);
    let e = Trace::from_jsonl(&text.lines().skip(1).collect::<Vec<_>>().join("\n")).unwrap_err();
    assert_eq!(e.line, 1);
    assert!(Trace::from_jsonl("").is_err());
}

#[test]
fn exec_state_and_event_serde() {
    assert_eq!(
        serde_json::to_string(&State::Succeeded).unwrap(),
        "\"succeeded\""
    );
    assert_eq!(
        serde_json::from_str::<State>("\"ready\"").unwrap(),
        State::Ready
    );
    assert_eq!(State::parse("mistreevous.running"), Some(State::Running));
    let ev = Event {
        tick: 4,
        instance: InstanceId(2),
        node: bt_builder::tree::NodeId(9),
        from: R,
        to: F,
        reason: None,
    };
    assert_eq!(
        serde_json::to_string(&ev).unwrap(),
        r#"{"tick":4,"instance":2,"node":9,"from":"running","to":"failed"}"#
    );
}

/// An agent whose conditions cannot be answered for the first `hold` asks (a visual check waiting for a
/// model), wrapping the scripted agent.
struct Slow {
    inner: Agent,
    hold: usize,
}

impl Leaves for Slow {
    fn action(&mut self, ctx: &LeafCtx, call: &Call) -> Result<LeafStatus, String> {
        self.inner.action(ctx, call)
    }

    fn condition(&mut self, ctx: &LeafCtx, call: &Call) -> Result<bool, String> {
        self.inner.condition(ctx, call)
    }

    fn condition_ready(&mut self, _ctx: &LeafCtx, _call: &Call) -> bool {
        if self.hold > 0 {
            self.hold -= 1;
            self.inner.log.push("not ready".into());
            return false;
        }
        true
    }

    fn delta_time(&mut self) -> f64 {
        self.inner.delta_time()
    }
}

#[test]
fn exec_a_condition_not_ready_suspends_the_step_and_the_next_step_resumes_it() {
    let text = "root { parallel { wait [250] sequence { action [A] condition [C] action [B] } } }";
    let agent = || {
        Agent::new()
            .act("A", &[LS])
            .act("B", &[LS])
            .cond("C", &[true])
            .dt(0.1)
    };
    // Reference: answered at once.
    let mut sync = exec(text);
    let mut a = agent();
    let mut sync_reports: Vec<StepReport> = Vec::new();
    for _ in 0..4 {
        sync_reports.push(sync.step(&mut a));
    }
    // The same with the condition held back twice.
    let mut slow = exec(text);
    let mut b = Slow {
        inner: agent(),
        hold: 2,
    };
    let first = slow.step(&mut b);
    assert!(first.suspended, "the step stops at the condition");
    assert_eq!(first.tick, 1);
    assert!(slow.is_suspended());
    let second = slow.step(&mut b);
    assert!(second.suspended && second.tick == 1, "still the same step");
    let third = slow.step(&mut b);
    assert!(!third.suspended);
    assert_eq!(third.tick, 1, "the resumed step keeps its number");
    let mut events: Vec<Event> = [first, second, third]
        .into_iter()
        .flat_map(|r| r.events)
        .collect();
    for _ in 0..3 {
        let r = slow.step(&mut b);
        assert!(!r.suspended);
        events.extend(r.events);
    }
    let sync_events: Vec<Event> = sync_reports.into_iter().flat_map(|r| r.events).collect();
    assert_eq!(
        events, sync_events,
        "same state changes as answering at once"
    );
    assert_eq!(slow.states(), sync.states());
    // Every leaf ran once, the wait counted each step's time once (0.1 s per step: done at step 3).
    let calls: Vec<&str> = b.inner.calls().into_iter().filter(|c| *c != "dt").collect();
    assert_eq!(
        calls[..5],
        ["A", "not ready", "not ready", "?C", "B"],
        "nothing before the condition runs twice"
    );
    let answered: Vec<&str> = calls.into_iter().filter(|c| *c != "not ready").collect();
    let sync_calls: Vec<&str> = a.calls().into_iter().filter(|c| *c != "dt").collect();
    assert_eq!(answered, sync_calls);
    let dts = b.inner.calls().iter().filter(|c| **c == "dt").count();
    let sync_dts = a.calls().iter().filter(|c| **c == "dt").count();
    assert_eq!(dts, sync_dts, "no step's time is counted twice");
}
