// micropatterns viewer: the edit of one key's colour (a 2D map's key, a 1D map's stop) drawn
// without the colour lookups. The frame is linear in the colour table, the table (the blur) in
// the map and the map in each key's colour (design_texels.js: the keys bilinear, each dab blended
// over; the stops interpolated or held), so changing key k by Δc changes the frame by R_k·Δc,
// where R_k is the frame drawn with the table of key k's weight in the map (the map with key k
// white, every other key and every dab black, the sky black). While the page is idle, once
// colour_pass.js has kept the view's probes, this module draws R_k of every key (three keys a
// target, one a channel: a table built and the lookups drawn for each three) and the frame of
// the map on screen; a key edit is then one pass of two fetches a pixel (colour_pass.frag
// MP_PASS 2), and the edit's table is built after its frame is drawn. The image is the
// lookups' to float rounding (tests/viewer/test_design_live.py measures it).

import { cancelKeepProbes, coloursInto, keptView, warmKeyEdit } from "./colour_pass.js";
import { designTexels, linear } from "./design_texels.js";
import { finishTarget, gl } from "./gl.js";
import { basisTable, mapOnScreen } from "./live_table.js";
import { S } from "./state.js";

// Keys (or stops) a map may have for its responses to be kept: each three cost a table and a
// frame of lookups in the idle time, and a target of the frame's size (a 4×4 grid: six).
const MAX_KEYS = 16;
const ONE_HOT = ["#ff0000", "#00ff00", "#0000ff"];   // linear() of these is exactly 1 and 0

let resp = null;    // { view, moments, basis, targets: [{fbo, tex}] }: R of every key, three a target
let pool = [];      // the targets of the responses, drawn into again by the next ones
let kept = null;    // { view, moments, table, map, fbo, tex }: the frame of the map on screen
let job = 0;        // the idle work in progress (a newer call abandons an older one)

// A map's key colours, in the order of their responses (a grid row by row, or the stops).
const coloursOf = (cm) => (cm.keys ? cm.keys.flat() : cm.stops.map(([, c]) => c));
// What a map's key weights depend on: its grid, resolution and dabs, or its stops' positions,
// not its colours.
const basisKey = (cm) => JSON.stringify(cm.keys
  ? [[cm.keys.length, cm.keys[0].length], cm.resolution, cm.paint.map(([x, y, r]) => [x, y, r])]
  : [cm.stops.map(([p]) => p), !!cm.smooth]);
const sameView = (rec, v) => !!rec && !!v && rec.view === v.key && rec.moments === v.moments;

// Whether the pattern on screen is a design's key or stop map the page draws live, of few enough keys.
function keyMap() {
  const cm = mapOnScreen();
  if (!cm || !(cm.keys || cm.stops) || !S.manifest || S.manifest.colormap.folded) return null;
  if (S.manifest.colour_table.ndim !== (cm.keys ? 2 : 1)) return null;
  return coloursOf(cm).length <= MAX_KEYS ? cm : null;
}

function target(w, h, old) {
  if (old && old.w === w && old.h === h) return old;
  if (old) { gl.deleteFramebuffer(old.fbo); gl.deleteTexture(old.tex); }
  const tex = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, w, h);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  const fbo = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
  return { fbo, tex, w, h };
}

// The map of keys g·3 .. g·3 + 2 white in their channel, every other colour black.
function weightTexels(cm, g) {
  const hot = (k) => (k - 3 * g >= 0 && k - 3 * g < 3 ? ONE_HOT[k - 3 * g] : "#000000");
  const kx = cm.keys ? cm.keys[0].length : 0;
  const weights = cm.keys
    ? { keys: cm.keys.map((row, j) => row.map((_, i) => hot(j * kx + i))), resolution: cm.resolution,
        paint: cm.paint.map(([x, y, r]) => [x, y, r, "#000000"]) }
    : { stops: cm.stops.map(([p], k) => [p, hot(k)]), smooth: cm.smooth };
  return Float32Array.from(designTexels(weights, S.manifest.colormap.resolution));
}

