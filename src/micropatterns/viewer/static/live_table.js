// micropatterns viewer: a colour edit drawn without the server. The pattern on screen keeps a
// builder of its colour table (the bake's gpu-table.js, served at /gpu-table.js: the exact blur
// on the manifest's σ ladder, the weights made once per pattern); a design whose edit changes
// only its colour map gets the map's texels from design_texels.js and only the table's GPU
// passes run again. The server still bakes the design (design.js), for `download bake` and the
// command line; its table replaces this one when it comes (≥ 60 dB apart, the test checks).

import { passes } from "/gpu-passes.js";
import { colourTableBuilder } from "/gpu-table.js";
import { tableWeights } from "/gpu-weights.js";
import { designTexels } from "./design_texels.js";
import { gl } from "./gl.js";
import { S } from "./state.js";

let px = null;          // gpu-table.js's passes, once per context
let pending = null;     // { map, done }: drawLiveLater's table, not built yet
let live = null;        // { key, builder, weights, basis, drawnMap }: the builder of the last ladder and map resolution

// JSON with sorted keys: the server's canonical design sorts them, the page's need not.
const canon = (x) => (Array.isArray(x) ? `[${x.map(canon).join(",")}]`
  : x && typeof x === "object" ? `{${Object.keys(x).sort().map((k) => `${JSON.stringify(k)}:${canon(x[k])}`).join(",")}}`
    : JSON.stringify(x));
// A design without its colour map: what must equal the shown pattern's for a live edit.
const rest = (d) => canon({ ...d, colormap: null });
const kind = (cm) => (cm.stops ? "stops" : cm.keys ? `keys@${cm.resolution}` : "other");

/**
 * Whether `design`'s colour map can be drawn on the pattern on screen in the page: the same
 * design but for its map, of the same kind and resolution, and the map not folded.
 * @param {object} design
 * @returns {boolean}
 */
export function canDrawLive(design) {
  const shown = S.pattern && S.pattern.design;
  if (!shown || !S.manifest || S.manifest.colormap.folded) return false;
  if (!design.colormap.stops && !design.colormap.keys) return false;
  return rest(design) === rest(shown) && kind(design.colormap) === kind(shown.colormap);
}

// The builder of the pattern on screen: kept while its ladder and map resolution stay (the
// server's bake of a colour edit has the same ones), so its weights are made once.
function builder() {
  const key = canon([S.manifest.colour_table, S.manifest.colormap.resolution]);
  if (live && live.key === key) return live.builder;
  if (live) { live.builder.dispose(); if (live.basis) live.basis.dispose(); }
  px = px || passes(gl);
  const weights = tableWeights(S.manifest.colour_table, S.manifest.colormap.resolution);
  live = { key, weights, builder: colourTableBuilder(px, S.manifest.colour_table, S.manifest.colormap.resolution, weights),
           basis: null, drawn: false, drawnMap: null };
  return live.builder;
}

/**
 * The colour table of `texels` (a map of the pattern on screen's resolution) built into a
 * second texture, not the one on screen: key_edit.js's tables of each key's weight. Its
 * builder shares the live one's weights; the texture is sampled as the live table is.
 * @param {Float32Array} texels
 * @returns {WebGLTexture}
 */
export function basisTable(texels) {
  builder();
  if (!live.basis) {
    live.basis = colourTableBuilder(px, S.manifest.colour_table, S.manifest.colormap.resolution, live.weights);
    gl.bindTexture(gl.TEXTURE_2D, live.basis.texture);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  }
  return live.basis.build(texels);
}

/**
 * The colour map whose table is on screen: the one last drawn live while its table is shown,
 * else the server's pattern's.
 * @returns {object|null} the design's colormap block
 */
export function mapOnScreen() {
  if (live && live.drawnMap && S.gpu && S.gpu.table === live.builder.texture) return live.drawnMap;
  return S.pattern && S.pattern.design ? S.pattern.design.colormap : null;
}

// The new builder's passes run once on a map of zeros, and one texel of its table is read back,
// after the next frame (the pattern's first is not delayed): the first run of the table's
// programs in a page cost the first colour edit up to 0.6 s (in its table or its frame, where
// the GPU process caught up), not the texture's format (a new float16 or float32 table, drawn
// into or not, costs a frame nothing). Its table is on no screen yet (a server's table is).
function warm(b) {
  requestAnimationFrame(() => setTimeout(() => {
    if (!live || live.builder !== b || live.drawn) return;
    const texels = S.manifest.colormap.resolution.slice(0, S.manifest.colour_table.ndim).reduce((a, n) => a * n, 1);
    px.read(b.build(new Float32Array(texels * 3)), 0, 1, 1);
  }, 0));
}

