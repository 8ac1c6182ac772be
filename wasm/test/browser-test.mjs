// The browser test of the web build: serves the built folder on 127.0.0.1, opens it in Debian's headless
// Chromium (driven by playwright-core, never a downloaded browser), waits for the first frame, runs the
// cafe demo through the JavaScript handle until the tree succeeds, opens a folder of published-layout
// scene files through the handle, answers an "ask me" visual check (its camera image kept), opens a demo link that autoplays
// another scene, edits the scene in the 3D viewport with real mouse and keyboard events (a click picks
// the cup, a drag of the gizmo's x arrow moves it, Ctrl+Z restores the environment JSON exactly, a drag
// onto the bucket changes asset_object_relations), and saves screenshots of the viewport and the tree.
// Any panic, page error or console error fails it. Prints the .wasm size (raw and gzip) and the time from
// page load to the first frame.
//
//   node wasm/test/browser-test.mjs [--dist DIR] [--out DIR] [--chromium PATH] [--no-webgpu]

import { chromium } from "playwright-core";
import fs from "node:fs";
import http from "node:http";
import path from "node:path";
import zlib from "node:zlib";

const GOAL_RAW = 12 * 1024 * 1024;
const GOAL_GZIP = 4 * 1024 * 1024;
const GOAL_FIRST_FRAME_MS = 3000;

function parseArgs(argv) {
  const a = {
    dist: "target/web-dist",
    out: "target/web-test",
    chromium: process.env.CHROMIUM || "/usr/bin/chromium",
    webgpu: true,
  };
  for (let i = 0; i < argv.length; i++) {
    const k = argv[i];
    if (k === "--dist") a.dist = argv[++i];
    else if (k === "--out") a.out = argv[++i];
    else if (k === "--chromium") a.chromium = argv[++i];
    else if (k === "--no-webgpu") a.webgpu = false;
    else throw new Error(`unknown option ${k}`);
  }
  return a;
}

const TYPES = {
  ".html": "text/html; charset=utf-8",
  ".js": "text/javascript; charset=utf-8",
  ".mjs": "text/javascript; charset=utf-8",
  ".wasm": "application/wasm",
  ".json": "application/json",
  ".css": "text/css",
  ".png": "image/png",
};

/** What one visual-check image sent to the stub model looked like. */
function pngFacts(dataUrl) {
  const b64 = dataUrl.replace(/^data:image\/png;base64,/, "");
  const png = Buffer.from(b64, "base64");
  const facts = { bytes: png.length, png: png.subarray(1, 4).toString() === "PNG" };
  if (!facts.png) return facts;
  facts.width = png.readUInt32BE(16);
  facts.height = png.readUInt32BE(20);
  // The pixels' variety: distinct byte values of the inflated image data (a blank image has a handful).
  const idat = [];
  for (let at = 8; at + 8 <= png.length; ) {
    const len = png.readUInt32BE(at);
    const type = png.subarray(at + 4, at + 8).toString();
    if (type === "IDAT") idat.push(png.subarray(at + 8, at + 8 + len));
    at += 12 + len;
  }
  const data = zlib.inflateSync(Buffer.concat(idat));
  facts.distinct_bytes = new Set(data).size;
  return facts;
}

/**
 * A stand-in vision-language model (OpenAI chat completions): answers the cafe tree's visual checks so
 * that one cup is checked, found empty and thrown away, then the goal holds. Records what it was sent.
 */
function stubModel(req, body, calls) {
  const r = JSON.parse(body);
  const user = r.messages.filter((m) => m.role === "user").pop();
  const parts = Array.isArray(user.content) ? user.content : [{ type: "text", text: user.content }];
  const text = parts.filter((p) => p.type === "text").map((p) => p.text).join("\n");
  const image = parts.find((p) => p.type === "image_url");
  const q = (text.match(/"([^"]+)"/) || [null, text])[1];
  const goalSeen = calls.filter((c) => /no cups on the table/.test(c.question)).length;
  let yes = true;
  if (/no cups on the table/.test(q)) yes = goalSeen > 0;
  else if (/contains liquid/.test(q)) yes = false;
  calls.push({
    question: q,
    answer: yes ? "yes" : "no",
    authorization: req.headers.authorization || null,
    image: image ? pngFacts(image.image_url.url) : null,
  });
  const content = JSON.stringify({ answer: yes ? "yes" : "no", reason: "the stand-in model's scripted answer" });
  return {
    id: `stub-${calls.length}`,
    object: "chat.completion",
    created: 0,
    model: "stub-vlm",
    choices: [{ index: 0, message: { role: "assistant", content }, finish_reason: "stop" }],
  };
}

/**
 * A static file server on 127.0.0.1 (a free port) with the stand-in model at /v1/chat/completions;
 * resolves to its base URL, the model's calls and a close function.
 */
function serve(root) {
  const base = path.resolve(root);
  const calls = [];
  const server = http.createServer((req, res) => {
    const url = new URL(req.url, "http://127.0.0.1");
    if (req.method === "POST" && url.pathname === "/v1/chat/completions") {
      let body = "";
      req.on("data", (c) => (body += c));
      req.on("end", () => {
        try {
          const reply = stubModel(req, body, calls);
          res.writeHead(200, { "Content-Type": "application/json" });
          res.end(JSON.stringify(reply));
        } catch (e) {
          res.writeHead(400, { "Content-Type": "application/json" });
          res.end(JSON.stringify({ error: { message: String(e) } }));
        }
      });
      return;
    }
    if (url.pathname === "/favicon.ico") {
      res.writeHead(204);
      res.end();
      return;
    }
    let file = path.normalize(path.join(base, decodeURIComponent(url.pathname)));
    if (!file.startsWith(base)) {
      res.writeHead(403);
      res.end();
      return;
    }
    if (fs.existsSync(file) && fs.statSync(file).isDirectory()) file = path.join(file, "index.html");
    fs.readFile(file, (err, body) => {
      if (err) {
        res.writeHead(404);
        res.end("not found");
        return;
      }
      res.writeHead(200, {
        "Content-Type": TYPES[path.extname(file)] || "application/octet-stream",
        "Cache-Control": "no-store",
      });
      res.end(body);
    });
  });
  return new Promise((resolve) => {
    server.listen(0, "127.0.0.1", () => {
      const { port } = server.address();
      resolve({ url: `http://127.0.0.1:${port}`, calls, close: () => new Promise((r) => server.close(r)) });
    });
  });
}

