// micropatterns viewer: one frame of the view. Each side of the screen is a plane.frag mode
// (or, with shading on, a shading.frag mode) drawn into the float target, then presented with
// view_present.frag; the reference and the temporal mode sum their passes as
// micropatterns.gl.renderer.GPURenderer does. The footprint probe reads scene.glsl's footprint.

import { viewUniforms } from "./camera.js";
import { drawFromProbes, framesFromProbes, keepProbesLater, probesKept } from "./colour_pass.js";
import { cachedProgram, ensureAccum, ensureTarget, gl, setUniforms, target } from "./gl.js";
import { keyEditsReady, prepareKeyEdits } from "./key_edit.js";
import { flushLive } from "./live_table.js";
import { $, S } from "./state.js";

/**
 * Whether the pattern on screen has two noises and its covariance pyramid. The toggles apply
 * to two-noise patterns only (a 1D map has no cross term and no slopes).
 */
export function twoNoises() { return !!(S.pattern && S.pattern.channels === 2 && S.gpu && S.gpu.covariance); }
/** Whether the shading toggle is on and applies. */
export function specular() { return S.shading === "specular" && twoNoises(); }
/** Whether the correlated colour filter is on and applies. */
export function correlated() { return S.colourFilter === "correlated" && twoNoises(); }

// A program of the server's variants (kind "correlated" by plane.frag mode, "shading" by
// shading mode), compiled on first use (and kept for the next pattern of the same text).
function variant(kind, key) {
  const src = S.pattern.shaders[kind][key];
  if (!src) throw new Error(`the server sent no ${kind} shader for ${key}`);
  return cachedProgram(S.pattern.shaders.vertex, src,
                       kind === "shading" ? `shading.frag (${key})` : `plane.frag (MP_MODE ${key}, correlated)`);
}

function bindTextures() {
  const g = S.gpu;
  gl.bindVertexArray(g.vao);
  gl.activeTexture(gl.TEXTURE0);
  gl.bindTexture(gl.TEXTURE_2D, g.moments);
  gl.activeTexture(gl.TEXTURE1);
  gl.bindTexture(gl.TEXTURE_2D, g.covariance);
  gl.activeTexture(gl.TEXTURE2);
  gl.bindTexture(gl.TEXTURE_2D, g.table);
}

function refStrata() { return Math.max(1, Math.round(Math.sqrt(S.spp))); }

// The shaded plane (shading.frag): one draw, the reference's n² strata included (as
// micropatterns.gl.shading.ShadingRenderer does); the light is the server's Lighting.
function drawShading(mode, x0, w, h, view) {
  const prog = variant("shading", mode);
  gl.useProgram(prog.p);
  bindTextures();
  setUniforms(prog, S.pattern.uniforms);
  setUniforms(prog, view);
  setUniforms(prog, S.config.lighting);
  setUniforms(prog, { mp_sky: S.config.sky, ...estimatorUniforms(),
                      mp_ref_n: refStrata(), mp_ref_seed: S.config.ref_seed_mix });
  gl.scissor(x0, 0, w, h);
  gl.disable(gl.BLEND);
  gl.drawArrays(gl.TRIANGLES, 0, 3);
}

// One side of the screen: a colour mode (plane.frag) or, with shading on, a shading mode.
function drawSide(left, x0, w, h, view) {
  if (specular()) drawShading(left ? S.shadeL : S.shadeR, x0, w, h, view);
  else drawMode(left ? S.modeL : S.modeR, x0, w, h, view);
}

// The estimator's uniforms by the names /api/config gives (micropatterns.core.settings.SETTINGS).
function estimatorUniforms() {
  const value = { probes: S.probes, max_aniso: S.aniso, split: S.probeSplit };
  return Object.fromEntries(Object.entries(S.config.estimator_uniforms).map(([k, u]) => [u, value[k]]));
}

// Whether the screen is one side of ours with the diagonal filter on a design (whose colour
// edits colour_pass.js redraws from the probes it keeps), and that draw's uniforms.
function probeView(w, h) {
  if (!S.pattern || !S.pattern.design || S.split || specular() || correlated()) return null;
  if (S.modeL !== S.config.modes.filtered) return null;
  const view = viewUniforms(w, h);
  return { uniforms: { ...S.pattern.uniforms, ...view, mp_sky: S.config.sky, ...estimatorUniforms() }, w, h };
}

/**
 * Whether a colour edit now would be drawn from kept probes (`ready`), and how many frames were.
 * @returns {{ready: boolean, drawn: number}}
 */
