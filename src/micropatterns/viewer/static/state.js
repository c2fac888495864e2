// micropatterns viewer: the page's state, its messages and its requests. One object, S, holds
// the view on screen and its settings; every module of the page reads and writes it (the page
// shows one view). The other modules: gl.js (programs, uniforms, targets), upload.js (a bake's
// textures), camera.js, interaction.js, renderer.js (colour_pass.js: a colour edit's frame), loop.js, resolution.js, ui.js, files.js,
// design.js, design_bake.js (a design baked by the server), design_map.js, gallery.js; viewer.js
// starts them.

/**
 * The element of the page with id `id`.
 * @param {string} id
 * @returns {HTMLElement}
 */
export const $ = (id) => document.getElementById(id);

/** The page's query: `?size=WxH` (a fixed canvas: tests, the bench) and `?res=` (resolution.js). */
export const params = new URLSearchParams(location.search);

/** The view on screen and its settings; the defaults are replaced by /api/config's. */
export const S = {
  config: null,
  pattern: null,        // the page_pattern JSON of the pattern on screen
  manifest: null,       // its bake's manifest
  gpu: null,            // its programs and textures (upload.js)
  cam: { tx: 0, ty: 0, dist: 1, pitch: 0.8, yaw: 0, fov: 1.0472 },
  scale: 1, modeL: 2, modeR: 0, split: false, splitX: 0.5,
  colourFilter: "diagonal",             // ours: "diagonal" or "correlated" (2D maps only)
  shading: "colour",                    // "colour" or "specular" (two noises as slopes)
  shadeL: "lean", shadeR: "mean",       // shading modes (micropatterns.shading.lean.MODES)
  probes: 1, aniso: 4, probeSplit: 2, spp: 64,   // replaced by /api/config defaults
  cursor: null,         // canvas pixel under the mouse, or null
  frameMs: [],          // the last frames' times (renderer.frame), emptied by each new setting
  temporalFrame: 0,     // temporal mode: frames accumulated since the view last changed
  dirty: true,          // a frame is requested (loop.js)
  files: {},            // upload field -> File (files.js)
  ready: false,
  renderer: "",         // the WebGL renderer's name
  lastFootprint: null,  // the footprint under the cursor (renderer.probeFootprint)
};

/**
 * Append an option to a select.
 * @param {HTMLSelectElement} sel
 * @param {string|number} value
 * @param {string} text
 */
export function option(sel, value, text) {
  const o = document.createElement("option");
  o.value = value;
  o.textContent = text;
  sel.append(o);
}

/**
 * A new element with properties and children.
 * @param {string} tag
 * @param {object} [props]
 * @param {...(Node|string)} kids
 * @returns {HTMLElement}
 */
export function el(tag, props = {}, ...kids) {
  const e = document.createElement(tag);
  Object.assign(e, props);
  e.append(...kids);
  return e;
}

// ------------------------------------------------------------------ messages
/** The panel's status line. @param {string} text */
export function message(text) { $("message").textContent = text || ""; }
/**
 * The overlay on the canvas: `busy(text)` while a bake runs (busy("") hides it), and every
 * error, which stays until the next action clears it or the user clicks it away.
 * @param {string} text
 * @param {string} [kind]
 */
export function overlay(text, kind) {
  const o = $("overlay");
  // Just below the canvas's top edge (the stage centres a fixed-size canvas; the labels
  // take the first rows), so it is on the picture wherever the picture is.
  o.style.top = `${Math.max(0, $("view").offsetTop) + 30}px`;
  o.textContent = text || "";
  o.className = text ? kind : "";
  o.hidden = !text;
}
/** The bake state on the canvas; `busy("")` hides it. @param {string} text */
export function busy(text) { overlay(text, "busy"); }
/** An error: in the panel and on the canvas until the next action; `error("")` clears it. @param {string} text */
export function error(text) {
  $("error").textContent = text || "";
  if (text) overlay(text, "failed");
  else if ($("overlay").className === "failed") overlay("");
}

// ------------------------------------------------------------------ requests
/**
 * GET or `init` a JSON resource of the server; a refusal throws its one-line message.
 * @param {string} url
 * @param {RequestInit} [init]
 * @returns {Promise<any>}
 */
export async function fetchJSON(url, init) { return (await fetchAnswer(url, init)).body; }

/**
 * fetchJSON's body with the answer's headers (a bake's Server-Timing: its parts).
 * @param {string} url
 * @param {RequestInit} [init]
 * @returns {Promise<{body: any, headers: Headers}>}
 */
export async function fetchAnswer(url, init) {
  const r = await fetch(url, init);
  if (r.ok && r.headers.get("Content-Type") === BUNDLE) return { body: bundled(await bytesOf(r)), headers: r.headers };
  let body = null;
  try { body = await r.json(); } catch (e) { body = null; }
  if (!r.ok) throw new Error((body && body.error) || `${url}: HTTP ${r.status}`);
  return { body, headers: r.headers };
}

// A design's answer with its texels (micropatterns.viewer.bundle.MEDIA_TYPE): a 4-byte
// little-endian length, the pattern's JSON, its texel files; the JSON's bundle block gets the
// answer's bytes and where the files start (upload.js reads them).
const BUNDLE = "application/x-micropatterns-pattern";

// An answer's bytes through a Blob: in headless Chromium on llvmpipe 3.5 MB of texels came in
// 58 ms against 81 ms for Response.arrayBuffer (medians of ten, alternating, one page)
// (docs/viewer.md, "The answer read, the writer after the frame").
async function bytesOf(r) { return (await r.blob()).arrayBuffer(); }

function bundled(buf) {
  const n = new DataView(buf).getUint32(0, true);
  const info = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
  Object.assign(info.bundle, { data: buf, at: 4 + n });
  return info;
}

/**
 * The bytes of `url`.
 * @param {string} url
 * @returns {Promise<ArrayBuffer>}
 */
export async function fetchBin(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return bytesOf(r);
}
