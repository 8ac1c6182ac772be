// Runs the cases of a case file through the real Mistreevous and prints what happened as JSON.
//
// Usage: node run.js cases.json    (or `node run.js -` to read the cases from stdin)
//
// For each valid case: the expanded tree (type and name of every node in getTreeNodeDetails() pre-order),
// every node's state after every step, the step's error if it threw, and the log of every agent call
// (actions, conditions, guards, callbacks, plus "<random>" and "<dt>" for the random and getDeltaTime
// options) in order. For each invalid case: whether `new BehaviourTree(definition, agent)` threw.
//
// Scripts: `script[name]` is a list of results, one per call of that agent function (the last one repeats;
// an unscripted function returns undefined). A result is
//   "succeeded" | "failed" | "running"      -> State.SUCCEEDED / State.FAILED / State.RUNNING
//   true | false                            -> that boolean
//   null                                    -> undefined
//   {"throw": "message"}                    -> throws an Error
//   {"value": x}                            -> returns x as it is (to test invalid results)
//   {"promise": n, "resolve": r}            -> a Promise resolved with r (mapped as above) just before step
//                                              (call step + n), with the microtasks flushed before that step
//   {"promise": n, "reject": "message"}     -> a Promise rejected the same way
// `dt` lists getDeltaTime() answers per step (the last repeats); `random` lists the numbers the random option
// returns, consumed in order and cycled; `props` are agent properties for `$name` arguments. `mdsl` is a
// string or a list of lines.
"use strict";

const fs = require("fs");
const { BehaviourTree, State } = require("mistreevous");

const STATE_NAMES = {
  [State.READY]: "ready",
  [State.RUNNING]: "running",
  [State.SUCCEEDED]: "succeeded",
  [State.FAILED]: "failed",
};

function mapResult(r) {
  if (r === "succeeded") return State.SUCCEEDED;
  if (r === "failed") return State.FAILED;
  if (r === "running") return State.RUNNING;
  if (r === null || r === undefined) return undefined;
  return r;
}

function flatten(details, out = []) {
  out.push(details);
  for (const child of details.children || []) flatten(child, out);
  return out;
}

function flush() {
  return new Promise((resolve) => setImmediate(resolve));
}

function definition(c) {
  return Array.isArray(c.mdsl) ? c.mdsl.join("\n") : c.mdsl;
}

async function runValid(c) {
  const script = c.script || {};
  const props = c.props || {};
  const dts = c.dt && c.dt.length ? c.dt : [0];
  const randoms = c.random && c.random.length ? c.random : [0.5];
  const used = {};
  const calls = [];
  const deferred = []; // {due, settle}
  let step = 0;
  let randomIndex = 0;

  const next = (name) => {
    const list = script[name];
    if (!list || list.length === 0) return null;
    const k = used[name] || 0;
    used[name] = k + 1;
    return list[Math.min(k, list.length - 1)];
  };

  const invoke = (name, args) => {
    calls.push({ step, fn: name, args });
    const r = next(name);
    if (r !== null && typeof r === "object") {
      if ("throw" in r) throw new Error(r.throw);
      if ("value" in r) return r.value;
      if ("promise" in r) {
        return new Promise((resolve, reject) => {
          deferred.push({
            due: step + r.promise,
            settle: () => ("reject" in r ? reject(r.reject) : resolve(mapResult(r.resolve))),
          });
        });
      }
    }
    return mapResult(r);
  };

  const agent = new Proxy(
    {},
    {
      get(_target, name) {
        if (typeof name !== "string") return undefined;
        if (Object.prototype.hasOwnProperty.call(props, name)) return props[name];
        return (...args) => invoke(name, args);
      },
    }
  );

  const options = {
    random: () => {
      calls.push({ step, fn: "<random>", args: [] });
      const v = randoms[randomIndex % randoms.length];
      randomIndex += 1;
      return v;
    },
    getDeltaTime: () => {
      calls.push({ step, fn: "<dt>", args: [] });
      return dts[Math.min(step - 1, dts.length - 1)];
    },
  };

  let tree;
  try {
    tree = new BehaviourTree(definition(c), agent, options);
  } catch (e) {
    return { name: c.name, ok: false, error: e.message };
  }

  const nodes = flatten(tree.getTreeNodeDetails()).map((d) => ({ type: d.type, name: d.name }));
  const steps = [];
  for (step = 1; step <= c.steps; step++) {
    for (const d of deferred.filter((d) => d.due === step)) d.settle();
    await flush();
    let error = null;
    try {
      tree.step();
    } catch (e) {
      error = e.message;
    }
    const states = flatten(tree.getTreeNodeDetails()).map((d) => STATE_NAMES[d.state]);
    steps.push({ root: STATE_NAMES[tree.getState()], states, error });
  }
  return { name: c.name, ok: true, nodes, steps, calls };
}

function runInvalid(c) {
  try {
    new BehaviourTree(definition(c), {});
    return { name: c.name, accepted: true, error: null };
  } catch (e) {
    return { name: c.name, accepted: false, error: e.message };
  }
}

async function main() {
  const file = process.argv[2];
  if (!file) {
    console.error("usage: node run.js cases.json | -");
    process.exit(2);
  }
  const input = JSON.parse(fs.readFileSync(file === "-" ? 0 : file, "utf8"));
  const valid = [];
  for (const c of input.valid || []) valid.push(await runValid(c));
  const invalid = (input.invalid || []).map(runInvalid);
  process.stdout.write(JSON.stringify({ valid, invalid }));
}

main().catch((e) => {
  console.error(e && e.stack ? e.stack : String(e));
  process.exit(1);
});
