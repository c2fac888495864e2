// micropatterns viewer: the design panel's colour map controls. A 1D map is gradient stops
// on a bar (click to add, drag to move); a 2D map is a grid of colour keys with paint dabs
// over it, drawn over the server's picture of the map; a palette image imports either
// (POST /api/palette). Every edit is a commit of design.js (setupMap); a brush stroke is also
// shown to design.js's paint(dabs) dab by dab while the pointer is down.

import { $, S, el, error, fetchJSON } from "./state.js";

let D = null;           // design.js's state (setupMap)
let commit = null;      // design.js's commit(edit, at)
let paint = null;       // design.js's paint(dabs): the stroke so far, null where it is dropped

/**
 * Listen to the map's controls; edits go through `commitFn(edit, at)` on the design of `state`,
 * and a brush stroke not yet released through `paintFn(dabs)`.
 * @param {object} state - design.js's state: the design, the selected stop, the pattern
 * @param {function(function(object): void, number=): void} commitFn - `at`: the event's time
 * @param {function(Array<number[]>|null): void} paintFn
 */
export function setupMap(state, commitFn, paintFn) {
  D = state;
  commit = commitFn;
  paint = paintFn;
  setupStops();
  setupPaint();
}

// ------------------------------------------------------------------ 1D: gradient stops
/** Draw the stops of colour map `cm` on the bar. @param {object} cm */
export function renderStops(cm) {
  const bar = $("d-bar");
  D.stop = Math.min(D.stop, cm.stops.length - 1);
  const parts = cm.smooth ? cm.stops.map(([p, c]) => `${c} ${p * 100}%`)
    : cm.stops.flatMap(([p, c], i) => [`${c} ${p * 100}%`, `${c} ${(i + 1 < cm.stops.length ? cm.stops[i + 1][0] : 1) * 100}%`]);
  bar.style.background = cm.stops.length > 1 ? `linear-gradient(to right, ${parts.join(", ")})` : cm.stops[0][1];
  bar.replaceChildren();
  cm.stops.forEach(([p, c], i) => {
    const h = el("div", { className: `stop${i === D.stop ? " selected" : ""}`, title: `${c} at ${p}` });
    h.dataset.index = String(i);
    h.style.left = `${p * 100}%`;
    h.style.background = c;
    bar.append(h);
  });
  $("d-stop-colour").value = cm.stops[D.stop][1];
  $("d-stop-delete").disabled = cm.stops.length < 2;
  $("d-smooth").checked = cm.smooth;
}

function setupStops() {
  const bar = $("d-bar");
  let drag = null;
  const at = (e) => { const r = bar.getBoundingClientRect(); return Math.min(1, Math.max(0, (e.clientX - r.left) / r.width)); };
  bar.addEventListener("pointerdown", (e) => {
    const i = e.target.dataset.index;
    if (i !== undefined) {            // a stop: select it, drag it
      D.stop = Number(i);
      drag = { i: D.stop, el: e.target, p: null };
      bar.setPointerCapture(e.pointerId);
      renderStops(D.design.colormap);
      drag.el = bar.querySelector(`[data-index="${drag.i}"]`);
      return;
    }
    const p = Math.round(at(e) * 1000) / 1000;   // the bar: a new stop, coloured like the one left of it
    commit((d) => {
      const st = d.colormap.stops;
      let k = st.findIndex(([q]) => q > p);
      if (k < 0) k = st.length;
      st.splice(k, 0, [p, st[Math.max(0, k - 1)][1]]);
      D.stop = k;
    });
  });
  bar.addEventListener("pointermove", (e) => {
    if (!drag) return;
    drag.p = Math.round(at(e) * 1000) / 1000;
    drag.el.style.left = `${drag.p * 100}%`;
  });
  bar.addEventListener("pointerup", () => {
    const dr = drag;
    drag = null;
    if (!dr || dr.p === null) return;
    commit((d) => {
      const st = d.colormap.stops;
      const moved = st.splice(dr.i, 1)[0];
      moved[0] = dr.p;
      let k = st.findIndex(([q]) => q > dr.p);
      if (k < 0) k = st.length;
      st.splice(k, 0, moved);
      D.stop = k;
    });
  });
  $("d-stop-colour").addEventListener("change", () => commit((d) => { d.colormap.stops[D.stop][1] = $("d-stop-colour").value; }));
  $("d-stop-delete").addEventListener("click", () => commit((d) => { d.colormap.stops.splice(D.stop, 1); D.stop = Math.max(0, D.stop - 1); }));
  $("d-smooth").addEventListener("change", () => commit((d) => { d.colormap.smooth = $("d-smooth").checked; }));
}

// ------------------------------------------------------------------ 2D: keys and paint
/** Draw the key grid of colour map `cm`, and its paint. @param {object} cm */
export function renderKeys(cm) {
  const grid = $("d-key-grid");
  const rows = cm.keys.length, cols = cm.keys[0].length;
  $("d-keys-side").value = String(rows);
  grid.style.gridTemplateColumns = `repeat(${cols}, 1fr)`;
  grid.replaceChildren();
  for (let r = rows - 1; r >= 0; r--) {          // noise 2 up: the last row on top
    for (let c = 0; c < cols; c++) {
      const input = el("input", { type: "color", value: cm.keys[r][c], title: `key noise1 ${c}/${cols - 1}, noise2 ${r}/${rows - 1}` });
      input.id = `d-key-${r}-${c}`;
      input.addEventListener("change", () => commit((d) => { d.colormap.keys[r][c] = input.value; }));
      grid.append(input);
    }
  }
  drawPaint();
}