/**
 * The texture a colour edit of the pattern on screen is built into (the builder's, made while
 * the page is idle: prepareLive), or null before it.
 * @returns {WebGLTexture|null}
 */
export function liveTexture() { return live ? live.builder.texture : null; }

/**
 * Whether `texture` is the live table (upload.js leaves it to its builder when a pattern goes).
 * @param {WebGLTexture} texture
 * @returns {boolean}
 */
export function isLiveTable(texture) { return !!live && live.builder.texture === texture; }

/**
 * Whether the table on screen is that of colour map `cm` (design.js: a dropped brush stroke).
 * @param {object} cm
 * @returns {boolean}
 */
export function tableHolds(cm) { return canon(cm) === canon(mapOnScreen()); }

/**
 * Whether the map drawn on screen differs from `design`'s (the server's bake of an older edit
 * came back): compare before drawing it live again.
 * @param {object} design
 * @returns {boolean}
 */
export function mapDiffers(design) { return canon(design.colormap) !== canon(S.pattern.design.colormap); }

/**
 * Build the colour table of `cm` on the GPU and put it on the pattern on screen (call only
 * where canDrawLive). The caller draws the frame.
 * @param {object} cm - the design's colormap block
 * @returns {{ texels: number, table: number }} milliseconds: the map's texels (JS), the table
 *   (its upload and GPU passes, waited for)
 */
export function drawLive(cm) {
  pending = null;
  // The table on screen already holds `cm` (a brush stroke's, built while it was drawn:
  // design.js paint), its passes waited for then: nothing to build.
  if (live && live.drawn && S.gpu.table === live.builder.texture && canon(cm) === canon(live.drawnMap)) return { texels: 0, table: 0 };
  const t0 = performance.now();
  const texels = Float32Array.from(designTexels(cm, S.manifest.colormap.resolution));
  const t1 = performance.now();
  const table = builder().build(texels);   // the builder's weights are made while the page is idle (prepareLive)
  gl.bindTexture(gl.TEXTURE_2D, table);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  if (S.gpu.table !== table) gl.deleteTexture(S.gpu.table);   // the server's table of this pattern
  S.gpu.table = table;
  live.drawn = true;
  live.drawnMap = JSON.parse(JSON.stringify(cm));
  // Wait for the passes: one texel of the table itself read back. A read of the canvas would
  // not wait for them (llvmpipe runs a pass when something reads its target), so their GPU
  // time fell in the frame's; the caller's timings then split table and frame honestly.
  px.read(table, 0, 1, 1);
  return { texels: t1 - t0, table: performance.now() - t1 };
}

/**
 * The colour table last drawn live read back (RGBA float32, row 0 first; it stays the
 * builder's once the server's bake replaces it on screen), or null before any.
 * @returns {{ width: number, height: number, texels: Float32Array }|null}
 */
export function liveTable() {
  if (!live || !live.drawn) return null;
  const { texture, width, height } = live.builder;
  return { width, height, texels: px.read(texture, 0, width, height) };
}

/** Prepare the builder of the pattern just shown while the page is idle (its weights take a while). */
export function prepareLive() {
  const id = S.pattern && S.pattern.id;
  if (!S.pattern || !S.pattern.design || S.manifest.colormap.folded) return;
  setTimeout(() => {
    if (!S.pattern || S.pattern.id !== id) return;
    const was = live && live.builder, b = builder();
    if (b !== was) warm(b);
  }, 0);
}

/**
 * Build a colour table in a task of its own, after the frame on screen (a key edit drawn from
 * its keys' responses, key_edit.js), or before the next frame (flushLive), whichever comes first.
 * @param {function(): (object|null)} map - the colormap to build then, or null for none
 * @param {function({texels: number, table: number}): void} done - receives drawLive's times
 */
export function drawLiveLater(map, done) {
  pending = { map, done };
  setTimeout(flushLive, 0);
}

/** Build the table drawLiveLater left, if any (call before a frame that samples the table). */
export function flushLive() {
  if (!pending) return;
  const p = pending, cm = p.map();
  pending = null;
  if (cm) p.done(drawLive(cm));
}
