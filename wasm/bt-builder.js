// BT Builder in the browser: the JavaScript handle for embedding and tests.
//
//   import { start } from "./bt-builder.js";
//   const bt = await start(document.getElementById("the_canvas_id"));   // the page's query string applies
//   await bt.runDemo({ scene: "cafe", tree: "clear_cups" });           // -> the run's state
//
// Every method of the wrapped `WebHandle` (exported by the web entry, wasm/main.rs) is here with the same
// name; methods that change the app throw an Error when it is not running.

import init, { WebHandle } from "./bt-builder-web.js";

let initialised = null;

/** Loads the WebAssembly module once; later calls reuse it. */
export function load() {
  if (!initialised) initialised = init();
  return initialised;
}

/**
 * Starts the app on `canvas` and resolves to the handle once the app exists (the first frame follows on
 * the next animation frame). `query` is a demo link's query string, the page's own by default.
 */
export async function start(canvas, query = window.location.search) {
  await load();
  const handle = new WebHandle();
  await handle.start(canvas, query);
  return wrap(handle, canvas);
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

/** Moves the canvas-relative points of a `sceneScreen()` answer to the page's (client) CSS pixels. */
function toPage(s, canvas) {
  const r = canvas.getBoundingClientRect();
  const at = (p) => (p ? [p[0] + r.left, p[1] + r.top] : p);
  const box = (b) => (b ? [b[0] + r.left, b[1] + r.top, b[2] + r.left, b[3] + r.top] : b);
  s.viewport = box(s.viewport);
  s.inset = box(s.inset);
  for (const i of s.items) for (const k of ["base", "center", "top"]) i[k] = at(i[k]);
  if (s.gizmo) for (const k of ["plane", "x", "y", "z", "yaw"]) s.gizmo[k] = at(s.gizmo[k]);
  return s;
}

function wrap(h, canvas) {
  const bt = {
    /** The raw wasm-bindgen handle. */
    handle: h,
    /** The built-in scenes and their trees: `{cafe: ["clear_cups"], ...}`. */
    scenes: () => WebHandle.scenes(),
    /** Opens a built-in scene (`cafe`, `coffee`, `wipe`, `cookies`) with its first tree. */
    loadScene: (name) => h.loadScene(name),
    /** Loads one of the scene's trees by name. */
    loadTree: (name) => h.loadTree(name),
    /** Replaces the tree by MDSL, Mistreevous JSON or BehaviorTree.CPP XML text (throws if it does not parse). */
    setTreeText: (text) => h.setTreeText(text),
    /** Opens files (names and contents: strings or Uint8Arrays) as File > Open files… does; returns the status, throws the reason. */
    openFiles: (names, contents) => h.openFiles(names, contents),
    /** Applies a demo link's query string; returns what it could not do. */
    applyLink: (query) => h.applyLink(query),
    /** Runs `ticks` ticks now (pausing playback); returns the last tick. */
    step: (ticks = 1) => h.step(ticks),
    /** Starts playback (over again when the run has ended). */
    play: () => h.play(),
    /** Pauses playback. */
    pause: () => h.pause(),
    /** Starts the run over. */
    reset: () => h.reset(),
    /** Simulated seconds per second, 0.25 to 64. */
    setSpeed: (speed) => h.setSpeed(speed),
    /** The run's state: root, tick, nodes with their states, status, backend, first_frame_ms, ... */
    state: () => h.state(),
    /** Where the last frame drew each panel and graph node (physical pixels): `{window, panels, nodes}`. */
    layout: () => h.layout(),
    /**
     * Where the last frame drew the 3D viewport's scene, in the page's CSS pixels (for mouse events):
     * `{zoom, viewport, inset, selection, hovered, dragging, scene_revision, can_undo, items: [{kind, name,
     * world, base, center, top}], gizmo: {origin, length, plane, x, y, z, yaw} | null}`. Read-only.
     */
    sceneScreen: () => toPage(h.sceneScreen(), canvas),
    /** The page (CSS pixel) point of world point (x, y, z) in metres in the viewport's last frame, or null. */
    sceneScreenOf: (x, y, z) => {
      const p = h.sceneScreenOf(x, y, z);
      if (!p) return null;
      const r = canvas.getBoundingClientRect();
      return [p[0] + r.left, p[1] + r.top];
    },
    /** The world point [x, y, z] (metres) at height z under the page (CSS pixel) point (x, y), or null. */
    sceneWorldAt: (x, y, z) => {
      const r = canvas.getBoundingClientRect();
      return h.sceneWorldAt(x - r.left, y - r.top, z) ?? null;
    },
    /** The open scene's environment JSON text (as the Scene tab shows it). Read-only. */
    sceneJson: () => h.sceneJson(),
    /** Milliseconds from the start of page load to the first painted frame, or null. */
    firstFrameMs: () => h.firstFrameMs() ?? null,
    /** Whether the app panicked (it stops then), and the message. */
    hasPanicked: () => h.hasPanicked(),
    panicMessage: () => h.panicMessage() ?? null,
    /** Stops the app. */
    destroy: () => h.destroy(),

    /** Resolves to the state once `predicate(state)` holds; rejects after `timeoutMs` or on a panic. */
    async waitFor(predicate, timeoutMs = 60000, pollMs = 100) {
      const until = performance.now() + timeoutMs;
      for (;;) {
        if (h.hasPanicked()) throw new Error(`the app panicked: ${h.panicMessage()}`);
        const s = h.state();
        if (predicate(s)) return s;
        if (performance.now() > until) {
          throw new Error(`timed out after ${timeoutMs} ms; root ${s.root}, tick ${s.tick}, status: ${s.status}`);
        }
        await sleep(pollMs);
      }
    },

    /** Opens a scene and tree, plays the run at `speed` and resolves to the state once it has ended. */
    async runDemo({ scene = "cafe", tree = null, speed = 16, timeoutMs = 120000 } = {}) {
      h.loadScene(scene);
      if (tree) h.loadTree(tree);
      h.setSpeed(speed);
      h.play();
      return bt.waitFor((s) => s.finished, timeoutMs);
    },
  };
  return bt;
}
