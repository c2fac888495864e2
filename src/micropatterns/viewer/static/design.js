// micropatterns viewer: the preset gallery and the design panel. A design is the JSON
// document of micropatterns.design.spec (noise parameters, colour keys, seed); every edit
// sends the whole design to POST /api/design, where Python validates and bakes it (nothing
// is computed here but the controls' previews), and the new bake replaces the pattern on
// the plane. A bad design gets the server's one-line message and the previous pattern stays.
// viewer.js calls mpDesign.init(api) once the config is in and mpDesign.onPattern(info)
// after each pattern is drawn.
"use strict";

(() => {
  const $ = (id) => document.getElementById(id);
  const clone = (x) => JSON.parse(JSON.stringify(x));
  let V = null;            // the viewer's functions and config (init)
  const D = {
    design: null,          // the design in the controls (the last edit)
    history: [], at: -1,   // undo/redo: JSON texts of the designs, `at` is the current one
    baking: false, queued: false,
    lastBakeMs: null, lastServerMs: null, stagesSeen: [], bakes: 0, failures: 0,
    pattern: null,         // page_pattern JSON of the pattern on screen
    stop: 0,               // the selected gradient stop
  };
  const HISTORY = 200;

  // [key, label, step] per slider; bounds and defaults are the validator's (/api/config's
  // design_limits: micropatterns.design.spec.schema), a max of null being the design's size / 2.
  const SPECTRAL = [["scale", "scale (texels)", 1], ["bandwidth", "bandwidth", 0.01],
                    ["anisotropy", "anisotropy", 0.5], ["orientation", "orientation °", 1]];
  const GABOR = [["scale", "wavelength (texels)", 1], ["orientation", "orientation °", 1],
                 ["spread", "orientation spread", 0.01]];
  const defaults = (kind) => Object.fromEntries(Object.entries(V.config.design_limits[kind]).map(([k, p]) => [k, p.default]));
  const range = (kind, k, half) => [V.config.design_limits[kind][k].min, V.config.design_limits[kind][k].max ?? half];
  const STONE_KEYS = [["#3b3b3d", "#8f8e8c"], ["#5a2c14", "#c98c5a"]];
  const STONE_STOPS = [[0, "#2e2e30"], [0.55, "#8f8e8c"], [0.8, "#b7410e"], [1, "#e3c9a8"]];

  const noiseDefaults = (scale) => ({ spectrum: V.config.design_limits.spectra[0], ...defaults("spectral"), scale });

  // A stone with grey and rust flecks, longer along one direction: where "new design" starts.
  function starter() {
    const lim = V.config.design_limits;
    return {
      format: lim.format, version: lim.version, size: 512, seed: 0,
      noise: { generator: "spectral", correlation: 0,
               noise1: { ...noiseDefaults(24), anisotropy: 4, orientation: 30 }, noise2: noiseDefaults(10) },
      colormap: { keys: clone(STONE_KEYS), resolution: 128, paint: [] },
    };
  }

  function channels(d) { return d.noise.generator === "gabor" ? 2 : (d.noise.noise2 ? 2 : 1); }

  // ------------------------------------------------------------------ history and baking
  function commit(edit) {
    const d = clone(D.design);
    edit(d);
    D.history = D.history.slice(0, D.at + 1);
    D.history.push(JSON.stringify(d));
    if (D.history.length > HISTORY) D.history.shift();
    D.at = D.history.length - 1;
    D.design = d;
    render();
    rebake();
  }

  function step(by) {
    const at = D.at + by;
    if (at < 0 || at >= D.history.length) return;
    D.at = at;
    D.design = JSON.parse(D.history[at]);
    render();
    rebake();
  }

  // One bake at a time: edits made meanwhile are sent together once it is back (the last one).
  async function rebake() {
    if (D.baking) { D.queued = true; return; }
    D.baking = true;
    const body = JSON.stringify(D.design);
    const t0 = performance.now();
    V.error("");
    // The server's stage and steps (GET /api/progress), polled while the bake runs; the
    // seconds count on in between.
    let stage = "";
    let polling = false;
    D.stagesSeen = [];
    const poll = async () => {
      if (polling) return;
      polling = true;
      try {
        const p = await V.fetchJSON("/api/progress");
        if (p.baking && !D.stagesSeen.includes(p.stage)) D.stagesSeen.push(p.stage);
        stage = p.baking ? `: ${p.stage}${p.total ? ` (${p.done}/${p.total})` : ""}` : "";
      } catch (e) {
        stage = "";
      } finally {
        polling = false;
      }
    };
    const show = () => V.busy(`baking the design${stage}… ${((performance.now() - t0) / 1000).toFixed(1)} s`);
    show();
    let ticks = 0;
    const timer = setInterval(() => { if (ticks++ % 2 === 0) poll(); show(); }, 100);
    let failed = null;
    try {
      const info = await V.fetchJSON("/api/design", { method: "POST", headers: { "Content-Type": "application/json" }, body });
      const t1 = performance.now();
      await V.loadPattern(info);
      D.lastServerMs = t1 - t0;
      D.lastBakeMs = performance.now() - t0;
      D.bakes++;
    } catch (e) {
      failed = String(e.message || e);
      D.failures++;
    } finally {
      clearInterval(timer);
      V.busy("");
      D.baking = false;
    }
    if (failed) V.error(failed);
    else V.message(`design baked and drawn in ${Math.round(D.lastBakeMs)} ms (bake ${Math.round(D.lastServerMs)} ms)`);
    if (D.queued) { D.queued = false; rebake(); }
  }

  // ------------------------------------------------------------------ controls
  function el(tag, props = {}, ...kids) {
    const e = document.createElement(tag);
    Object.assign(e, props);
    e.append(...kids);
    return e;
  }

  // A slider that shows its value while dragged and commits on release (`change`).
  function slider(id, label, value, min, max, stepSize, apply) {
    const input = el("input", { id, type: "range", min, max, step: stepSize, value });
    const out = el("output", { textContent: String(value) });
    input.addEventListener("input", () => { out.textContent = input.value; });
    input.addEventListener("change", () => commit((d) => apply(d, Number(input.value))));
    return el("label", {}, label, input, out);
  }

  function noiseFields(d) {
    const box = $("d-noises");
    box.replaceChildren();
    const max = d.size / 2;
    if (d.noise.generator === "gabor") {
      const g = d.noise.gabor;
      const fs = el("fieldset", { id: "d-gabor" }, el("legend", { textContent: "Gabor noise (Re, Im)" }));
      for (const [k, label, st] of GABOR) {
        fs.append(slider(`d-gabor-${k}`, label, g[k], ...range("gabor", k, max), st, (dd, v) => { dd.noise.gabor[k] = v; }));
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
        fs.append(slider(`d-${n}-${k}`, label, spec[k], ...range("spectral", k, max), st, (dd, v) => { dd.noise[n][k] = v; }));
      }
      box.append(fs);
    }
    if (d.noise.noise2) {
      const lim = V.config.design_limits.max_correlation;
      box.append(el("fieldset", {}, slider("d-correlation", "correlation", d.noise.correlation, -lim, lim, 0.01,
                                           (dd, v) => { dd.noise.correlation = v; })));
    }
  }

  function render() {
    const d = D.design;
    $("d-body").hidden = !d;
    $("d-undo").disabled = D.at <= 0;
    $("d-redo").disabled = D.at >= D.history.length - 1;
    if (!d) return;
    $("d-size").value = String(d.size);
    $("d-seed").value = String(d.seed);
    $("d-generator").value = d.noise.generator;
    $("d-count").value = String(channels(d));
    $("d-count").disabled = d.noise.generator === "gabor";
    noiseFields(d);
    const cm = d.colormap;
    $("d-stops").hidden = !cm.stops;
    $("d-keys").hidden = !cm.keys;
    $("d-phasor").hidden = !cm.phasor;
    $("d-map-row").hidden = channels(d) !== 2;
    $("d-map-kind").value = cm.phasor ? "phasor" : "keys";
    if (cm.stops) renderStops(cm);
    if (cm.keys) renderKeys(cm);
    if (cm.phasor) $("d-profile").value = cm.phasor;
    fillPaletteColours();
  }

  // ------------------------------------------------------------------ 1D: gradient stops
  function renderStops(cm) {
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
  function renderKeys(cm) {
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

  // The map as the server drew it (the pattern's colour map picture) under the dabs not yet sent.
  function drawPaint(pending = []) {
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
    const add = (e) => {
      const [x, y] = pos(e).map((v) => Math.round(Math.min(1, Math.max(0, v)) * 1000) / 1000);
      const r = Number($("d-brush-radius").value);
      const last = stroke[stroke.length - 1];
      if (last && Math.hypot(last[0] - x, last[1] - y) < r / 3) return;
      stroke.push([x, y, r, $("d-brush-colour").value]);
      drawPaint(stroke);
    };
    cv.addEventListener("pointerdown", (e) => { stroke = []; cv.setPointerCapture(e.pointerId); add(e); });
    cv.addEventListener("pointermove", (e) => { if (stroke) add(e); });
    cv.addEventListener("pointerup", () => {
      const s = stroke;
      stroke = null;
      if (!s || !s.length) return;
      const max = V.config.design_limits.max_dabs;
      if (D.design.colormap.paint.length + s.length > max) {
        V.error(`the map holds at most ${max} paint dabs: clear the paint first`);
        drawPaint();
        return;
      }
      commit((d) => { d.colormap.paint.push(...s); });
    });
    $("d-paint-clear").addEventListener("click", () => commit((d) => { d.colormap.paint = []; }));
    $("d-keys-side").addEventListener("change", () => commit((d) => {
      const old = d.colormap.keys, n = Number($("d-keys-side").value);
      const pick = (i, m) => Math.round(i * (m - 1) / (n - 1));   // the nearest old key
      d.colormap.keys = Array.from({ length: n }, (_, r) => Array.from({ length: n }, (_, c) => old[pick(r, old.length)][pick(c, old[0].length)]));
    }));
  }

  // ------------------------------------------------------------------ palette import
  function fillPaletteColours() {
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

  async function importPalette(file) {
    const stops = !!D.design.colormap.stops;
    const type = /\.jpe?g$/i.test(file.name) ? "image/jpeg" : "image/png";   // the server reads the content itself
    const query = `kind=${stops ? "stops" : "keys"}&colours=${encodeURIComponent($("d-palette-colours").value)}`;
    V.error("");
    try {
      const got = await V.fetchJSON(`/api/palette?${query}`, { method: "POST", headers: { "Content-Type": type }, body: file });
      commit((d) => {
        if (stops) d.colormap.stops = got.stops;
        else d.colormap = { keys: got.keys, resolution: 128, paint: [] };
      });
    } catch (e) {
      V.error(String(e.message || e));
    }
  }

  // ------------------------------------------------------------------ structure of a design
  function setGenerator(d, gen) {
    if (gen === d.noise.generator) return;
    if (gen === "gabor") {
      d.noise = { generator: "gabor", gabor: defaults("gabor") };
      if (!d.colormap.keys && !d.colormap.phasor) d.colormap = { phasor: "sine" };
    } else {
      d.noise = { generator: "spectral", correlation: 0, noise1: noiseDefaults(24), noise2: noiseDefaults(10) };
    }
  }

  function setCount(d, n) {
    if (n === 1) {
      delete d.noise.noise2;
      d.noise.correlation = 0;
      d.colormap = { stops: clone(STONE_STOPS), smooth: true };
    } else {
      d.noise.noise2 = d.noise.noise2 || noiseDefaults(10);
      d.colormap = { keys: clone(STONE_KEYS), resolution: 128, paint: [] };
    }
  }

  function start(design) {
    D.design = clone(design);
    D.history = [JSON.stringify(D.design)];
    D.at = 0;
    $("show-inputs").checked = true;
    $("show-inputs").dispatchEvent(new Event("input"));
    render();
  }

  function download(name, text) {
    const url = URL.createObjectURL(new Blob([text], { type: "application/json" }));
    const a = el("a", { href: url, download: name });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  }

  // The design of the pattern on screen (what 'download bake' holds), else the controls'.
  function shownDesign() { return (D.pattern && D.pattern.design) || D.design; }

  function setupPanel() {
    const lim = V.config.design_limits;
    for (const s of lim.sizes) $("d-size").append(el("option", { value: s, textContent: `${s}²` }));
    for (const p of lim.profiles) $("d-profile").append(el("option", { value: p, textContent: p }));
    $("d-new").addEventListener("click", () => { start(starter()); rebake(); });
    $("d-undo").addEventListener("click", () => step(-1));
    $("d-redo").addEventListener("click", () => step(1));
    $("d-size").addEventListener("change", () => commit((d) => {
      d.size = Number($("d-size").value);
      for (const n of [d.noise.noise1, d.noise.noise2, d.noise.gabor]) if (n) n.scale = Math.min(n.scale, d.size / 2);
    }));
    // The seed as typed: a bad one (negative, not whole) is the server's message to show.
    $("d-seed").addEventListener("change", () => commit((d) => { d.seed = Number($("d-seed").value); }));
    $("d-generator").addEventListener("change", () => commit((d) => setGenerator(d, $("d-generator").value)));
    $("d-count").addEventListener("change", () => commit((d) => setCount(d, Number($("d-count").value))));
    $("d-map-kind").addEventListener("change", () => commit((d) => {
      d.colormap = $("d-map-kind").value === "phasor" ? { phasor: "sine" } : { keys: clone(STONE_KEYS), resolution: 128, paint: [] };
    }));
    $("d-profile").addEventListener("change", () => commit((d) => { d.colormap = { phasor: $("d-profile").value }; }));
    $("d-palette-file").addEventListener("change", () => {
      const f = $("d-palette-file").files[0];
      $("d-palette-file").value = "";
      if (f) importPalette(f);
    });
    $("d-download-design").addEventListener("click", () => download("design.json", JSON.stringify(shownDesign(), null, 1) + "\n"));
    $("d-copy").addEventListener("click", async () => {
      const cmd = $("d-command").textContent;
      try {
        await navigator.clipboard.writeText(cmd);
        V.message("copied the command line");
      } catch (e) {
        getSelection().selectAllChildren($("d-command"));
        V.message("the clipboard is not available: the command is selected, copy it with Ctrl-C");
      }
    });
    document.addEventListener("keydown", (e) => {
      if (!(e.ctrlKey || e.metaKey) || e.key.toLowerCase() !== "z" || !D.design || e.target.tagName === "INPUT") return;
      e.preventDefault();
      step(e.shiftKey ? 1 : -1);
    });
    setupStops();
    setupPaint();
  }

  // ------------------------------------------------------------------ gallery, inputs
  function setupGallery() {
    const box = $("gallery");
    for (const p of V.config.presets) {
      const b = el("button", { type: "button", title: p.description, role: "listitem" },
                   el("img", { src: p.thumbnail, alt: p.name, loading: "lazy" }), el("span", { textContent: p.name }));
      b.dataset.preset = p.name;
      b.addEventListener("click", () => V.choosePreset(p.name));
      box.append(b);
    }
  }

  // Each noise picture of the inputs panel gets its histogram (its grey levels, 32 bins).
  function histograms() {
    for (const fig of document.querySelectorAll("#inputs figure")) {
      const img = fig.querySelector("img");
      if (!/^noise/.test(img.alt)) continue;
      const cv = el("canvas", { className: "hist", width: 84, height: 28 });
      cv.title = `histogram of ${img.alt}`;
      fig.insertBefore(cv, fig.querySelector("figcaption"));
      const draw = () => {
        const n = Math.min(256, img.naturalWidth), m = Math.min(256, img.naturalHeight);
        const off = el("canvas", { width: n, height: m }).getContext("2d");
        off.drawImage(img, 0, 0, n, m);
        const px = off.getImageData(0, 0, n, m).data;
        const bins = new Array(32).fill(0);
        for (let i = 0; i < px.length; i += 4) bins[Math.min(31, ((0.2126 * px[i] + 0.7152 * px[i + 1] + 0.0722 * px[i + 2]) / 256 * 32) | 0)]++;
        const top = Math.max(...bins), g = cv.getContext("2d");
        g.fillStyle = "#8cf";
        bins.forEach((v, i) => { const h = v / top * cv.height; g.fillRect(i * cv.width / 32, cv.height - h, cv.width / 32 - 0.5, h); });
        cv.dataset.bins = bins.join(",");
      };
      if (img.complete && img.naturalWidth) draw(); else img.addEventListener("load", draw, { once: true });
    }
  }

  function onPattern(info) {
    D.pattern = info;
    const preset = (info.label.match(/^(\S+) \(preset/) || [])[1];
    for (const b of document.querySelectorAll("#gallery button")) b.classList.toggle("current", b.dataset.preset === preset);
    if (info.design && !D.design) start(info.design);     // `view --design FILE`
    const link = $("d-download-bake");
    if (info.download) link.href = info.download; else link.removeAttribute("href");
    $("d-command").textContent = info.command || "";
    $("d-copy").disabled = !info.command;
    $("d-download-design").disabled = !shownDesign();
    histograms();
    if (D.design && D.design.colormap.keys) drawPaint();
  }

  window.mpDesign = {
    init(api) { V = api; setupGallery(); setupPanel(); render(); },
    onPattern,
    get state() {
      return { design: D.design && clone(D.design), shown: shownDesign() && clone(shownDesign()), baking: D.baking,
               queued: D.queued, lastBakeMs: D.lastBakeMs, lastServerMs: D.lastServerMs, stagesSeen: D.stagesSeen.slice(), bakes: D.bakes,
               failures: D.failures, history: D.history.length, at: D.at };
    },
  };
})();
