// micropatterns viewer: the design panel. A design is the JSON document of
// micropatterns.design.spec (noise parameters, colour keys, seed); every edit sends the whole
// design to POST /api/design, where Python validates and bakes it, and the new bake replaces
// the pattern on the plane. An edit of the colour map alone (a stop, a key, the brush) is drawn
// first in the page (live_table.js: the map's texels and its colour table on the GPU) and the
// server's bake follows quietly; a brush stroke's table is kept up to date dab by dab while the
// pointer is down (stroke_ahead.js), so that its release has only its last dabs left. A bad
// design gets the server's one-line message and the previous pattern stays. Its colour map
// controls are design_map.js; window.mpDesign.state is the tests' view of it.

import { drawPaint, fillPaletteColours, importPalette, renderKeys, renderStops, setupMap } from "./design_map.js";
import { noiseFields } from "./design_noise.js";
import { rebake } from "./design_bake.js";
import { keyEdit } from "./key_edit.js";
import { canDrawLive, drawLive, drawLiveLater, liveTable, mapOnScreen, prepareLive } from "./live_table.js";
import { afterFrame } from "./loop.js";
import { colourPassState, frame } from "./renderer.js";
import { strokeAhead, strokeBuilds, strokeCommitted } from "./stroke_ahead.js";
import { $, S, el, message } from "./state.js";

const clone = (x) => JSON.parse(JSON.stringify(x));
const D = {
  design: null,          // the design in the controls (the last edit)
  history: [], at: -1,   // undo/redo: JSON texts of the designs, `at` is the current one
  baking: false, queued: false, queuedLoud: false,
  lastBakeMs: null, lastServerMs: null, stagesSeen: [], bakes: 0, failures: 0,
  editAt: 0, lastLiveMs: null, liveStages: null, lives: 0, liveBakes: 0,   // the last edit's time; the last live draw's cost from it
  lastLiveFromKeys: false,   // whether it was a key edit drawn from the keys' responses (its table after its frame)
  lastDabAt: null, lastDabMs: null,   // a stroke's last dab (its event's time); from it to the stroke drawn
  liveMap: null,         // the colour map whose table the last live frame sampled (the tests check it)
  bakeStages: null,      // the last bake's parts, from the release to its first frame (ms)
  pattern: null,         // page_pattern JSON of the pattern on screen
  stop: 0,               // the selected gradient stop
};
const HISTORY = 200;

const STONE_KEYS = [["#3b3b3d", "#8f8e8c"], ["#5a2c14", "#c98c5a"]];
const STONE_STOPS = [[0, "#2e2e30"], [0.55, "#8f8e8c"], [0.8, "#b7410e"], [1, "#e3c9a8"]];

// The validator's defaults (/api/config's design_limits: micropatterns.design.spec.schema).
const defaults = (kind) => Object.fromEntries(Object.entries(S.config.design_limits[kind]).map(([k, p]) => [k, p.default]));
const noiseDefaults = (scale) => ({ spectrum: S.config.design_limits.spectra[0], ...defaults("spectral"), scale });

// A stone with grey and rust flecks, longer along one direction: where "new design" starts.
function starter() {
  const lim = S.config.design_limits;
  return {
    format: lim.format, version: lim.version, size: 512, seed: 0,
    noise: { generator: "spectral", correlation: 0,
             noise1: { ...noiseDefaults(24), anisotropy: 4, orientation: 30 }, noise2: noiseDefaults(10) },
    colormap: { keys: clone(STONE_KEYS), resolution: 128, paint: [] },
  };
}

function channels(d) { return d.noise.generator === "gabor" ? 2 : (d.noise.noise2 ? 2 : 1); }

// ------------------------------------------------------------------ history and baking
// `at`: when the edit was made (a brush stroke's release: its event's time, which is earlier
// than now where the page's thread was busy when it came).
function commit(edit, at = performance.now()) {
  D.editAt = at;
  strokeCommitted();
  const d = clone(D.design);
  edit(d);
  D.history = D.history.slice(0, D.at + 1);
  D.history.push(JSON.stringify(d));
  if (D.history.length > HISTORY) D.history.shift();
  D.at = D.history.length - 1;
  D.design = d;
  render();
  rebake(D, drawn());
  D.lastDabAt = null;
}

function step(by) {
  const at = D.at + by;
  if (at < 0 || at >= D.history.length) return;
  D.editAt = performance.now();
  D.at = at;
  D.design = JSON.parse(D.history[at]);
  render();
  rebake(D, drawn());
}