/**
 * A folder of scene files in the layout of the paper's published samples, written for this test (our
 * own names, words and numbers): an environment JSON with the five top-level sections, "right situation"
 * and "default situation" maps with null fields and a "TODO", and a node-definition JSON5 with `//`
 * comments, trailing commas and GoalCheck's @what_to_check / @where_to_check.
 */
const PUBLISHED_ENV = `{
    "semantic_map_locations": {
        "shelf_spot": {"position": [1.2, -0.2, 0], "orientation": [0, 0, 0, 1]},
        "sink_spot": {"position": [0.3, -1.0, 0], "orientation": [0, 0, -0.7071068, 0.7071068]},
        "recycle_spot": {"position": [0.6, 0.7, 0], "orientation": [0, 0, 0.7071068, 0.7071068]}
    },
    "objects_metadata": {
        "bottle": {
            "right situation": {
                "grasp_type": "power", "hand_laterality": "right",
                "approach_direction": [1.0, 0.0, 0.0], "depart_direction": [0.0, 0.0, 1.0],
                "nav_position": [0.5, 0.0, 0.0],
                "bring_frame": "{find_result}", "bring_position": [-0.1, 0.0, 0.0], "bring_orientation": [0, 0, 0, 1]
            }
        }
    },
    "assets_metadata": {
        "shelf": {
            "default situation": {
                "detach_direction": [0.0, 0.0, 0.1], "attach_direction": [0.0, 0.0, -0.1],
                "nav_position": null,
                "bring_frame": "{find_result}", "bring_position": [0.0, 0.0, 0.12], "bring_orientation": [0.0, 0.0, 0.0, 1.0],
                "TODO": "measure how far the bottle may lean before it tips"
            }
        },
        "recycle_bin": {
            "default situation": {
                "nav_position": [0.55, 0.0, 0.0],
                "bring_frame": "{find_result}", "bring_position": [0.0, 0.0, 0.2], "bring_orientation": [0, 0, 0, 1]
            }
        },
        "sink_basin": {
            "right situation": {
                "nav_position": null,
                "bring_frame": "{find_result}", "bring_position": [0.0, 0.0, 0.2], "bring_orientation": [0, 0, 0, 1],
                "pour_frame": "todo", "pour_axis_position": "todo", "pour_axis_direction": "todo"
            }
        }
    },
    "asset_object_relations": {
        "shelf": ["bottle"],
        "recycle_bin": [],
        "sink_basin": []
    },
    "location_asset_relations": {
        "shelf_spot": ["shelf"],
        "recycle_spot": ["recycle_bin"],
        "sink_spot": ["sink_basin"]
    }
}
`;
const PUBLISHED_DEFS = `{
    "Actions": [
        {
            "Node": "PickUp", //Go to @location, look for @object on @asset and grasp it
            "@object":"",
            "@asset":"",
            "@location":"",
        },
        {
            "Node": "PourIntoBucket", //Go to @location and tilt @object above @asset until it is empty. Needs @object in the hand.
            "@object":"",
            "@asset":"",
            "@location":"",
        },
        {
            "Node": "ThrowAway", //Go to @location and let @object fall into @asset. Needs @object in the hand.
            "@object":"",
            "@asset":"",
            "@location":"",
        },
    ],
    // Conditions leave the robot where it is.
    "Conditions": [
        {
            "Node": "VisualCheck", //True when a vision language model sees that @true_situation holds.
            "@true_situation":"",
        },
        {
            "Node": "GoalCheck", //Reserved: the final check that the goal holds.
            "@what_to_check":"",
            "@where_to_check":"",
        },
    ],
}
`;
/** The paper's tree shape on that folder: the goal check first, else retry the work and check again. */
const PUBLISHED_TREE = `root {
    selector {
        action [GoalCheck, "the bottle is in the recycle bin", "current_loc"]
        retry [5] {
            sequence {
                sequence {
                    action [PickUp, "bottle", "shelf", "shelf_spot"]
                    selector {
                        sequence {
                            condition [VisualCheck, "the bottle still holds some liquid"]
                            action [PourIntoBucket, "bottle", "sink_basin", "sink_spot"]
                            action [ThrowAway, "bottle", "recycle_bin", "recycle_spot"]
                        }
                        action [ThrowAway, "bottle", "recycle_bin", "recycle_spot"]
                    }
                }
                action [GoalCheck, "the bottle is in the recycle bin", "current_loc"]
            }
        }
    }
}
`;

const MB = (n) => (n / 1048576).toFixed(2);

function check(cond, message) {
  if (!cond) throw new Error(message);
}

