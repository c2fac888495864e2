// micropatterns viewer: the pointer on the canvas. Drag orbits, right-drag (or shift-drag)
// pans, the wheel or two fingers zoom, a drag near the divider moves it in split screen; the
// cursor's pixel feeds the footprint readout.

import { orbit, pan, zoom } from "./camera.js";
import { requestRender } from "./loop.js";
import { probeFootprint, splitPixel } from "./renderer.js";
import { $, S, error } from "./state.js";

const pointers = new Map();
let drag = null;

function canvasPixel(e) {
  const c = $("view");
  const r = c.getBoundingClientRect();
  return [(e.clientX - r.left) * c.width / r.width, (e.clientY - r.top) * c.height / r.height];
}

/** Listen to the canvas's pointer and wheel events. */
export function setupInteraction() {
  const c = $("view");
  c.addEventListener("contextmenu", (e) => e.preventDefault());
  c.addEventListener("pointerdown", (e) => {
    try { c.setPointerCapture(e.pointerId); } catch (err) { /* a synthetic pointer has nothing to capture */ }
    const p = canvasPixel(e);
    pointers.set(e.pointerId, p);
    if (pointers.size === 2) {
      const [a, b] = [...pointers.values()];
      drag = { kind: "pinch", d: Math.hypot(a[0] - b[0], a[1] - b[1]), m: [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2] };
    } else if (S.split && Math.abs(p[0] - splitPixel(c.width)) < 8) {
      drag = { kind: "divider" };
    } else {
      drag = { kind: e.button === 2 || e.button === 1 || e.shiftKey ? "pan" : "orbit", p };
    }
    e.preventDefault();
  });
  c.addEventListener("pointermove", (e) => {
    const p = canvasPixel(e);
    S.cursor = [Math.min(c.width - 1, Math.max(0, Math.floor(p[0]))), Math.min(c.height - 1, Math.max(0, Math.floor(p[1])))];
    if (drag && pointers.has(e.pointerId)) {
      pointers.set(e.pointerId, p);
      if (drag.kind === "pinch" && pointers.size >= 2) {
        const [a, b] = [...pointers.values()];
        const d = Math.hypot(a[0] - b[0], a[1] - b[1]);
        const m = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2];
        if (d > 0 && drag.d > 0) zoom(drag.d / d);
        pan(m[0] - drag.m[0], m[1] - drag.m[1]);
        drag.d = d;
        drag.m = m;
      } else if (drag.kind === "divider") {
        S.splitX = Math.min(1, Math.max(0, p[0] / c.width));
      } else if (drag.kind === "pan" || drag.kind === "orbit") {
        const dx = p[0] - drag.p[0], dy = p[1] - drag.p[1];
        if (drag.kind === "pan") pan(dx, dy); else orbit(dx, dy);
        drag.p = p;
      }
    }
    requestRender();
  });
  const up = (e) => {
    pointers.delete(e.pointerId);
    if (pointers.size === 1 && drag && drag.kind === "pinch") {
      drag = { kind: "orbit", p: [...pointers.values()][0] };
    } else if (pointers.size === 0) {
      drag = null;
    }
  };
  c.addEventListener("pointerup", up);
  c.addEventListener("pointercancel", up);
  c.addEventListener("pointerleave", () => { if (!drag) { S.cursor = null; probeFootprintSafe(); } });
  c.addEventListener("wheel", (e) => {
    e.preventDefault();
    zoom(Math.exp(e.deltaY * 0.0015));
    requestRender();
  }, { passive: false });
}

function probeFootprintSafe() { try { probeFootprint(); } catch (e) { error(String(e.message || e)); } }