// A colour edit drawn now, in the page (live_table.js); false where the server must draw it.
function drawn() {
  if (!canDrawLive(D.design)) return false;
  const t0 = performance.now();
  let ms = 0, stages = null, at = 0;
  const edit = colourPassState().ready ? keyEdit(D.design.colormap) : null;
  try {
    if (edit) {
      // A key edit: its frame from the keys' responses, then its table for the next frames, in
      // a task of its own, so that the page shows the frame first.
      ms = frame(null, edit);     // drawn and read back: llvmpipe has done the work
      at = performance.now();
      D.liveMap = clone(D.design.colormap);   // the kept frame plus this edit's response
      stages = { texels: null, table: null };
      drawLiveLater(() => (canDrawLive(D.design) ? D.design.colormap : null), (done) => {
        if (D.lastLiveFromKeys) D.liveStages = { ...D.liveStages, ...done };
      });
    } else {
      stages = drawLive(D.design.colormap);
      ms = frame(null, true);
      at = performance.now();
      D.liveMap = clone(mapOnScreen());
    }
  } catch (e) {
    console.warn(`the colour edit waits for the server: ${e.message || e}`);
    return false;
  }
  D.lastLiveMs = at - D.editAt;
  D.lastDabMs = D.lastDabAt === null ? null : at - D.lastDabAt;
  D.liveStages = { panel: t0 - D.editAt, ...stages, frame: ms };
  D.lastLiveFromKeys = !!edit;
  D.lives++;
  D.liveBakes = D.bakes;   // the server's bakes shown by then: the live draw came before its own
  return true;
}

// ------------------------------------------------------------------ controls
function render() {
  const d = D.design;
  $("d-body").hidden = !d;
  $("d-undo").disabled = D.at <= 0;
  $("d-redo").disabled = D.at >= D.history.length - 1;
  if (!d) return;
  $("d-size").value = String(d.size);
  $("d-seed").value = String(d.seed);
  $("d-generator").value = d.noise.generator;
  $("d-count").value = String(channels(d));
  $("d-count").disabled = d.noise.generator === "gabor";
  noiseFields(d, commit);
  const cm = d.colormap;
  $("d-stops").hidden = !cm.stops;
  $("d-keys").hidden = !cm.keys;
  $("d-phasor").hidden = !cm.phasor;
  $("d-map-row").hidden = channels(d) !== 2;
  $("d-map-kind").value = cm.phasor ? "phasor" : "keys";
  if (cm.stops) renderStops(cm);
  if (cm.keys) renderKeys(cm);
  if (cm.phasor) $("d-profile").value = cm.phasor;
  fillPaletteColours();
}

// ------------------------------------------------------------------ structure of a design
function setGenerator(d, gen) {
  if (gen === d.noise.generator) return;
  if (gen === "gabor") {
    d.noise = { generator: "gabor", gabor: defaults("gabor") };
    if (!d.colormap.keys && !d.colormap.phasor) d.colormap = { phasor: "sine" };
  } else {
    d.noise = { generator: "spectral", correlation: 0, noise1: noiseDefaults(24), noise2: noiseDefaults(10) };
  }
}

function setCount(d, n) {
  if (n === 1) {
    delete d.noise.noise2;
    d.noise.correlation = 0;
    d.colormap = { stops: clone(STONE_STOPS), smooth: true };
  } else {
    d.noise.noise2 = d.noise.noise2 || noiseDefaults(10);
    d.colormap = { keys: clone(STONE_KEYS), resolution: 128, paint: [] };
  }
}

function start(design) {
  D.design = clone(design);
  D.history = [JSON.stringify(D.design)];
  D.at = 0;
  $("show-inputs").checked = true;
  $("show-inputs").dispatchEvent(new Event("input"));
  render();
}