/** Opens a page that records console errors, page errors and crashes into `problems`. */
async function openPage(browser, problems, label) {
  const page = await browser.newPage({ viewport: { width: 1600, height: 960 } });
  page.on("console", (msg) => {
    const line = `[${label}] console.${msg.type()}: ${msg.text()}`;
    if (msg.type() === "error") problems.push(line);
    else if (msg.type() === "warning") console.log(line);
    if (/panicked/i.test(msg.text()) && msg.type() !== "error") problems.push(line);
  });
  page.on("pageerror", (e) => problems.push(`[${label}] page error: ${e.message}`));
  page.on("crash", () => problems.push(`[${label}] the page crashed`));
  return page;
}

/** Waits for the app's handle and its first painted frame; returns the state then. */
async function firstFrame(page, timeout = 60000) {
  await page.waitForFunction(() => window.btBuilder && window.btBuilder.firstFrameMs() !== null, null, {
    timeout,
  });
  return page.evaluate(() => window.btBuilder.state());
}

/**
 * Waits until the app has drawn `n` more frames, so that the mouse and key events sent before have been
 * seen by a frame (each handle call asks for a repaint, so polling the state draws frames too).
 */
async function frames(page, n = 2) {
  await page.evaluate(async (n) => {
    const bt = window.btBuilder;
    const f0 = bt.state().frames;
    const until = performance.now() + 5000;
    while (bt.state().frames < f0 + n && performance.now() < until) {
      await new Promise((r) => requestAnimationFrame(r));
    }
  }, n);
}

/** Whole CSS pixels: what the page's mouse events carry (MouseEvent.clientX is an integer). */
const px = (p) => [Math.round(p[0]), Math.round(p[1])];

/**
 * A real click (playwright's mouse: move, press, release) at page point `p`. The release follows the
 * press at once, as a person's does: eframe runs a frame on each of them, and a frame of headless
 * Chromium's software GPU can take longer than egui's longest click (0.8 s).
 */
async function mouseClick(page, p) {
  const [x, y] = px(p);
  await page.mouse.move(x, y);
  await frames(page);
  await page.mouse.down();
  await page.mouse.up();
  await frames(page, 3);
}

/** A real drag: press at `from`, move to `to` in `n` steps (a frame each), release there. */
async function mouseDrag(page, from, to, n) {
  const [x0, y0] = px(from);
  const [x1, y1] = px(to);
  await page.mouse.move(x0, y0);
  await frames(page);
  await page.mouse.down();
  await frames(page);
  for (let k = 1; k <= n; k++) {
    await page.mouse.move(Math.round(x0 + ((x1 - x0) * k) / n), Math.round(y0 + ((y1 - y0) * k) / n));
    await frames(page, 1);
  }
  await page.mouse.up();
  await frames(page, 3);
}

/**
 * Scene editing in the 3D viewport with the mouse, as tests/ui_scene3d.rs does natively with egui
 * pointer events: every edit goes through real mouse (and keyboard) events sent by playwright; the
 * handle only reads where the viewport drew things (`sceneScreen()`, `sceneScreenOf()`,
 * `sceneWorldAt()`), the environment JSON (`sceneJson()`) and the state. On a page of its own showing
 * the cafe scene at tick 0: (1) a click on cup_1 selects it and shows the Scene tab and the gizmo,
 * (2) a drag of the gizmo's x arrow by 0.10 m moves the cup that far in x as one scene edit, (3) Ctrl+Z
 * restores the environment JSON byte for byte, (4) dragging the gizmo's centre square onto the bucket
 * puts the cup in the bucket and `asset_object_relations` lists it there.
 */