export function colourPassState() {
  const c = $("view"), v = S.gpu && probeView(c.width, c.height);
  // A key map's edits also need its keys' responses (key_edit.js), kept after the probes.
  return { ready: !!v && probesKept(v.uniforms, v.w, v.h) && keyEditsReady(), drawn: framesFromProbes() };
}

function drawMode(mode, x0, w, h, view) {
  const g = S.gpu;
  const corr = correlated() && String(mode) in S.pattern.shaders.correlated;
  const prog = corr ? variant("correlated", String(mode)) : g.progs[String(mode)];
  gl.useProgram(prog.p);
  bindTextures();
  setUniforms(prog, S.pattern.uniforms);
  setUniforms(prog, view);
  setUniforms(prog, { mp_sky: S.config.sky, ...estimatorUniforms() });
  gl.scissor(x0, 0, w, h);
  if (isTemporal(mode)) { drawTemporal(prog, x0, w, h); return; }
  if (mode !== 3) {
    gl.disable(gl.BLEND);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    return;
  }
  // The reference: n² strata in passes of at most 64, summed by additive blending (as
  // micropatterns.gl.renderer.GPURenderer does).
  const n = refStrata();
  gl.clearColor(0, 0, 0, 0);
  gl.clear(gl.COLOR_BUFFER_BIT);
  gl.enable(gl.BLEND);
  gl.blendFunc(gl.ONE, gl.ONE);
  gl.blendEquation(gl.FUNC_ADD);
  setUniforms(prog, { mp_ref_n: n, mp_ref_seed: S.config.ref_seed_mix });
  for (let first = 0; first < n * n; first += S.config.reference_pass) {
    setUniforms(prog, { mp_ref_first: first, mp_ref_count: Math.min(S.config.reference_pass, n * n - first) });
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }
  gl.disable(gl.BLEND);
}

// The temporal mode (core/temporal.py): frame n of the jitter blended into the running
// average with weight 1 / (n + 1), up to the server's window, then an exponential average of
// that weight, as TAA keeps one; the side is then copied into the frame's target.
function isTemporal(mode) { return mode === S.config.modes.temporal; }
/** Whether the temporal mode is on screen (its average refines over the next frames). */
export function temporalShown() {
  return !specular() && (isTemporal(S.modeL) || (S.split && isTemporal(S.modeR)));
}
function drawTemporal(prog, x0, w, h) {
  const a = ensureAccum(target.w, target.h);
  const n = S.temporalFrame;
  const weight = 1 / (Math.min(n, S.config.temporal_window - 1) + 1);
  gl.bindFramebuffer(gl.FRAMEBUFFER, a.fbo);
  setUniforms(prog, { mp_frame: n >>> 0, mp_frame_weight: weight, mp_ref_seed: S.config.ref_seed_mix });
  gl.enable(gl.BLEND);
  gl.blendFunc(gl.ONE, gl.CONSTANT_ALPHA);
  gl.blendColor(0, 0, 0, 1 - weight);
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  gl.disable(gl.BLEND);
  gl.bindFramebuffer(gl.READ_FRAMEBUFFER, a.fbo);
  gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, target.fbo);
  gl.blitFramebuffer(x0, 0, x0 + w, h, x0, 0, x0 + w, h, gl.COLOR_BUFFER_BIT, gl.NEAREST);
  gl.bindFramebuffer(gl.FRAMEBUFFER, target.fbo);
}

/** The divider's canvas column at a width of `w` pixels. @param {number} w */
export function splitPixel(w) { return Math.round(S.splitX * w); }

function draw(colourOnly) {
  const canvas = $("view");
  const w = canvas.width, h = canvas.height;
  const t = ensureTarget(w, h);
  const view = viewUniforms(w, h);
  const kept = colourOnly ? probeView(w, h) : null;
  gl.bindVertexArray(S.gpu.vao);
  gl.bindFramebuffer(gl.FRAMEBUFFER, t.fbo);
  gl.viewport(0, 0, w, h);
  gl.enable(gl.SCISSOR_TEST);
  const sx = splitPixel(w);
  if (kept && probesKept(kept.uniforms, w, h)) {
    bindTextures();
    gl.scissor(0, 0, w, h);
    drawFromProbes(kept.uniforms, colourOnly === true ? null : colourOnly);
  } else if (S.split) {
    if (sx > 0) drawSide(true, 0, sx, h, view);
    if (sx < w) drawSide(false, sx, w - sx, h, view);
  } else {
    drawSide(true, 0, w, h, view);
  }
  if (temporalShown()) S.temporalFrame += 1;
  gl.disable(gl.SCISSOR_TEST);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  gl.viewport(0, 0, w, h);
  const pr = S.gpu.present;
  gl.useProgram(pr.p);
  gl.activeTexture(gl.TEXTURE0);
  gl.bindTexture(gl.TEXTURE_2D, t.tex);
  setUniforms(pr, { mp_present_frame: 0, mp_present_split: S.split ? sx : -1, mp_present_line: [1, 1, 1] });
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  $("label-left").textContent = sideLabel(true);
  $("label-right").textContent = S.split ? sideLabel(false) : "";
}

