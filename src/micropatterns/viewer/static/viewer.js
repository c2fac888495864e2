// micropatterns viewer: draws a bake with the package's GLSL (served assembled for GLSL ES
// 3.00 by micropatterns.viewer.page). The page holds no shader logic and no precomputation: it
// uploads the bake's textures, sets the uniforms the server computed, derives the camera
// uniforms (micropatterns.scene.Camera.basis) and handles interaction. This module starts the
// others (state.js lists them) and holds window.mpViewer, the tests' and the bench's interface.

import { eye, setCamera, viewUniforms } from "./camera.js";
import { init as initDesign, patternShown as designShown } from "./design.js";
import { galleryShown, setupGallery } from "./gallery.js";
import { setContext } from "./gl.js";
import { setupInteraction } from "./interaction.js";
import { requestRender } from "./loop.js";
import { colourPassState, correlated, frame, probeFootprint, specular } from "./renderer.js";
import { isAuto, resolutionState, setResolution, sizeCanvas } from "./resolution.js";
import { $, S, busy, error, fetchJSON, overlay, params } from "./state.js";
import { choosePreset, setupControls, showPattern, syncPatternControls } from "./ui.js";
import { loadPattern, onPattern } from "./upload.js";

$("overlay").addEventListener("click", () => { if ($("overlay").className === "failed") overlay(""); });

// The WebGL2 context and the extensions the viewer needs, or null after saying which is missing.
function context() {
  const gl = $("view").getContext("webgl2", { antialias: false, alpha: false, depth: false, stencil: false,
                                             preserveDrawingBuffer: true });
  if (!gl) { error("this browser has no WebGL2: the viewer needs it"); return null; }
  if (!gl.getExtension("EXT_color_buffer_float")) {
    error("this WebGL2 cannot render to float textures (EXT_color_buffer_float): the viewer needs it");
    return null;
  }
  // A float32 bake's textures filter only with this (float16 and srgb8 ones always do).
  gl.getExtension("OES_texture_float_linear");
  // The reference sums its passes by blending: 32-bit float blending needs EXT_float_blend.
  setContext(gl, gl.getExtension("EXT_float_blend") ? gl.RGBA32F : gl.RGBA16F);
  const dbg = gl.getExtension("WEBGL_debug_renderer_info");
  S.renderer = dbg ? gl.getParameter(dbg.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
  $("renderer").textContent = S.renderer;
  return gl;
}

// The config's defaults into the state.
function applyDefaults(d) {
  S.modeL = S.config.modes[d.mode];
  S.probes = d.probes;
  S.aniso = d.max_aniso;
  S.probeSplit = d.split;
  S.spp = d.spp;
  S.scale = d.scale;
  S.colourFilter = d.colour_filter;
  S.shading = d.shading;
  S.shadeL = d.shading_left;
  S.shadeR = d.shading_right;
}

async function main() {
  sizeCanvas();
  if (!params.get("size")) new ResizeObserver(() => { if (sizeCanvas()) requestRender(); }).observe($("stage"));
  if (!context()) return;
  try {
    S.config = await fetchJSON("/api/config");
    applyDefaults(S.config.defaults);
    setupControls();
    setupGallery();
    initDesign();
    setupInteraction();
    // After each pattern: the panel, the design panel and the gallery, then a frame.
    onPattern(showPattern);
    onPattern(designShown);
    onPattern(galleryShown);
    onPattern(() => requestRender());
    setCamera(S.config.defaults.camera);
    S.dirty = false;
    busy(`loading ${(S.config.initial && S.config.initial.label) || "the pattern"}…`);
    await loadPattern(S.config.initial);
    busy("");
    S.ready = true;
  } catch (e) {
    busy("");
    error(String(e.message || e));
  }
}

// For tests and `micropatterns bench --backend browser`: set the state, render, time.
window.mpViewer = {
  get ready() { return !!S.ready; },
  get renderer() { return S.renderer; },
  get colourPass() { return colourPassState(); },
  get state() {
    return { cam: { ...S.cam }, scale: S.scale, modeL: S.modeL, modeR: S.modeR, split: S.split, splitX: S.splitX,
             probes: S.probes, aniso: S.aniso, spp: S.spp, pattern: S.pattern && S.pattern.id,
             colourFilter: S.colourFilter, shading: S.shading, shadeL: S.shadeL, shadeR: S.shadeR,
             effective: { correlated: correlated(), specular: specular() },
             label: S.pattern && S.pattern.label, footprint: S.lastFootprint || null,
             temporalFrame: S.temporalFrame, resolution: resolutionState(),
             resolutionNote: $("resolution-note").textContent };
  },
  viewUniforms: () => viewUniforms($("view").width, $("view").height),
  eye,
  set(opts) {
    if (opts.camera) {
      setCamera(opts.camera);
      requestRender();      // and the frames after this one (the temporal mode refines in them)
    }
    for (const k of ["scale", "modeL", "modeR", "split", "splitX", "probes", "aniso", "spp", "colourFilter", "shading",
                     "shadeL", "shadeR"]) if (k in opts) S[k] = opts[k];
    syncPatternControls();
    if (opts.cam) Object.assign(S.cam, opts.cam);
    if ("res" in opts) setResolution(opts.res);
    S.frameMs = [];
    S.temporalFrame = 0;
    frame(null);
    probeFootprint();
    if (isAuto()) requestRender(true);    // the frames that measure the new setting
    return this.state;
  },
  // mode: a plane.frag mode number (colour), or a shading mode name (specular).
  bench(mode, frames, warmup) {
    if (typeof mode === "string") { S.shading = "specular"; S.shadeL = mode; } else { S.shading = "colour"; S.modeL = mode; }
    S.split = false;
    syncPatternControls();
    const c = $("view");
    const buf = new Uint8Array(c.width * c.height * 4);
    const out = [];
    for (let i = 0; i < warmup + frames; i++) {
      const ms = frame(buf);
      if (i >= warmup) out.push(ms);
    }
    return out;
  },
  choosePreset,
};

main();
