// micropatterns viewer: a colour edit's frame without the noise's estimate. A colour edit
// changes the colour table only, so each pixel's probe moments stay those of the last frame of
// the same view: colour_pass.frag's first pass keeps them in four RGBA32F targets (while the
// page is idle, once the view has stood still), and a colour edit's frame runs only its second
// pass, the colour-table lookups, on them. The image is the one-pass frame's
// (tests/viewer/test_design_live.py compares them).

import { cachedProgram, finishTarget, gl, setUniforms } from "./gl.js";
import { liveTexture } from "./live_table.js";
import { S } from "./state.js";

// Texture units of the kept slots: after the pattern's moments, covariance and table (0-2).
const SLOT_UNIT = 3;
const SLOTS = 4;
// The view must stand still this long before its probes are kept: a drag's frames pay nothing.
const STILL_MS = 250;

let kept = null;        // { w, h, fbo, tex: [], key, moments }: the slots and what they were drawn for
let warmTarget = null;  // a 1×1 float target for warm() (the slots cannot be drawn into while read)
const warmed = new WeakMap();   // colour pass program -> the tables warm() ran it with
let timer = 0;
let drawn = 0;          // frames drawn from kept probes (the tests read it)

const source = (pass) => S.pattern.shaders.colour_pass && S.pattern.shaders.colour_pass[String(pass)];
const passProgram = (pass) => cachedProgram(S.pattern.shaders.vertex, source(pass), `colour_pass.frag (MP_PASS ${pass})`);

// What the kept moments depend on besides the moments texture: every uniform of the draw (the
// view, the estimator, the pattern's), the canvas size and the program's text.
const keyOf = (uniforms, w, h) => `${w}x${h}\0${source(0)}\0${JSON.stringify(uniforms)}`;

function slots(w, h) {
  if (kept && kept.w === w && kept.h === h) return kept;
  if (kept) { gl.deleteFramebuffer(kept.fbo); kept.tex.forEach((t) => gl.deleteTexture(t)); }
  const fbo = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
  const tex = [];
  for (let i = 0; i < SLOTS; i++) {
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    // Float32: the kept moments are the shader's own values, so the lookups see what the
    // one-pass frame's see.
    gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, w, h);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0 + i, gl.TEXTURE_2D, t, 0);
    tex.push(t);
  }
  gl.drawBuffers(tex.map((_, i) => gl.COLOR_ATTACHMENT0 + i));
  if (gl.checkFramebufferStatus(gl.FRAMEBUFFER) !== gl.FRAMEBUFFER_COMPLETE) {
    throw new Error("four RGBA32F render targets are not supported by this WebGL2");
  }
  kept = { w, h, fbo, tex, key: null, moments: null };
  return kept;
}

function bindWarmTarget() {
  if (!warmTarget) {
    const tex = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, 1, 1);
    const fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
    warmTarget = { tex, fbo };
  }
  gl.bindFramebuffer(gl.FRAMEBUFFER, warmTarget.fbo);
  gl.viewport(0, 0, 1, 1);
}

// The colour pass compiled and run once on one pixel with each table it may read, in the idle
// time: its first draw compiles it, and llvmpipe builds its code again for each format of the
// textures it samples (the server's float16 table, the live one's float32): a colour edit's
// frame paid 6-10 s for that at a load of 15-25, measured.
function warm(uniforms) {
  const prog = passProgram(1);
  if (!warmed.has(prog)) warmed.set(prog, new WeakSet());
  const done = warmed.get(prog);
  const tables = [S.gpu.table, liveTexture()].filter((t) => t && !done.has(t));
  if (!tables.length) return;
  bindWarmTarget();
  for (const t of tables) {
    gl.activeTexture(gl.TEXTURE2);   // the table's unit (mp_table)
    gl.bindTexture(gl.TEXTURE_2D, t);
    // Sampled as drawLive sets the live table (the code is built per sampler state too).
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    colourDraw(uniforms);
    finishTarget();
    done.add(t);
  }
  gl.activeTexture(gl.TEXTURE2);
  gl.bindTexture(gl.TEXTURE_2D, S.gpu.table);
  gl.activeTexture(gl.TEXTURE0);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
}

// colour_pass.frag's first pass into the slots, run now (llvmpipe runs a pass when its target
// is read), in the idle time, not in the colour edit's frame.
function keep(c, bind) {
  const k = slots(c.w, c.h);
  const prog = passProgram(0);
  gl.bindFramebuffer(gl.FRAMEBUFFER, k.fbo);
  gl.viewport(0, 0, c.w, c.h);
  gl.useProgram(prog.p);
  bind();
  setUniforms(prog, c.uniforms);
  gl.disable(gl.BLEND);
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  gl.readBuffer(gl.COLOR_ATTACHMENT0);
  finishTarget();
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  k.key = keyOf(c.uniforms, c.w, c.h);
  k.moments = S.gpu.moments;
}