function sideLabel(left) {
  if (specular()) return `specular: ${left ? S.shadeL : S.shadeR}`;
  const names = Object.fromEntries(Object.entries(S.config.modes).map(([k, v]) => [v, k]));
  const name = names[left ? S.modeL : S.modeR];
  if (name === "temporal") return `temporal (${S.temporalFrame} frames)`;
  if (name !== "filtered") return name;
  return correlated() ? "ours (correlated)" : "ours";
}

const syncPixel = new Uint8Array(4);
/**
 * Draw one frame; `readAll`, if given, receives the whole canvas.
 * One frame, timed to completion: llvmpipe (and any GPU) runs the draw only when a result
 * is needed, so the timed frame ends with a read back of the canvas.
 * `colourOnly`: only the colour table changed since the last frame of this view (a colour
 * edit), so the probes colour_pass.js kept of it, if it kept them, are drawn again; a key
 * edit (key_edit.js's keyEdit, where the probes are kept) is drawn from the keys' responses.
 * @param {Uint8Array|null} readAll
 * @param {boolean|object} [colourOnly]
 * @returns {number} the frame's milliseconds (also kept in S.frameMs)
 */
export function frame(readAll, colourOnly = false) {
  const canvas = $("view");
  if (!(colourOnly && typeof colourOnly === "object")) flushLive();   // a key edit's table, if still to build
  const t0 = performance.now();
  draw(colourOnly);
  if (readAll) {
    const buf = readAll;
    gl.readPixels(0, 0, canvas.width, canvas.height, gl.RGBA, gl.UNSIGNED_BYTE, buf);
  } else {
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, syncPixel);
  }
  const ms = performance.now() - t0;
  keepProbesLater(() => probeView(canvas.width, canvas.height), bindTextures, (c) => prepareKeyEdits(c, bindTextures));
  S.frameMs.push(ms);
  if (S.frameMs.length > 30) S.frameMs.shift();
  return ms;
}

/** The FPS readout, from the last five frames. */
export function showTiming() {
  const a = S.frameMs.slice(-5);
  if (!a.length) return;
  const ms = a.reduce((x, y) => x + y, 0) / a.length;
  $("fps").textContent = `${(1000 / ms).toFixed(1)} FPS · ${ms.toFixed(1)} ms/frame`;
}

/**
 * The footprint under the cursor, in texels, in the readout and S.lastFootprint.
 * The footprint under the cursor, from scene.glsl itself (view_footprint.frag) on one
 * pixel of the float target (after the frame was presented, so it can be overwritten).
 */
export function probeFootprint() {
  if (!S.cursor || !S.gpu) { $("footprint").textContent = "footprint: move the cursor over the plane"; return; }
  const canvas = $("view");
  const w = canvas.width, h = canvas.height;
  const [px, py] = S.cursor;
  const wy = h - 1 - py;
  const fp = S.gpu.footprint;
  gl.bindFramebuffer(gl.FRAMEBUFFER, target.fbo);
  gl.viewport(0, 0, w, h);
  gl.enable(gl.SCISSOR_TEST);
  gl.scissor(px, wy, 1, 1);
  gl.useProgram(fp.p);
  setUniforms(fp, viewUniforms(w, h));
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  gl.disable(gl.SCISSOR_TEST);
  const out = new Float32Array(4);
  gl.readPixels(px, wy, 1, 1, gl.RGBA, gl.FLOAT, out);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  const side = S.pattern.side;
  if (out[2] < 0) {
    $("footprint").textContent = `footprint at (${px}, ${py}): sky`;
    S.lastFootprint = null;
    return;
  }
  const a = out[2] * side, b = out[3] * side;
  S.lastFootprint = { pixel: [px, py], uv: [out[0], out[1]], texels: [a, b], long: Math.max(a, b) };
  $("footprint").textContent =
    `footprint ${fmt(Math.max(a, b))} texels (edges ${fmt(a)} × ${fmt(b)}) at uv (${out[0].toFixed(2)}, ${out[1].toFixed(2)})`;
}

function fmt(x) { return x >= 100 ? x.toFixed(0) : x >= 10 ? x.toFixed(1) : x.toFixed(2); }