async function sceneEditingWithTheMouse(browser, server, problems, args) {
  const label = "scene 3D (mouse)";
  const fail = (cond, message) => check(cond, `${label}: ${message}`);
  const page = await openPage(browser, problems, "scene3d");
  await page.goto(`${server.url}/?scene=cafe&session=0`, { waitUntil: "load" });
  await firstFrame(page);
  await frames(page, 3);
  const screen = () => page.evaluate(() => window.btBuilder.sceneScreen());
  const envText = () => page.evaluate(() => window.btBuilder.sceneJson());
  const state = () => page.evaluate(() => window.btBuilder.state());
  const chatShown = async () => (await page.evaluate(() => window.btBuilder.layout())).panels.chat !== null;
  const item = (s, kind, name) => s.items.find((i) => i.kind === kind && i.name === name);
  const inside = (b, p) => b && p && p[0] > b[0] && p[0] < b[2] && p[1] > b[1] && p[1] < b[3];
  // Where a click picks: the view, not the head camera's inset over it.
  const inView = (s, p) => inside(s.viewport, p) && !inside(s.inset, p);
  const sel = (s) => (s.selection ? `${s.selection.kind} ${s.selection.name}` : "nothing");
  const cupOf = (text) => JSON.parse(text).simulation.instances.cup_1;

  // 1. Picking: a click on the cup selects it, the Scene tab opens, the gizmo sits on the cup.
  const s0 = await screen();
  fail(s0.viewport, "the 3D viewport was drawn (sceneScreen().viewport is null)");
  // CSS pixels (sceneScreen) are the layout's physical pixels over the device pixel ratio.
  const { lay, dpr } = await page.evaluate(() => ({ lay: window.btBuilder.layout(), dpr: window.devicePixelRatio }));
  const panel = lay.panels.viewport.map((v) => v / dpr);
  fail(
    s0.viewport[0] >= panel[0] - 1 && s0.viewport[1] >= panel[1] - 1 && s0.viewport[2] <= panel[2] + 1 && s0.viewport[3] <= panel[3] + 1,
    `the view ${JSON.stringify(s0.viewport)} is inside the viewport panel ${JSON.stringify(panel)} (CSS pixels, ratio ${dpr})`,
  );
  fail(s0.selection === null, `nothing is selected at first, not ${sel(s0)}`);
  fail(await chatShown(), "the Chat tab shows at first");
  const cup = item(s0, "object", "cup_1");
  fail(cup && inView(s0, cup.center), `cup_1 is in the viewport: ${JSON.stringify(cup)} in ${JSON.stringify(s0.viewport)}`);
  await mouseClick(page, cup.center);
  const s1 = await screen();
  console.log(`${label}: clicked cup_1 at ${px(cup.center)} -> selection ${sel(s1)}; viewport ${s1.viewport.map(Math.round)}`);
  fail(s1.selection && s1.selection.kind === "object" && s1.selection.name === "cup_1",
    `a click on the cup selects it, not ${sel(s1)}`);
  fail(!(await chatShown()), "the pick shows the Scene tab (the Chat tab is still shown)");
  fail(s1.gizmo && s1.gizmo.x && s1.gizmo.plane, `the gizmo shows on the cup: ${JSON.stringify(s1.gizmo)}`);

  // 2. The x arrow: grab it and drag by what 0.10 m along x is on screen at the grab point (as the
  //    arrow measures it: where the pointer's ray meets the plane at the cup's height). Mouse events
  //    carry whole pixels, and x runs nearly towards the camera here (about 8 px for 0.10 m), so the
  //    whole pixel nearest to 0.10 m is the target.
  const before = await envText();
  const p0 = cupOf(before).position;
  const g = s1.gizmo;
  const grab = px(g.x);
  const aim = await page.evaluate(
    ([gx, gy, z, want]) => {
      const bt = window.btBuilder;
      const at = bt.sceneWorldAt(gx, gy, z);
      if (!at) return null;
      const ideal = bt.sceneScreenOf(at[0] + want, at[1], at[2]);
      if (!ideal) return { at, ideal };
      let best = null;
      for (let dx = -2; dx <= 2; dx++) {
        for (let dy = -2; dy <= 2; dy++) {
          const c = [Math.round(ideal[0]) + dx, Math.round(ideal[1]) + dy];
          const w = bt.sceneWorldAt(c[0], c[1], z);
          const m = w && w[0] - at[0];
          if (w && (!best || Math.abs(m - want) < Math.abs(best.m - want))) best = { c, m };
        }
      }
      return { at, ideal, best };
    },
    [...grab, p0[2], 0.1],
  );
  fail(aim, `the grab point ${grab} meets the plane z = ${p0[2]}`);
  fail(aim.ideal && aim.best && inView(s1, aim.best.c), `0.10 m further along x is in the view: ${JSON.stringify(aim)}`);
  const to = aim.best.c;
  await mouseDrag(page, grab, to, 8);
  const moved = await envText();
  const s2 = await screen();
  const p1 = cupOf(moved).position;
  const dx = p1[0] - p0[0];
  console.log(
    `${label}: dragged the x arrow ${grab} -> ${to} (${aim.best.m.toFixed(4)} m along x there): ` +
      `cup_1 ${JSON.stringify(p0)} -> ${JSON.stringify(p1)}; scene revision ${s1.scene_revision} -> ${s2.scene_revision}`,
  );
  fail(Math.abs(dx - 0.1) < 0.01, `the drag moves cup_1 about 0.10 m in x, not ${dx.toFixed(4)} m`);
  fail(Math.abs(dx - aim.best.m) < 0.002,
    `the cup moves by what the pointer's path measures (${aim.best.m.toFixed(4)} m), not ${dx.toFixed(4)} m`);
  fail(Math.abs(p1[1] - p0[1]) < 1e-9, `y is unchanged: ${p0[1]} -> ${p1[1]}`);
  fail(Math.abs(p1[2] - p0[2]) < 1e-9, `still resting on the table top: z ${p0[2]} -> ${p1[2]}`);
  fail(s2.scene_revision === s1.scene_revision + 1,
    `one scene edit for the whole drag (revision ${s1.scene_revision} -> ${s2.scene_revision})`);
  fail(!s2.dragging && s2.can_undo, "the drag ended and can be undone");
  const st = await state();
  fail(/Moved instance 'cup_1'/.test(st.status), `the status says what moved: ${st.status}`);

  // 3. Ctrl+Z on the keyboard restores the environment byte for byte.
  await page.keyboard.press("Control+z");
  await frames(page, 3);
  const undone = await envText();
  const s3 = await screen();
  console.log(`${label}: Ctrl+Z -> the environment JSON ${undone === before ? "is" : "is NOT"} byte-identical (${undone.length} bytes)`);
  fail(undone === before, `Ctrl+Z restores the environment JSON exactly (cup_1 at ${JSON.stringify(cupOf(undone).position)})`);
  fail(s3.scene_revision === s2.scene_revision + 1, `the undo is one scene change (revision ${s3.scene_revision})`);

  // 4. Drop the cup onto the bucket: the gizmo's centre square dragged over the bucket's top.
  const relations = (text) => JSON.parse(text).asset_object_relations;
  fail(!(relations(undone).bucket || []).some((r) => r.includes("cup")), "the bucket holds no cup at first");
  let s4 = s3;
  if (!(s4.selection && s4.selection.name === "cup_1")) {
    await mouseClick(page, item(s4, "object", "cup_1").center);
    s4 = await screen();
  }
  fail(s4.selection && s4.selection.name === "cup_1" && s4.gizmo, `cup_1 is selected again: ${sel(s4)}`);
  const bucket = item(s4, "asset", "bucket");
  fail(bucket && inView(s4, bucket.top), `the bucket's top is in the viewport: ${JSON.stringify(bucket)}`);
  await mouseDrag(page, s4.gizmo.plane, bucket.top, 12);
  const dropped = await envText();
  const s5 = await screen();
  const rel = relations(dropped);
  const c = cupOf(dropped);
  console.log(
    `${label}: dragged the centre square ${px(s4.gizmo.plane)} -> the bucket ${px(bucket.top)}: cup_1 on ${c.asset} at ` +
      `${JSON.stringify(c.position)}; asset_object_relations ${JSON.stringify(rel)}`,
  );
  fail(s5.scene_revision === s4.scene_revision + 1, `the drop is one scene edit (revision ${s4.scene_revision} -> ${s5.scene_revision})`);
  fail(c.asset === "bucket", `cup_1 now starts in the bucket, not on ${c.asset}`);
  fail(JSON.stringify(rel.bucket) === JSON.stringify(["(inside_something)cup"]),
    `asset_object_relations.bucket lists the cup: ${JSON.stringify(rel.bucket)}`);
  fail(JSON.stringify(rel.table) === JSON.stringify(["(on_something)cup"]), `cup_2 keeps the table's relation: ${JSON.stringify(rel.table)}`);
  fail(!(await page.evaluate(() => window.btBuilder.hasPanicked())), "no panic");
  const shot = path.join(args.out, "browser-scene3d.png");
  await page.screenshot({ path: shot });
  console.log(`${label}: passed; screenshot ${shot}`);
  await page.close();
  return { dx, revision: s5.scene_revision, bucket: rel.bucket };
}

