// micropatterns viewer: the design panel's noise controls, a fieldset of sliders per noise
// (spectral: band or power spectrum; or the complex Gabor pair) and the correlation of two.
// Bounds come from the server's design limits (micropatterns.design.spec) where it has them.

import { $, S, el } from "./state.js";

// [key, label, step] per slider; bounds are the validator's (/api/config's design_limits:
// micropatterns.design.spec.schema), a max of null being the design's size / 2.
const SPECTRAL = [["scale", "scale (texels)", 1], ["bandwidth", "bandwidth", 0.01],
                  ["anisotropy", "anisotropy", 0.5], ["orientation", "orientation °", 1]];
const GABOR = [["scale", "wavelength (texels)", 1], ["orientation", "orientation °", 1],
               ["spread", "orientation spread", 0.01]];
const range = (kind, k, half) => [S.config.design_limits[kind][k].min, S.config.design_limits[kind][k].max ?? half];

// A slider that shows its value while dragged and commits on release (`change`).
function slider(commit, id, label, value, min, max, stepSize, apply) {
  const input = el("input", { id, type: "range", min, max, step: stepSize, value });
  const out = el("output", { textContent: String(value) });
  input.addEventListener("input", () => { out.textContent = input.value; });
  input.addEventListener("change", () => commit((d) => apply(d, Number(input.value))));
  return el("label", {}, label, input, out);
}

/**
 * The noise controls of design `d`; a released slider calls `commit(edit)`.
 * @param {object} d - the design
 * @param {function(function(object): void): void} commit
 */
export function noiseFields(d, commit) {
  const box = $("d-noises");
  box.replaceChildren();
  const max = d.size / 2;
  if (d.noise.generator === "gabor") {
    const g = d.noise.gabor;
    const fs = el("fieldset", { id: "d-gabor" }, el("legend", { textContent: "Gabor noise (Re, Im)" }));
    for (const [k, label, st] of GABOR) {
      fs.append(slider(commit, `d-gabor-${k}`, label, g[k], ...range("gabor", k, max), st, (dd, v) => { dd.noise.gabor[k] = v; }));
    }
    box.append(fs);
    return;
  }
  for (const n of ["noise1", "noise2"]) {
    const spec = d.noise[n];
    if (!spec) continue;
    const fs = el("fieldset", { id: `d-${n}` }, el("legend", { textContent: n.replace("noise", "noise ") }));
    const kind = el("select", { id: `d-${n}-spectrum` }, el("option", { value: "band", textContent: "band" }),
                    el("option", { value: "power", textContent: "power 1/f^β" }));
    kind.value = spec.spectrum;
    kind.addEventListener("change", () => commit((dd) => { dd.noise[n].spectrum = kind.value; }));
    fs.append(el("label", {}, "spectrum", kind, el("span")));
    const rows = spec.spectrum === "power" ? [["beta", "β", 0.1]] : SPECTRAL;
    for (const [k, label, st] of rows) {
      fs.append(slider(commit, `d-${n}-${k}`, label, spec[k], ...range("spectral", k, max), st, (dd, v) => { dd.noise[n][k] = v; }));
    }
    box.append(fs);
  }
  if (d.noise.noise2) {
    const lim = S.config.design_limits.max_correlation;
    box.append(el("fieldset", {}, slider(commit, "d-correlation", "correlation", d.noise.correlation, -lim, lim, 0.01,
                                         (dd, v) => { dd.noise.correlation = v; })));
  }
}
