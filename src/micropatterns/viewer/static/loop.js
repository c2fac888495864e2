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