async function launch(exe, extra) {
  return chromium.launch({
    executablePath: exe,
    headless: true,
    args: [
      "--no-sandbox",
      "--disable-background-networking",
      "--disable-component-update",
      "--no-first-run",
      "--disable-sync",
      "--disable-dev-shm-usage",
      ...extra,
    ],
  });
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const wasmFile = path.join(args.dist, "bt-builder-web_bg.wasm");
  check(fs.existsSync(wasmFile), `${wasmFile} is missing: run bash wasm/build.sh first`);
  check(fs.existsSync(args.chromium), `${args.chromium} is missing: apt-get install -y chromium`);
  fs.mkdirSync(args.out, { recursive: true });

  const wasm = fs.readFileSync(wasmFile);
  const raw = wasm.length;
  const gzip = zlib.gzipSync(wasm, { level: 9 }).length;
  console.log(`wasm size: ${raw} bytes raw (${MB(raw)} MB), ${gzip} bytes gzip -9 (${MB(gzip)} MB)`);

  const server = await serve(args.dist);
  const problems = [];
  const summary = { wasm_raw_bytes: raw, wasm_gzip_bytes: gzip };
  let browser = await launch(args.chromium, []);
  try {
    console.log(`browser: ${browser.version()}; page: ${server.url}/`);

    // 1. The page on its own: the cafe demo, first frame, the handle.
    const page = await openPage(browser, problems, "webgl2");
    const t0 = Date.now();
    await page.goto(`${server.url}/`, { waitUntil: "load" });
    const s0 = await firstFrame(page);
    summary.first_frame_ms = Math.round(s0.first_frame_ms);
    summary.startup_ms = {
      wasm_loaded: Math.round(s0.start_ms),
      gpu_ready: Math.round(s0.gpu_ready_ms),
      app_built: Math.round(s0.app_ready_ms),
      first_frame: Math.round(s0.first_frame_ms),
    };
    console.log(`start-up (ms from page load): ${JSON.stringify(summary.startup_ms)}`);
    summary.backend = s0.backend;
    console.log(
      `first frame: ${summary.first_frame_ms} ms from page load (wall clock ${Date.now() - t0} ms); ` +
        `backend ${s0.backend}; scene ${s0.scene}, ${s0.nodes.length} nodes, root ${s0.root}`,
    );
    check(s0.scene === "cafe", `the page opens on the cafe demo, not ${s0.scene}`);
    check(s0.nodes.length > 5, "the tree has its nodes");
    check(s0.backend === "webgl2" || s0.backend === "webgpu", `a GPU backend, not ${s0.backend}`);

    // 2. Step by step through the handle.
    const stepped = await page.evaluate(() => {
      const bt = window.btBuilder;
      bt.reset();
      const tick = bt.step(5);
      return { tick, state: bt.state() };
    });
    check(stepped.tick === 5, `five steps reach tick 5, not ${stepped.tick}`);
    check(stepped.state.root === "running", `the root runs after five ticks, not ${stepped.state.root}`);
    const running = stepped.state.nodes.filter((n) => n.state === "running").length;
    check(running >= 2, `nodes run after five ticks (${running})`);

    // 3. The demo through the handle: the cafe tree plays until it succeeds.
    const started = Date.now();
    const done = await page.evaluate(() =>
      window.btBuilder.runDemo({ scene: "cafe", tree: "clear_cups", speed: 32, timeoutMs: 240000 }),
    );
    summary.cafe = { root: done.root, tick: done.tick, sim_time: done.sim_time, wall_ms: Date.now() - started };
    console.log(
      `cafe demo: root ${done.root} at tick ${done.tick} (${done.sim_time.toFixed(1)} s simulated) ` +
        `in ${summary.cafe.wall_ms} ms; ${done.frames} frames drawn`,
    );
    check(done.root === "succeeded", `the cafe tree succeeds, not ${done.root}: ${done.errors.join("; ")}`);
    check(done.errors.length === 0, `no run errors: ${done.errors.join("; ")}`);
    await page.waitForTimeout(500);
    const shot = path.join(args.out, "browser-cafe.png");
    await page.screenshot({ path: shot });
    console.log(`screenshot: ${shot}`);
    check(!(await page.evaluate(() => window.btBuilder.hasPanicked())), "no panic");

    // 4. VLM perception: each visual check renders the head camera through the app's device, reads it
    //    back without blocking and asks the (stand-in) model; its answers decide the nodes.
    const vlm = await page.evaluate(async (base) => {
      const bt = window.btBuilder;
      bt.loadScene("cafe");
      bt.handle.setModel(`${base}/v1`, "stub-vlm", "test-key-not-for-saving");
      bt.handle.setPerception("vlm");
      bt.setSpeed(32);
      bt.play();
      const s = await bt.waitFor((s) => s.finished || s.errors.length > 0, 240000);
      await new Promise((r) => setTimeout(r, 2500)); // the autosave runs every 2 s
      return {
        state: s,
        session: localStorage.getItem("bt-builder.session") || "",
        tabKey: sessionStorage.getItem("bt-builder.api-key"),
      };
    }, server.url);
    const calls = server.calls;
    const visual = vlm.state.chat.filter((e) => e.Visual).map((e) => e.Visual);
    console.log(
      `vlm: root ${vlm.state.root} at tick ${vlm.state.tick}; ${calls.length} visual checks asked: ` +
        calls.map((c) => `"${c.question}" → ${c.answer}`).join(", "),
    );
    check(vlm.state.root === "succeeded", `the tree succeeds on the model's answers: ${vlm.state.errors.join("; ")}`);
    // The stand-in's script: the goal (no), the cup's liquid (no: thrown away), the goal again (yes).
    check(calls.length >= 3, `the model was asked each visual check (${calls.length})`);
    check(visual.length === calls.length, `each answer is in the chat (${visual.length} of ${calls.length})`);
    for (const c of calls) {
      const im = c.image;
      check(im && im.png, `a PNG image with "${c.question}"`);
      check(im.width === 512 && im.height === 384, `a 512x384 camera image, not ${im.width}x${im.height}`);
      check(im.distinct_bytes > 32, `the camera image is not blank (${im.distinct_bytes} distinct bytes)`);
      check(c.authorization === "Bearer test-key-not-for-saving", `the key is sent (${c.authorization})`);
    }
    summary.vlm = { checks: calls.length, image: calls[0].image };
    check(vlm.session.length > 0, "the session is kept in localStorage");
    check(!vlm.session.includes("test-key-not-for-saving"), "the API key is not in the saved session");
    check(vlm.tabKey === "test-key-not-for-saving", "the API key is in the tab's sessionStorage");
    const vlmShot = path.join(args.out, "browser-vlm.png");
    await page.screenshot({ path: vlmShot });
    console.log(`screenshot: ${vlmShot}`);

    // 5. A folder of published files, opened through the handle's openFiles (the code File > Open files…
    //    and dropped files use): two environment candidates are refused and change nothing; the two files
    //    make a scene whose world is derived, the paper-shaped tree verifies on it and runs.
    const published = await page.evaluate(
      ({ env, defs, tree }) => {
        const bt = window.btBuilder;
        bt.loadScene("cafe");
        bt.handle.setPerception("truth");
        const before = bt.state();
        let ambiguous = null;
        try {
          bt.openFiles(
            ["environment_data_x.json", "environment_data_y.json", "node_definitions_x.json5"],
            [env, env, defs],
          );
        } catch (e) {
          ambiguous = e.message;
        }
        const afterAmbiguous = bt.state();
        // One file as bytes, one as a string: both kinds of contents are taken.
        const status = bt.openFiles(
          ["environment_data_x.json", "node_definitions_x.json5"],
          [new TextEncoder().encode(env), defs],
        );
        const opened = bt.state();
        bt.setTreeText(tree);
        const loaded = bt.state();
        const tick = bt.step(20);
        const stepped = bt.state();
        bt.step(2000);
        const ended = bt.state();
        return { before, ambiguous, afterAmbiguous, status, opened, loaded, tick, stepped, ended, panicked: bt.hasPanicked() };
      },
      { env: PUBLISHED_ENV, defs: PUBLISHED_DEFS, tree: PUBLISHED_TREE },
    );
    const p = published;
    console.log(`published files: two environments → ${p.ambiguous}`);
    console.log(
      `published files: ${p.status}; locations ${p.opened.locations.join(", ")}; objects ${p.opened.objects.join(", ")}; ` +
        `world ${p.opened.world_objects.join(", ")}; tree ${p.loaded.nodes.length} nodes, ` +
        `${p.loaded.tree_errors.length} error(s); tick ${p.tick} ${p.stepped.root}; ended ${p.ended.root} at tick ${p.ended.tick}`,
    );
    check(typeof p.ambiguous === "string", "two environment JSON candidates are refused (openFiles throws)");
    check(
      /cannot tell which file holds the/.test(p.ambiguous) &&
        p.ambiguous.includes("environment_data_x.json") &&
        p.ambiguous.includes("environment_data_y.json"),
      `the refusal names both candidates: ${p.ambiguous}`,
    );
    check(
      p.afterAmbiguous.scene === "cafe" &&
        JSON.stringify(p.afterAmbiguous.locations) === JSON.stringify(p.before.locations) &&
        JSON.stringify(p.afterAmbiguous.objects) === JSON.stringify(p.before.objects) &&
        p.afterAmbiguous.nodes.length === p.before.nodes.length,
      "the refused files leave the scene and tree as they were",
    );
    check(/Opened the scene files/.test(p.status), `openFiles reports the opened scene: ${p.status}`);
    check(p.opened.scene !== "cafe", `a new scene, not ${p.opened.scene}`);
    check(
      JSON.stringify([...p.opened.locations].sort()) === JSON.stringify(["recycle_spot", "shelf_spot", "sink_spot"]),
      `the folder's locations: ${p.opened.locations}`,
    );
    check(JSON.stringify(p.opened.objects) === JSON.stringify(["bottle"]), `the folder's objects: ${p.opened.objects}`);
    check(
      JSON.stringify([...p.opened.assets].sort()) === JSON.stringify(["recycle_bin", "shelf", "sink_basin"]),
      `the folder's assets: ${p.opened.assets}`,
    );
    check(p.opened.definitions.includes("GoalCheck") && p.opened.definitions.includes("PourIntoBucket"), "the folder's node definitions");
    check(p.opened.world_objects.some((o) => o.startsWith("bottle")), `a world derived from the folder: ${p.opened.world_objects}`);
    check(p.opened.scene_errors.length === 0, `the scene checks clean: ${p.opened.scene_errors.join("; ")}`);
    check(
      p.loaded.nodes.length >= 13 && JSON.stringify(p.loaded.nodes).includes("PourIntoBucket"),
      `the paper-shaped tree is loaded (${p.loaded.nodes.length} nodes)`,
    );
    check(p.loaded.tree_errors.length === 0, `the tree verifies on the folder: ${p.loaded.tree_errors.join("; ")}`);
    check(p.tick === 20 && p.stepped.root === "running", `20 ticks run (tick ${p.tick}, root ${p.stepped.root})`);
    check(p.stepped.errors.length === 0, `no run errors: ${p.stepped.errors.join("; ")}`);
    check(p.ended.root === "succeeded", `the tree succeeds on the folder's world: ${p.ended.root} ${p.ended.errors.join("; ")}`);
    check(!p.panicked, "no panic after opening the published files");
    summary.published = { status: p.status, ticks: p.ended.tick, root: p.ended.root };

    // 6. "Ask me" perception: the run stops at the first visual check, the head camera is rendered through
    //    the page's device and read back; the person's answer keeps that image as its evidence.
    const asked = await page.evaluate(async () => {
      const bt = window.btBuilder;
      bt.loadScene("cafe");
      bt.handle.setPerception("ask");
      bt.step(4000);
      const waiting = bt.state();
      const shown = await bt.waitFor((s) => s.person_image !== null && s.person_image !== "rendering", 30000);
      bt.handle.answerCheck(true);
      const answered = bt.state();
      let again = null;
      try {
        bt.handle.answerCheck(true);
      } catch (e) {
        again = e.message;
      }
      bt.handle.setPerception("truth");
      return { waiting, shown, answered, again, panicked: bt.hasPanicked() };
    });
    const rec = asked.answered.visual_records[asked.answered.visual_records.length - 1];
    console.log(
      `ask me: waiting ${asked.waiting.waiting} at tick ${asked.waiting.tick}; image ${asked.shown.person_image}; ` +
        `answer kept: ${JSON.stringify(rec)}`,
    );
    check(asked.waiting.perception === "ask" && asked.waiting.waiting, "the run waits for the person's answer");
    check(asked.shown.person_image === "ready", `the head-camera image is rendered: ${asked.shown.person_image}`);
    check(rec && rec.by === "person" && rec.reply === "yes", `the person's answer is in the trace: ${JSON.stringify(rec)}`);
    check(rec.png_width === 512 && rec.png_height === 384, `the answer keeps a 512x384 PNG (${rec.png_width}x${rec.png_height})`);
    check(rec.png_bytes > 2000, `the kept image is not empty (${rec.png_bytes} bytes)`);
    check(!asked.answered.waiting, "the answered run goes on");
    check(/no visual check is waiting/.test(asked.again || ""), `a second answer is refused: ${asked.again}`);
    check(!asked.panicked, "no panic in ask-me perception");
    summary.ask = { png_bytes: rec.png_bytes };

    // 7. The offline chat demo: the built-in recording answers the typed-in instruction with a tree.
    //    On a page of its own: the first launch replays the shipped recording into the chat, and a chat
    //    that already holds that version asks about the hand-edited tree instead; the demo link
    //    (scene=cafe&replay=1) opens without it, as the offline demo does.
    const demo = await openPage(browser, problems, "replay");
    await demo.goto(`${server.url}/?scene=cafe&replay=1&session=0`, { waitUntil: "load" });
    await firstFrame(demo);
    const replay = await demo.evaluate(async () => {
      const bt = window.btBuilder;
      bt.setTreeText("root {\n    wait [100]\n}\n");
      // The chat may already hold outcomes (the first launch replays the shipped recording): wait for a new one.
      const outcomes = (s) => s.chat.filter((e) => e.Accepted || e.Error || e.Rejected).length;
      const seen = outcomes(bt.state());
      bt.handle.useReplay();
      bt.handle.sendChat("");
      return bt.waitFor((s) => outcomes(s) > seen, 60000);
    });
    const outcome = replay.chat.filter((e) => e.Accepted || e.Error || e.Rejected).pop();
    console.log(`offline chat demo: ${JSON.stringify(outcome).slice(0, 160)}; the tree has ${replay.nodes.length} nodes`);
    check(outcome.Accepted, `the recorded reply becomes a tree version: ${JSON.stringify(outcome)}`);
    check(replay.nodes.length > 5, `the replayed tree is loaded (${replay.nodes.length} nodes)`);
    await demo.close();

    // 8. A demo link: another scene, autoplay.
    const link = await openPage(browser, problems, "link");
    await link.goto(`${server.url}/?scene=coffee&tree=make_coffee&autoplay=1&speed=64&session=0`, {
      waitUntil: "load",
    });
    await firstFrame(link);
    const linked = await link.evaluate(() => window.btBuilder.waitFor((s) => s.finished, 240000));
    console.log(`demo link (coffee, autoplay): root ${linked.root} at tick ${linked.tick}`);
    check(linked.scene === "coffee", `the link opens the coffee scene, not ${linked.scene}`);
    check(linked.link_problems.length === 0, `the link applies: ${linked.link_problems.join("; ")}`);
    check(linked.root === "succeeded", `the coffee tree succeeds, not ${linked.root}`);
    const linkShot = path.join(args.out, "browser-link-coffee.png");
    await link.screenshot({ path: linkShot });
    console.log(`screenshot: ${linkShot}`);
    await link.close();

    // 8b. At 1280x800 the graph fits its panel and is legible: every node inside the graph's rectangle with
    // a label at least 12 px tall, read from the app's own layout (the handle's layout()).
    const small = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    small.on("pageerror", (e) => problems.push(`[1280x800] page error: ${e.message}`));
    await small.goto(`${server.url}/?session=0`, { waitUntil: "load" });
    await firstFrame(small);
    await small.waitForTimeout(1500);
    const lay = await small.evaluate(() => window.btBuilder.layout());
    const g = lay.panels.graph;
    check(g && g[2] - g[0] > 100 && g[3] - g[1] > 100, `the graph panel has room at 1280x800: ${JSON.stringify(g)}`);
    check(lay.nodes.length > 5, `the graph shows the tree's nodes at 1280x800 (${lay.nodes.length})`);
    for (const n of lay.nodes) {
      const [x0, y0, x1, y1] = n.rect;
      check(x0 >= g[0] - 1 && y0 >= g[1] - 1 && x1 <= g[2] + 1 && y1 <= g[3] + 1,
        `node ${n.id} ${n.label} ${JSON.stringify(n.rect)} is inside the graph ${JSON.stringify(g)}`);
      check(n.label_px >= 12, `node ${n.id} ${n.label} has a ${n.label_px.toFixed(1)} px label (< 12)`);
    }
    summary.layout_1280x800 = { window: lay.window, graph: g, nodes: lay.nodes.length,
      min_label_px: Math.min(...lay.nodes.map((n) => n.label_px)) };
    console.log(`1280x800: ${lay.nodes.length} nodes inside the graph panel, labels >= ${summary.layout_1280x800.min_label_px.toFixed(1)} px`);
    await small.screenshot({ path: path.join(args.out, "browser-1280x800.png") });
    await small.close();

    // 8c. Scene editing in the 3D viewport with real mouse and keyboard events: pick, drag the gizmo,
    // Ctrl+Z, drop onto the bucket.
    summary.scene3d = await sceneEditingWithTheMouse(browser, server, problems, args);
    await page.close();
  } finally {
    await browser.close();
  }

  // 9. WebGPU where this Chromium has it (SwiftShader's adapter behind a flag): the same app on it.
  if (args.webgpu) {
    // SwiftShader's WebGPU adapter, and Vulkan (SwiftShader) for the canvas: with ANGLE's default GL the
    // GPU process cannot make the WebGPU canvas's shared image and the device is lost after one frame.
    browser = await launch(args.chromium, [
      "--enable-unsafe-webgpu",
      "--use-webgpu-adapter=swiftshader",
      "--enable-features=Vulkan",
      "--use-angle=vulkan",
      "--use-vulkan=swiftshader",
    ]);
    try {
      const page = await openPage(browser, problems, "webgpu");
      await page.goto(`${server.url}/?session=0`, { waitUntil: "load" });
      const s = await firstFrame(page);
      summary.webgpu = { backend: s.backend, first_frame_ms: Math.round(s.first_frame_ms) };
      if (s.backend === "webgpu") {
        const r = await page.evaluate(() => {
          const bt = window.btBuilder;
          bt.step(60);
          return bt.state();
        });
        check(r.root === "running" && r.tick === 60, `60 ticks on WebGPU (root ${r.root}, tick ${r.tick})`);
        await page.waitForTimeout(500);
        const shot = path.join(args.out, "browser-webgpu.png");
        await page.screenshot({ path: shot });
        console.log(`webgpu: first frame ${summary.webgpu.first_frame_ms} ms; 60 ticks stepped; screenshot ${shot}`);
      } else {
        console.log(`webgpu: no WebGPU adapter in this Chromium; the app fell back to ${s.backend}`);
      }
      await page.close();
    } finally {
      await browser.close();
    }
  }
  await server.close();

  fs.writeFileSync(path.join(args.out, "summary.json"), JSON.stringify(summary, null, 2) + "\n");
  const goals = [
    [`wasm raw ${MB(raw)} MB < 12 MB`, raw < GOAL_RAW],
    [`wasm gzip ${MB(gzip)} MB < 4 MB`, gzip < GOAL_GZIP],
    [`first frame ${summary.first_frame_ms} ms < ${GOAL_FIRST_FRAME_MS} ms`, summary.first_frame_ms < GOAL_FIRST_FRAME_MS],
  ];
  for (const [what, ok] of goals) console.log(`goal: ${what}: ${ok ? "met" : "MISSED"}`);
  if (problems.length) {
    console.error(`browser test FAILED: ${problems.length} problem(s) in the page:`);
    for (const p of problems) console.error(`  ${p}`);
    process.exit(1);
  }
  if (raw >= GOAL_RAW || gzip >= GOAL_GZIP) {
    console.error("browser test FAILED: the .wasm is over its size goal");
    process.exit(1);
  }
  console.log("browser test passed");
}

main().catch((e) => {
  console.error(`browser test FAILED: ${e.stack || e}`);
  process.exit(1);
});
