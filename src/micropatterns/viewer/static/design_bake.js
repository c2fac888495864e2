// micropatterns viewer: a design baked by the server (POST /api/design) and drawn, one at a
// time, with the server's stage on the overlay meanwhile (GET /api/progress) and the parts
// of its time, from the release to its first frame, in the panel's state (bakeStages).

import { holdIdleWork } from "./key_edit.js";
import { canDrawLive, drawLive, isLiveTable, mapDiffers } from "./live_table.js";
import { S, busy, error, fetchAnswer, fetchJSON, message } from "./state.js";
import { loadPattern } from "./upload.js";

// Milliseconds a design's bake runs before the overlay shows it: a 512² noise edit was drawn
// 100-310 ms sooner (test_noise_edit_parts, three pairs) (docs/viewer.md, "A noise edit, from the release to the frame").
const SHOW_AFTER_MS = 300;

// The server's parts of an answer (its Server-Timing header: `name;dur=ms, ...`) by name.
function serverTiming(headers) {
  const out = {};
  for (const m of (headers.get("Server-Timing") || "").matchAll(/([\w-]+);dur=([\d.]+)/g)) out[`server_${m[1]}`] = Number(m[2]);
  return out;
}

/**
 * Bake the design of the panel's state `D` on the server and draw it. One bake at a time:
 * edits made meanwhile are sent together once it is back (the last one). A `quiet` bake (its
 * edit is already drawn) shows no overlay.
 * @param {object} D - the design panel's state (design.js)
 * @param {boolean} [quiet]
 */
export async function rebake(D, quiet = false) {
  if (D.baking) { D.queuedLoud = D.queuedLoud || !quiet; D.queued = true; return; }
  D.baking = true;
  if (!quiet) holdIdleWork();
  const body = JSON.stringify(D.design);
  const t0 = performance.now();
  error("");
  // The server's stage and steps (GET /api/progress), polled while the bake runs; the
  // seconds count on in between.
  let stage = "";
  let polling = false;
  D.stagesSeen = [];
  const poll = async () => {
    if (polling) return;
    polling = true;
    try {
      const p = await fetchJSON("/api/progress");
      if (p.baking && !D.stagesSeen.includes(p.stage)) D.stagesSeen.push(p.stage);
      stage = p.baking ? `: ${p.stage}${p.total ? ` (${p.done}/${p.total})` : ""}` : "";
    } catch (e) {
      stage = "";
    } finally {
      polling = false;
    }
  };
  // The overlay only once the bake has taken SHOW_AFTER_MS: its spinner is an animation over the
  // canvas, and on llvmpipe its frames share the cores with the bake and the new pattern's frame.
  const show = () => {
    const s = (performance.now() - t0) / 1000;
    if (!quiet && s * 1000 >= SHOW_AFTER_MS) busy(`baking the design${stage}… ${s.toFixed(1)} s`);
  };
  // The first poll at 200 ms: a 512² noise edit is answered before it, so no request and no
  // JSON of the server's thread shares the cores with its bake.
  let ticks = 0;
  const timer = setInterval(() => { if (ticks++ % 2 === 1) poll(); show(); }, 100);
  let failed = null;
  try {
    // The shaders the page holds, by their digest: the answer leaves them out when the new
    // pattern's are the same (a noise edit's always are).
    // (The pattern of the request's time: another may be shown by the answer's.)
    const had = S.pattern;
    const held = had ? { "X-Page-Shaders": had.shaders_id } : {};
    // The texels come with the answer (micropatterns.viewer.bundle), without the colour table
    // when it is the server's one on screen (not one drawn live): a design's noise edit keeps it.
    const table = S.gpu && !isLiveTable(S.gpu.table) ? S.gpu.tableDigest : "";
    const { body: info, headers } = await fetchAnswer("/api/design", {
      method: "POST", headers: { "Content-Type": "application/json", ...held, "X-Page-Texels": table }, body });
    if (info.shaders === null) info.shaders = had.shaders;
    const t1 = performance.now();
    await loadPattern(info);
    // An older edit's bake: the controls' map, drawn live again, until its own bake comes.
    if (canDrawLive(D.design) && mapDiffers(D.design)) drawLive(D.design.colormap);
    D.lastServerMs = t1 - t0;
    D.lastBakeMs = performance.now() - t0;
    // The pattern's first frame is the loop's (requested by loadPattern's onPattern, so it runs
    // before this one): the edit's parts from its release to the frame drawn. A hidden page
    // draws no frame: its bake ends without waiting for one.
    await Promise.race([new Promise(requestAnimationFrame), new Promise((r) => { setTimeout(r, 2000); })]);
    D.bakeStages = { release: t0 - D.editAt, request: t1 - t0, ...serverTiming(headers), ...S.loadStages,
                     frame: S.frameMs[S.frameMs.length - 1] ?? null, drawn: performance.now() - D.editAt };
    D.bakes++;
  } catch (e) {
    failed = String(e.message || e);
    D.failures++;
  } finally {
    clearInterval(timer);
    busy("");
    D.baking = false;
  }
  if (failed) error(failed);
  else message(`design baked and drawn in ${Math.round(D.lastBakeMs)} ms (bake ${Math.round(D.lastServerMs)} ms)`);
  if (D.queued) {
    const loud = D.queuedLoud;
    D.queued = false;
    D.queuedLoud = false;
    rebake(D, !loud);
  }
}
