// micropatterns viewer: frames on demand. A change requests one frame on the next animation
// frame; the frame asks for more while the temporal mode refines, the resolution is measured,
// or "continuous" is checked.

import { frame, probeFootprint, showTiming, temporalShown } from "./renderer.js";
import { adapt, showResolution } from "./resolution.js";
import { $, S, error } from "./state.js";

/**
 * Draw a frame on the next animation frame (once, however often it is asked before).
 * Every change of the view restarts the temporal mode's average; only its own refinement
 * (`refine`) and the continuous redraw of a still view carry it on.
 * @param {boolean} [refine]
 */
export function requestRender(refine = false) {
  if (!refine) S.temporalFrame = 0;
  if (S.dirty) return;
  S.dirty = true;
  requestAnimationFrame(tick);
}

/**
 * Call `fn` once the next frame is drawn: after that animation frame's callbacks (the loop's
 * frame among them, however late it was asked for in the same task), in the order asked.
 * A new pattern's input pictures wait for its first frame: their requests start the server's
 * writer of the pattern's entry (micropatterns.viewer.live), whose CPU would share the cores
 * with the frame.
 * @param {function(): void} fn
 */
export function afterFrame(fn) { requestAnimationFrame(() => { setTimeout(fn, 0); }); }

function tick() {
  if (!S.gpu) { S.dirty = false; return; }
  S.dirty = false;
  let measuring = false;
  try {
    frame(null);
    showTiming();
    probeFootprint();
    measuring = adapt();
    showResolution();
  } catch (e) {
    error(String(e.message || e));
    return;
  }
  if (measuring || $("continuous").checked || (temporalShown() && S.temporalFrame < S.config.temporal_window)) {
    requestRender(true);
  }
}