function download(name, text) {
  const url = URL.createObjectURL(new Blob([text], { type: "application/json" }));
  const a = el("a", { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

// The design of the pattern on screen (what 'download bake' holds), else the controls'.
function shownDesign() { return (D.pattern && D.pattern.design) || D.design; }

function setupPanel() {
  const lim = S.config.design_limits;
  for (const s of lim.sizes) $("d-size").append(el("option", { value: s, textContent: `${s}²` }));
  for (const p of lim.profiles) $("d-profile").append(el("option", { value: p, textContent: p }));
  $("d-new").addEventListener("click", () => { start(starter()); rebake(D); });
  $("d-undo").addEventListener("click", () => step(-1));
  $("d-redo").addEventListener("click", () => step(1));
  $("d-size").addEventListener("change", () => commit((d) => {
    d.size = Number($("d-size").value);
    for (const n of [d.noise.noise1, d.noise.noise2, d.noise.gabor]) if (n) n.scale = Math.min(n.scale, d.size / 2);
  }));
  // The seed as typed: a bad one (negative, not whole) is the server's message to show.
  $("d-seed").addEventListener("change", () => commit((d) => { d.seed = Number($("d-seed").value); }));
  $("d-generator").addEventListener("change", () => commit((d) => setGenerator(d, $("d-generator").value)));
  $("d-count").addEventListener("change", () => commit((d) => setCount(d, Number($("d-count").value))));
  $("d-map-kind").addEventListener("change", () => commit((d) => {
    d.colormap = $("d-map-kind").value === "phasor" ? { phasor: "sine" } : { keys: clone(STONE_KEYS), resolution: 128, paint: [] };
  }));
  $("d-profile").addEventListener("change", () => commit((d) => { d.colormap = { phasor: $("d-profile").value }; }));
  $("d-palette-file").addEventListener("change", () => {
    const f = $("d-palette-file").files[0];
    $("d-palette-file").value = "";
    if (f) importPalette(f);
  });
  $("d-download-design").addEventListener("click", () => download("design.json", JSON.stringify(shownDesign(), null, 1) + "\n"));
  $("d-copy").addEventListener("click", async () => {
    const cmd = $("d-command").textContent;
    try {
      await navigator.clipboard.writeText(cmd);
      message("copied the command line");
    } catch (e) {
      getSelection().selectAllChildren($("d-command"));
      message("the clipboard is not available: the command is selected, copy it with Ctrl-C");
    }
  });
  document.addEventListener("keydown", (e) => {
    if (!(e.ctrlKey || e.metaKey) || e.key.toLowerCase() !== "z" || !D.design || e.target.tagName === "INPUT") return;
    e.preventDefault();
    step(e.shiftKey ? 1 : -1);
  });
}

/** Fill the panel from the config and listen to it (once, after /api/config). */
export function init() {
  setupPanel();
  setupMap(D, commit, (dabs) => strokeAhead(() => D.design, dabs));
  render();
}

/**
 * What the panel shows of a pattern just loaded: its design (`view --design FILE` starts the
 * panel with it), its bake zip and command line.
 * @param {object} info - the page_pattern JSON
 */
export function patternShown(info) {
  D.pattern = info;
  if (info.design && !D.design) start(info.design);     // `view --design FILE`
  const link = $("d-download-bake");
  if (info.download) link.href = info.download; else link.removeAttribute("href");
  $("d-command").textContent = info.command || "";
  $("d-copy").disabled = !info.command;
  $("d-download-design").disabled = !shownDesign();
  // The map's picture after the frame: its request starts the server's writer of the entry.
  if (D.design && D.design.colormap.keys) afterFrame(() => drawPaint());
  prepareLive();
}

// The tests' view of the panel.
window.mpDesign = {
  get state() {
    return { design: D.design && clone(D.design), shown: shownDesign() && clone(shownDesign()), baking: D.baking,
             queued: D.queued, lastBakeMs: D.lastBakeMs, lastServerMs: D.lastServerMs, stagesSeen: D.stagesSeen.slice(), bakes: D.bakes,
             failures: D.failures, history: D.history.length, at: D.at, lastLiveMs: D.lastLiveMs, liveStages: D.liveStages, lastLiveFromKeys: D.lastLiveFromKeys, lastDabMs: D.lastDabMs,
             ahead: strokeBuilds(), liveMap: D.liveMap, lives: D.lives, liveBakes: D.liveBakes,
             bakeStages: D.bakeStages };
  },
  // The colour table drawn live, read back as base64 of RGBA float32 (null: the server's is drawn).
  liveTable() {
    const t = liveTable();
    if (!t) return null;
    const u = new Uint8Array(t.texels.buffer);
    let s = "";
    for (let i = 0; i < u.length; i += 0x8000) s += String.fromCharCode(...u.subarray(i, i + 0x8000));
    return { width: t.width, height: t.height, rgba: btoa(s) };
  },
};
