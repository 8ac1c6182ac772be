// Times the reference implementation, mistreevous, on the same definitions the Rust benchmark uses.
// Usage: node mistreevous_bench.js <definitions.json>
// The JSON file holds [{name, mdsl, batches?, batch_ms?, parse_iters?, step_iters?}]; prints one JSON object
// per definition: {name, parse_ns, step_ns, parse_best_ns, step_best_ns, final_state, actions, conditions,
// parse_iters, step_iters}: the median (and the fastest) over `batches` batches (default 5) of the mean
// nanoseconds per parse and per step, the root state after the last step, how many action and condition
// calls one step makes (so the Rust side can check both do the same work), and the iterations per batch
// (fixed when given, else calibrated to `batch_ms`, default 50 ms per batch).
const fs = require("fs");
const path = require("path");
const { BehaviourTree, validateDefinition, State } = require(path.join(__dirname, "..", "conformance", "node_modules", "mistreevous"));

const cases = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));

// Leaves answer like the Rust side: actions succeed at once; a condition's answer is fixed by its first
// argument (the generator writes "yes" or "no"). The agent is a plain object with one function per name in
// the definition (a Proxy would put a trap on every lookup and slow mistreevous down unfairly).
const calls = { actions: 0, conditions: 0 };
function agentFor(mdsl) {
  const agent = {};
  for (const [, name] of mdsl.matchAll(/\[\s*((?:Act|Cond)[A-Za-z0-9_]*)/g)) {
    if (name.startsWith("Act")) {
      agent[name] = () => {
        calls.actions++;
        return State.SUCCEEDED;
      };
    } else {
      agent[name] = (arg) => {
        calls.conditions++;
        return arg === "yes";
      };
    }
  }
  return agent;
}

// Median over `batches` batches of the mean nanoseconds per call of `f`. Without a fixed `iters`, the
// iterations per batch are calibrated (as on the Rust side) so that one batch takes at least `batchMs`.
function time(iters, batches, batchMs, f) {
  const batch = (n) => {
    const start = process.hrtime.bigint();
    for (let i = 0; i < n; i++) f();
    return Number(process.hrtime.bigint() - start);
  };
  // Warm up so the JIT has compiled the hot paths, as the Rust side runs optimised code: at least 3 calls
  // and 300 ms. The second half of the warm-up gives the time per call that sizes the batches.
  let calls = 0;
  let spent = 0;
  let late = { calls: 0, ns: 0 };
  while (calls < 3 || spent < 300e6) {
    const ns = batch(1);
    calls++;
    spent += ns;
    if (spent >= 150e6) late = { calls: late.calls + 1, ns: late.ns + ns };
  }
  if (!iters) {
    const perCall = late.calls ? late.ns / late.calls : spent / calls;
    iters = Math.max(1, Math.ceil((batchMs * 1e6) / perCall));
    // A pilot batch confirms the estimate (the warm-up may still have run unoptimised code).
    for (;;) {
      const ns = batch(iters);
      if (ns >= 0.8 * batchMs * 1e6) break;
      iters = Math.ceil(iters * Math.min(10, Math.max(1.2, (batchMs * 1e6) / Math.max(ns, 1))));
    }
  }
  const per = [];
  for (let b = 0; b < batches; b++) per.push(batch(iters) / iters);
  per.sort((a, b) => a - b);
  return { ns: per[Math.floor(per.length / 2)], best: per[0], iters };
}

for (const c of cases) {
  const batches = c.batches || 5;
  const batchMs = c.batch_ms || 50;
  const parse = time(c.parse_iters, batches, batchMs, () => {
    const r = validateDefinition(c.mdsl);
    if (!r.succeeded) throw new Error(r.errorMessage);
  });
  const tree = new BehaviourTree(c.mdsl, agentFor(c.mdsl));
  // One step on its own, counting the agent calls (every generated tree resolves in one step).
  tree.step();
  calls.actions = 0;
  calls.conditions = 0;
  tree.step();
  const { actions, conditions } = calls;
  const step = time(c.step_iters, batches, batchMs, () => tree.step());
  console.log(
    JSON.stringify({
      name: c.name,
      parse_ns: parse.ns,
      step_ns: step.ns,
      parse_best_ns: parse.best,
      step_best_ns: step.best,
      final_state: tree.getState(),
      actions,
      conditions,
      parse_iters: parse.iters,
      step_iters: step.iters,
    })
  );
}