/**
 * Keep the probes of the view now on screen once it has stood still (call after each frame
 * that a colour edit could follow). `current()` gives the draw's uniforms, width and height
 * then, or null where the view does not qualify any more; `bind()` binds the pattern's
 * textures and vertex array.
 * @param {function(): ({uniforms: object, w: number, h: number}|null)} current
 * @param {function(): void} bind
 * @param {function({uniforms: object, w: number, h: number}): void} then - run once they are kept
 */
export function keepProbesLater(current, bind, then) {
  clearTimeout(timer);
  if (!source(0)) return;
  timer = setTimeout(() => {
    const c = S.gpu && current();
    if (!c) return;
    if (!probesKept(c.uniforms, c.w, c.h)) keep(c, bind);
    if (kept && kept.key) { bind(); warm(c.uniforms); then(c); }
  }, STILL_MS);
}

/** Cancel the probes' keeping that a still view has scheduled (key_edit.js's holdIdleWork). */
export function cancelKeepProbes() { clearTimeout(timer); }

/**
 * Whether the probes kept are those of a draw with `uniforms` at `w` × `h` on the pattern on screen.
 * @param {object} uniforms
 * @param {number} w
 * @param {number} h
 */
export function probesKept(uniforms, w, h) {
  return !!kept && kept.moments === S.gpu.moments && kept.key === keyOf(uniforms, w, h);
}

/**
 * The colours of the kept probes into the bound target (the caller binds the pattern's
 * textures and the target, and checks probesKept); with `edit` (key_edit.js's keyEdit), a key
 * edit's frame from the kept frame and the key's response instead of the lookups.
 * @param {object} uniforms - the draw's uniforms, as keepProbesLater's
 * @param {object|null} [edit]
 */
export function drawFromProbes(uniforms, edit = null) {
  if (edit) keyEditDraw(edit);
  else colourDraw(uniforms);
  drawn++;
}

/**
 * What the kept probes were drawn for (compare before reusing what was drawn from them), or null.
 * @returns {{key: string, moments: object}|null}
 */
export function keptView() { return kept && kept.key ? { key: kept.key, moments: kept.moments } : null; }

/**
 * The colours of the kept probes with `table` as the colour table and `sky` for the sky, into
 * `fbo` (the kept view's size): a key's response or the frame of the map on screen
 * (key_edit.js). The caller binds the pattern's textures and checks probesKept.
 * @param {WebGLFramebuffer} fbo
 * @param {object} uniforms - the draw's uniforms, as keepProbesLater's
 * @param {WebGLTexture} table
 * @param {number[]} sky - linear RGB
 */
export function coloursInto(fbo, uniforms, table, sky) {
  gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
  gl.viewport(0, 0, kept.w, kept.h);
  gl.activeTexture(gl.TEXTURE2);   // the table's unit (mp_table)
  gl.bindTexture(gl.TEXTURE_2D, table);
  colourDraw({ ...uniforms, mp_sky: sky });
  gl.activeTexture(gl.TEXTURE2);
  gl.bindTexture(gl.TEXTURE_2D, S.gpu.table);
  gl.activeTexture(gl.TEXTURE0);
}

/**
 * A key edit's pass (colour_pass.frag MP_PASS 2) compiled and run once on one pixel, in the
 * idle time: its first draw compiles it.
 * @param {{frame: WebGLTexture, response: WebGLTexture, pick: number[], delta: number[]}} edit
 */
export function warmKeyEdit(edit) {
  bindWarmTarget();
  keyEditDraw(edit);
  finishTarget();
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
}

// A key edit's frame into the bound target: the kept frame plus the key's response times Δc.
function keyEditDraw(edit) {
  const prog = passProgram(2);
  gl.useProgram(prog.p);
  [edit.frame, edit.response].forEach((t, i) => {
    gl.activeTexture(gl.TEXTURE0 + SLOT_UNIT + i);
    gl.bindTexture(gl.TEXTURE_2D, t);
  });
  setUniforms(prog, { mp_frame_kept: SLOT_UNIT, mp_key_response: SLOT_UNIT + 1,
                      mp_key_pick: edit.pick, mp_key_delta: edit.delta });
  gl.disable(gl.BLEND);
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  gl.activeTexture(gl.TEXTURE0);
}

function colourDraw(uniforms) {
  const prog = passProgram(1);
  gl.useProgram(prog.p);
  kept.tex.forEach((t, i) => {
    gl.activeTexture(gl.TEXTURE0 + SLOT_UNIT + i);
    gl.bindTexture(gl.TEXTURE_2D, t);
  });
  setUniforms(prog, uniforms);
  setUniforms(prog, Object.fromEntries(kept.tex.map((_, i) => [`mp_probe_slot${i}`, SLOT_UNIT + i])));
  gl.disable(gl.BLEND);
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  gl.activeTexture(gl.TEXTURE0);
}

/** How many frames were drawn from kept probes so far. */
export function framesFromProbes() { return drawn; }