/**
 * Keep what a key edit of the view `c` needs, in steps of the idle time (call once
 * colour_pass.js has kept its probes); each step gives way to the page's events.
 * @param {{uniforms: object, w: number, h: number}} c - the kept draw (keepProbesLater's)
 * @param {function(): void} bind - binds the pattern's textures and vertex array
 */
export function prepareKeyEdits(c, bind) {
  const id = ++job;
  const steps = [];
  const cm = keyMap(), v = keptView();
  if (!cm || !v) return;
  const basis = basisKey(cm), groups = Math.ceil(coloursOf(cm).length / 3);
  if (!(sameView(resp, v) && resp.basis === basis && resp.targets.length === groups)) {
    resp = null;
    const targets = Array.from({ length: groups }, (_, g) => target(c.w, c.h, pool[g]));
    pool.slice(groups).forEach((t) => { gl.deleteFramebuffer(t.fbo); gl.deleteTexture(t.tex); });
    pool = targets;
    targets.forEach((t, g) => steps.push(() => {
      const table = basisTable(weightTexels(cm, g));
      bind();
      coloursInto(t.fbo, c.uniforms, table, [0, 0, 0]);
      finishTarget();
    }));
    steps.push(() => { resp = { view: v.key, moments: v.moments, basis, targets }; });
  }
  steps.push(() => {
    if (framed()) return;
    const t = target(c.w, c.h, kept);
    kept = null;
    bind();
    coloursInto(t.fbo, c.uniforms, S.gpu.table, c.uniforms.mp_sky);
    finishTarget();
    kept = { ...t, view: v.key, moments: v.moments, table: S.gpu.table, map: JSON.stringify(mapOnScreen()) };
    bind();
    warmKeyEdit({ frame: kept.tex, response: resp.targets[0].tex, pick: [1, 0, 0], delta: [0, 0, 0] });
  });
  const run = () => {
    // Abandoned when the view, the pattern or its map changed meanwhile: the next still view starts again.
    if (id !== job || !sameView({ view: v.key, moments: v.moments }, keptView()) || keyMap() !== cm) return;
    steps.shift()();
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    if (steps.length) setTimeout(run, 0);
  };
  setTimeout(run, 0);
}

/**
 * Stop the idle work (the probes' keeping, the responses) while the server bakes a design the
 * page cannot draw itself: each step holds the page's thread on a read-back and the 2 cores
 * the bake needs, and the new pattern's still view starts it again (a 512² noise edit drawn
 * sooner: docs/viewer.md, "A noise edit, from the release to the frame").
 */
export function holdIdleWork() {
  job++;
  cancelKeepProbes();
}

// Whether the frame kept is that of the view kept and the table and map on screen.
function framed() {
  return sameView(kept, keptView()) && kept.table === S.gpu.table && kept.map === JSON.stringify(mapOnScreen());
}

/** Whether a key (or stop) edit of the map on screen now would be drawn from the responses kept. */
export function keyEditsReady() {
  const cm = keyMap();
  return !cm || (sameView(resp, keptView()) && resp.basis === basisKey(cm) && framed());
}

/**
 * A key edit's frame, for colour_pass.js's drawFromProbes: where `cm` is the map on screen with
 * one key's (or stop's) colour changed and its responses are kept for the view kept; else null
 * (the lookups draw it, on the edit's table).
 * @param {object} cm - the design's new colormap block
 * @returns {{frame: WebGLTexture, response: WebGLTexture, pick: number[], delta: number[]}|null}
 */
export function keyEdit(cm) {
  const shown = keyMap();
  if (!shown || !keyEditsReady() || !cm.keys !== !shown.keys || basisKey(cm) !== basisKey(shown)) return null;
  const was = coloursOf(shown);
  const changed = coloursOf(cm).map((c, k) => [k, c, was[k]]).filter(([, c, old]) => c !== old);
  if (changed.length !== 1) return null;
  const [[k, c, old]] = changed;
  const now = linear(c), before = linear(old);
  return { frame: kept.tex, response: resp.targets[Math.floor(k / 3)].tex,
           pick: [0, 1, 2].map((ch) => (ch === k % 3 ? 1 : 0)), delta: now.map((x, ch) => x - before[ch]) };
}
