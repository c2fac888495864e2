// micropatterns viewer: the resolution the canvas is drawn at. Software GL (llvmpipe) draws a
// 1000² canvas at 0.1-1.5 FPS, its first frame in 8-31 s: "auto" (the default without
// `?size`) draws at the largest of SCALES that keeps MIN_FPS, chosen from the frames it times,
// starting at 1/4, and says so under the FPS readout; the browser scales the picture up.

import { $, S, error, option, params } from "./state.js";

/** The frame rate "auto" keeps. */
export const MIN_FPS = 10;
const SCALES = [1 / 8, 1 / 6, 1 / 4, 1 / 3, 1 / 2, 2 / 3, 1];
const SCALE_NAMES = ["1/8", "1/6", "1/4", "1/3", "1/2", "2/3", "full"];
// Hysteresis: down when the rate measured is below MIN_FPS, up only to a scale predicted at
// HEADROOM × MIN_FPS or more, so a rate near the bound does not flip between two scales.
const HEADROOM = 1.25;
// How long a scale found too slow stays out of reach of the upward steps (same settings).
const TOO_SLOW_MS = 10000;

const R = {
  // "auto" or a fixed fraction of the canvas; a `?size=WxH` page (tests, bench) draws
  // exactly W×H unless it asks `?res=auto`.
  res: params.get("size") ? "1" : "auto",
  autoIndex: SCALES.indexOf(1 / 4),
  adapting: false,      // "auto" is measuring or has just changed the scale
  tooSlow: null,        // { index, sig, at }: the lowest scale measured below MIN_FPS lately
  history: [],          // the scales "auto" drew at, first to last (the last 20)
};

/** Whether the resolution is "auto". */
export function isAuto() { return R.res === "auto"; }

/** The fraction of the canvas drawn. */
function renderScale() { return R.res === "auto" ? SCALES[R.autoIndex] : Number(R.res); }

function scaleName(s) {
  const i = SCALES.indexOf(s);
  return i >= 0 ? SCALE_NAMES[i] : s.toFixed(2);
}

/**
 * Set the resolution; the caller draws the next frame.
 * "auto", or a fraction of the canvas in (0, 1]; anything else is refused in one line.
 * @param {string|number} value
 */
export function setResolution(value) {
  const v = String(value);
  if (v !== "auto" && !(Number(v) > 0 && Number(v) <= 1)) {
    error(`resolution ${v}: give auto or a fraction of the canvas from 0 to 1, e.g. ?res=0.5 (1 = full)`);
    return;
  }
  R.res = v;
  if (v === "auto") noteScale();
  const sel = $("resolution");
  if (![...sel.options].some((o) => o.value === v)) option(sel, v, scaleName(Number(v)));
  sel.value = v;
  sizeCanvas();
}

// The frame time at the scale on screen: the median of its last three timed frames, the first
// one after a change left out (it compiles the programs and allocates the targets). frame()
// times each frame to completion (it ends with a read back, a glFinish in effect), not as the
// interval between requestAnimationFrame callbacks: the page draws on demand, so those
// intervals would time the waits for the user and the display's refresh, not the drawing.
function measuredMs() {
  const a = S.frameMs.slice(1).slice(-3).sort((x, y) => x - y);
  return a.length ? a[a.length >> 1] : null;
}

/**
 * After a frame in "auto": moves to the scale that keeps MIN_FPS; true while it needs another
 * frame (to measure, or to show the new scale). Down at once to the scale the frame time
 * predicts (the cost grows with the pixels, the square of the scale); up one scale at a time,
 * and not back to a scale that was too slow for these settings in the last TOO_SLOW_MS: part
 * of a frame does not shrink with the scale (on a loaded llvmpipe, 50 ms of a 1/8 frame), so
 * the square overestimates a larger scale and would keep the page small.
 * @returns {boolean} whether it needs another frame (to measure, or to show the new scale)
 */
export function adapt() {
  R.adapting = adaptStep();
  return R.adapting;
}

