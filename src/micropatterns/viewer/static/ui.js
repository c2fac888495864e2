// micropatterns viewer: the panel's controls. Cameras, modes, the colour filter and shading
// toggles (two-noise patterns only), anisotropy, probes, reference samples and resolution; a
// new setting starts a new timing window and draws a frame. The presets' bake is here too.

import { setCamera } from "./camera.js";
import { setupUpload } from "./files.js";
import { afterFrame, requestRender } from "./loop.js";
import { specular, twoNoises } from "./renderer.js";
import { MIN_FPS, isAuto, setResolution } from "./resolution.js";
import { $, S, busy, error, fetchJSON, message, option, params } from "./state.js";
import { loadPattern } from "./upload.js";

/** Fill the controls from the config and listen to them (once, after /api/config). */
export function setupControls() {
  const cfg = S.config;
  const cams = $("cameras");
  for (const name of Object.keys(cfg.cameras)) {
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = name;
    b.dataset.camera = name;
    b.addEventListener("click", () => { setCamera(name); requestRender(); });
    cams.append(b);
  }
  for (const f of cfg.colour_filters) option($("colour-filter"), f, f);
  for (const [v, t] of [["colour", "colour"], ["specular", "specular (the noises as slopes)"]]) option($("shading"), v, t);
  fillModeSelects();
  for (const k of [1, 2, 4, 8, 16, 32]) option($("aniso"), k, String(k));
  $("aniso").value = String(S.aniso);
  // The filtered mode always draws the real-time estimator (its 2×2 split and gradient floor
  // are compiled in): the menu names its probe count as that, not as the paper's estimator.
  const rt = cfg.realtime.probes;
  for (const v of new Set([0, 1, 2, 4, rt])) {
    const n = v === 0 ? "automatic" : v === 1 ? "1" : `${v}×${v}`;
    option($("probes"), v, v === rt ? `real-time default (${n})` : n);
  }
  if (![...$("probes").options].some((o) => Number(o.value) === S.probes)) option($("probes"), S.probes, `${S.probes}×${S.probes}`);
  $("probes").value = String(S.probes);
  for (const v of [16, 64, 256, 1024]) option($("spp"), v, String(v));
  $("spp").value = String(S.spp);
  for (const [v, t] of [["auto", `auto (at least ${MIN_FPS} FPS)`], ["1", "full"], ["0.5", "1/2"], ["0.25", "1/4"]]) {
    option($("resolution"), v, t);
  }
  setResolution(params.get("res") || (isAuto() ? "auto" : "1"));
  // A new setting starts a new timing window: the readout is of what is on screen.
  const bind = (id, fn) => $(id).addEventListener("input", () => { fn($(id)); S.frameMs = []; requestRender(); });
  bind("mode-left", (el) => { if (specular()) S.shadeL = el.value; else S.modeL = Number(el.value); });
  bind("mode-right", (el) => { if (specular()) S.shadeR = el.value; else S.modeR = Number(el.value); });
  bind("colour-filter", (el) => { S.colourFilter = el.value; });
  bind("shading", (el) => { S.shading = el.value; syncPatternControls(); });
  bind("split", (el) => { S.split = el.checked; });
  bind("aniso", (el) => { S.aniso = Number(el.value); });
  bind("probes", (el) => { S.probes = Number(el.value); });
  bind("spp", (el) => { S.spp = Number(el.value); });
  bind("scale", (el) => { S.scale = Math.pow(2, Number(el.value)); $("scale-out").textContent = S.scale.toPrecision(3); });
  bind("continuous", () => {});
  bind("resolution", (el) => { setResolution(el.value); });
  $("show-inputs").addEventListener("input", () => { $("inputs").hidden = !$("show-inputs").checked; });
  setupUpload();
}

// The mode selectors list the colour modes, or the shading modes when shading is on.
function fillModeSelects() {
  const spec = specular();
  for (const [id, left] of [["mode-left", true], ["mode-right", false]]) {
    const sel = $(id);
    sel.replaceChildren();
    if (spec) {
      for (const m of S.config.shading_modes) option(sel, m, m === "reference" ? "supersampled reference" : m);
      sel.value = left ? S.shadeL : S.shadeR;
    } else {
      for (const [name, v] of Object.entries(S.config.modes)) {
        option(sel, v, { filtered: "ours (filtered)", naive: "naive MIP", reference: "supersampled reference", unfiltered: "unfiltered" }[name] || name);
      }
      sel.value = String(left ? S.modeL : S.modeR);
    }
  }
}

/**
 * Enable the toggles for the pattern on screen.
 * The colour filter and shading toggles need two noises: disabled (and shown as off) for
 * a 1D map.
 */
export function syncPatternControls() {
  const two = twoNoises();
  // A two-noise bake without its covariance pyramid (the light-bake default for the
  // diagonal filter) says so, rather than pretend the map is 1D.
  const noCov = !!(S.pattern && S.pattern.channels === 2 && S.gpu && !S.gpu.covariance);
  const why = two ? "" : noCov ? "this bake has no covariance pyramid: bake it with --covariance always"
    : "needs two noises and a 2D colour map";
  for (const [id, value] of [["colour-filter", two ? S.colourFilter : "diagonal"], ["shading", two ? S.shading : "colour"]]) {
    $(id).disabled = !two;
    $(id).title = why;
    $(id).value = value;
  }
  $("colour-filter").disabled = !two || specular();
  fillModeSelects();
}

/**
 * Bake (or take from the cache) preset `name` and show it; a failure is its message.
 * @param {string} name
 */
export async function choosePreset(name) {
  error("");
  message(`baking ${name}…`);
  busy(`baking preset ${name}…`);
  try {
    await loadPattern(await fetchJSON("/api/preset", {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify({ name }),
    }));
    busy("");
    message(`showing ${S.pattern.label}`);
  } catch (e) {
    busy("");
    message("");
    error(String(e.message || e));
  }
}

/**
 * What the panel shows of a pattern just loaded: its label, the toggles, and after its first
 * frame its inputs (a design's pictures are written with its entry, after the answer).
 * @param {object} info - the page_pattern JSON
 */
export function showPattern(info) {
  $("pattern-label").textContent = info.label;
  syncPatternControls();
  afterFrame(showInputs);
}

function showInputs() {
  const box = $("inputs");
  box.replaceChildren();
  for (const inp of S.pattern.inputs) {
    const fig = document.createElement("figure");
    const img = document.createElement("img");
    img.src = inp.url;
    img.alt = inp.label;
    const cap = document.createElement("figcaption");
    cap.textContent = inp.label;
    fig.append(img, cap);
    box.append(fig);
  }
}
