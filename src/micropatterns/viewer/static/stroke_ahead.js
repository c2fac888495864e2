// micropatterns viewer: a brush stroke's colour table built while the stroke is drawn, as a
// paint program does its work during the stroke and not all at its release. Each new dab asks
// for the live table of the design's map with the stroke so far, in a task of its own; the dabs
// that come while one builds go in the next (coalesced), and each build redraws only where its
// new dabs reach (gpu-table.js). No frame is drawn: the release (design.js's commit) finds the
// table built, but for its last dabs, and draws the committed map's frame, as before.

import { canDrawLive, drawLive, tableHolds } from "./live_table.js";

const ahead = { queued: false, design: null, dabs: null, builds: 0, ms: 0 };

/**
 * A brush stroke not yet released.
 * @param {function(): (object|null)} design - the design in the controls, read when the build runs
 * @param {Array<number[]>|null} dabs - the stroke so far; null where it was dropped (the
 *   design's own map goes back on the table)
 */
export function strokeAhead(design, dabs) {
  ahead.design = design;
  ahead.dabs = dabs;
  if (ahead.queued) return;
  ahead.queued = true;
  setTimeout(build, 0);
}

/** The stroke was committed: a build still queued has nothing to add (the commit draws its map). */
export function strokeCommitted() { ahead.dabs = null; }

/** @returns {{builds: number, ms: number}} the tables built before the strokes' releases, and their time */
export function strokeBuilds() { return { builds: ahead.builds, ms: ahead.ms }; }

function build() {
  ahead.queued = false;
  const d = ahead.design();
  if (!d || !canDrawLive(d)) return;
  const cm = JSON.parse(JSON.stringify(d.colormap));
  if (ahead.dabs) cm.paint.push(...ahead.dabs);
  else if (tableHolds(cm)) return;   // committed, or a dropped stroke whose dabs were never built
  const t0 = performance.now();
  try {
    drawLive(cm);
  } catch (e) {
    console.warn(`the stroke waits for its release: ${e.message || e}`);
    return;
  }
  ahead.builds++;
  ahead.ms += performance.now() - t0;
}