function adaptStep() {
  if (R.res !== "auto") return false;
  const ms = measuredMs();
  if (ms === null || S.frameMs.length < 3) return true;
  const cur = SCALES[R.autoIndex];
  const budget = 1000 / MIN_FPS;
  const sig = costKey();
  const slow = R.tooSlow && R.tooSlow.sig === sig && performance.now() - R.tooSlow.at < TOO_SLOW_MS
    ? R.tooSlow.index : SCALES.length;
  let next = R.autoIndex;
  if (ms > budget) {
    R.tooSlow = { index: Math.min(R.autoIndex, slow), sig, at: performance.now() };
    next = 0;
    SCALES.forEach((s, i) => { if (i < R.autoIndex && ms * (s / cur) ** 2 * HEADROOM <= budget) next = i; });
  } else if (ms * HEADROOM <= budget && R.autoIndex + 1 < Math.min(slow, SCALES.length)) {
    next = R.autoIndex + 1;
  }
  if (next === R.autoIndex) return false;
  R.autoIndex = next;
  noteScale();
  sizeCanvas();
  return true;
}

// What the cost of a frame depends on, besides the scale and the view.
function costKey() {
  return JSON.stringify([S.pattern && S.pattern.id, S.modeL, S.modeR, S.split, S.spp, S.probes, S.aniso,
                         S.colourFilter, S.shading, S.shadeL, S.shadeR]);
}

function noteScale() {
  R.history.push(renderScale());
  if (R.history.length > 20) R.history.shift();
}

/** The resolution now: mode, scale, the rate measured (null until measured), the canvas size. */
export function resolutionState() {
  const ms = measuredMs();
  return { mode: R.res === "auto" ? "auto" : "fixed", scale: renderScale(), fps: ms ? 1000 / ms : null,
           minFps: MIN_FPS, headroom: HEADROOM, lowest: SCALES[0], history: [...R.history],
           adapting: R.res === "auto" && (R.adapting || S.frameMs.length < 3),
           width: $("view").width, height: $("view").height };
}

/**
 * Say under the FPS readout what the page draws at, and why.
 * What the page draws at, and why, under the FPS readout.
 */
export function showResolution() {
  const r = resolutionState();
  const at = r.scale === 1 ? "full resolution" : `${scaleName(r.scale)} resolution`;
  const fps = r.fps === null ? "" : `${r.fps.toFixed(1)} FPS measured`;
  let text;
  if (r.mode === "fixed") text = `drawing at ${at} (chosen)${fps && `: ${fps}`}`;
  else if (!fps) text = `drawing at ${at}: measuring the frame rate`;
  else if (r.fps >= MIN_FPS) text = `drawing at ${at} to keep ${MIN_FPS} FPS: ${fps}`;
  else if (r.scale === SCALES[0]) text = `drawing at ${at}, the lowest: ${fps}, below ${MIN_FPS} FPS`;
  else text = `drawing at ${at}: ${fps}, below ${MIN_FPS} FPS: lowering the resolution`;
  $("resolution-note").textContent = text;
}

/**
 * Size the canvas's drawing buffer: its box on the page (or `?size`) at the render scale.
 * @returns {boolean} whether the size changed (the caller draws a frame)
 */
export function sizeCanvas() {
  const c = $("view");
  const s = renderScale();
  const fixed = params.get("size");
  let w, h;
  if (fixed) {
    const [fw, fh] = fixed.split("x").map(Number);
    c.style.width = `${fw}px`;
    c.style.height = `${fh || fw}px`;
    document.body.classList.add("fixed");
    [w, h] = [fw * s, (fh || fw) * s];
  } else {
    const r = c.getBoundingClientRect();
    const k = (window.devicePixelRatio || 1) * s;
    [w, h] = [r.width * k, r.height * k];
  }
  // Below full resolution the canvas is drawn smaller and the browser scales it up.
  c.classList.toggle("scaled", s < 1);
  w = Math.max(1, Math.round(w));
  h = Math.max(1, Math.round(h));
  if (c.width !== w || c.height !== h) {
    c.width = w;
    c.height = h;
    S.frameMs = [];       // a new size, a new measurement
    S.cursor = null;      // a pixel of the old size
    showResolution();
    return true;
  }
  showResolution();
  return false;
}