/**
 * Draw the map's picture with the dabs `pending` (a stroke not yet committed) over it.
 * The map as the server drew it (the pattern's colour map picture) under the dabs not yet sent.
 * @param {Array<number[]>} [pending]
 */
export function drawPaint(pending = []) {
  const cv = $("d-paint"), g = cv.getContext("2d");
  const pic = D.pattern && D.pattern.design && D.pattern.inputs.find((i) => i.role === "colormap");
  const dabs = () => {
    for (const [x, y, r, c] of pending) {
      g.fillStyle = c;
      g.beginPath();
      g.arc(x * cv.width, (1 - y) * cv.height, r * cv.width, 0, 2 * Math.PI);
      g.fill();
    }
  };
  if (!pic) { g.clearRect(0, 0, cv.width, cv.height); dabs(); return; }
  if (D.paintImage && D.paintImage.src.endsWith(pic.url) && D.paintImage.complete) {
    g.drawImage(D.paintImage, 0, 0, cv.width, cv.height);
    dabs();
    return;
  }
  const img = new Image();
  img.onload = () => { D.paintImage = img; drawPaint(pending); };
  img.src = pic.url;
}

function setupPaint() {
  const cv = $("d-paint");
  let stroke = null;
  const pos = (e) => { const r = cv.getBoundingClientRect(); return [(e.clientX - r.left) / r.width, 1 - (e.clientY - r.top) / r.height]; };
  const fits = (n) => D.design.colormap.paint.length + n <= S.config.design_limits.max_dabs;
  const add = (e) => {
    const [x, y] = pos(e).map((v) => Math.round(Math.min(1, Math.max(0, v)) * 1000) / 1000);
    const r = Number($("d-brush-radius").value);
    const last = stroke[stroke.length - 1];
    if (last && Math.hypot(last[0] - x, last[1] - y) < r / 3) return;
    stroke.push([x, y, r, $("d-brush-colour").value]);
    D.lastDabAt = e.timeStamp;
    drawPaint(stroke);
    if (fits(stroke.length)) paint(stroke.slice());   // past the bound the release drops the stroke
  };
  const drop = () => {
    const had = stroke && stroke.length;
    stroke = null;
    if (had) { drawPaint(); paint(null); }
  };
  cv.addEventListener("pointerdown", (e) => { stroke = []; cv.setPointerCapture(e.pointerId); add(e); });
  cv.addEventListener("pointermove", (e) => { if (stroke) add(e); });
  cv.addEventListener("pointerup", (e) => {
    const s = stroke;
    if (!s || !s.length) { stroke = null; return; }
    if (!fits(s.length)) {
      error(`the map holds at most ${S.config.design_limits.max_dabs} paint dabs: clear the paint first`);
      drop();
      return;
    }
    stroke = null;
    commit((d) => { d.colormap.paint.push(...s); }, e.timeStamp);
  });
  cv.addEventListener("pointercancel", drop);
  $("d-paint-clear").addEventListener("click", () => commit((d) => { d.colormap.paint = []; }));
  $("d-keys-side").addEventListener("change", () => commit((d) => {
    const old = d.colormap.keys, n = Number($("d-keys-side").value);
    const pick = (i, m) => Math.round(i * (m - 1) / (n - 1));   // the nearest old key
    d.colormap.keys = Array.from({ length: n }, (_, r) => Array.from({ length: n }, (_, c) => old[pick(r, old.length)][pick(c, old[0].length)]));
  }));
}

// ------------------------------------------------------------------ palette import
/** The colour counts a palette import may ask for: stops (1D) or key grids (2D). */
export function fillPaletteColours() {
  const sel = $("d-palette-colours");
  const stops = !!D.design.colormap.stops;
  const want = stops ? "stops" : "keys";
  if (sel.dataset.kind === want) return;
  sel.dataset.kind = want;
  sel.replaceChildren();
  const opts = stops ? Array.from({ length: 15 }, (_, i) => i + 2) : [2, 3, 4];
  for (const v of opts) sel.append(el("option", { value: v, textContent: stops ? `${v}` : `${v}×${v} keys` }));
  sel.value = stops ? "6" : "3";
}

/**
 * Import a palette image's colours as the map's stops or keys (the server reads them).
 * @param {File} file
 */
export async function importPalette(file) {
  const stops = !!D.design.colormap.stops;
  const type = /\.jpe?g$/i.test(file.name) ? "image/jpeg" : "image/png";   // the server reads the content itself
  const query = `kind=${stops ? "stops" : "keys"}&colours=${encodeURIComponent($("d-palette-colours").value)}`;
  error("");
  try {
    const got = await fetchJSON(`/api/palette?${query}`, { method: "POST", headers: { "Content-Type": type }, body: file });
    commit((d) => {
      if (stops) d.colormap.stops = got.stops;
      else d.colormap = { keys: got.keys, resolution: 128, paint: [] };
    });
  } catch (e) {
    error(String(e.message || e));
  }
}
