// Times the reference implementation, mistreevous, on the same definitions the Rust benchmark uses.
// Usage: node mistreevous_bench.js <definitions.json>
// The JSON file holds [{name, mdsl, parse_iters, step_iters}]; prints one JSON object per definition:
// {name, parse_ns, step_ns} (mean nanoseconds per parse and per step).
const fs = require("fs");
const path = require("path");
const { BehaviourTree, validateDefinition, State } = require(path.join(__dirname, "..", "conformance", "node_modules", "mistreevous"));

const cases = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));

// Leaves answer like the Rust side: actions succeed at once; a condition's answer is fixed by its first
// argument (the generator writes "yes" or "no").
const agent = new Proxy({}, {
  get(_target, name) {
    if (typeof name !== "string") return undefined;
    if (name.startsWith("Act")) return () => State.SUCCEEDED;
    if (name.startsWith("Cond")) return (arg) => arg === "yes";
    return undefined;
  },
});

function time(iters, f) {
  // Warm up so the JIT has compiled the hot paths, as the Rust side runs optimised code.
  for (let i = 0; i < Math.max(3, iters / 10); i++) f();
  const start = process.hrtime.bigint();
  for (let i = 0; i < iters; i++) f();
  return Number(process.hrtime.bigint() - start) / iters;
}

for (const c of cases) {
  const parse_ns = time(c.parse_iters, () => {
    const r = validateDefinition(c.mdsl);
    if (!r.succeeded) throw new Error(r.errorMessage);
  });
  const tree = new BehaviourTree(c.mdsl, agent);
  const step_ns = time(c.step_iters, () => tree.step());
  console.log(JSON.stringify({ name: c.name, parse_ns, step_ns, final_state: tree.getState() }));
}
