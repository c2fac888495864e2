// micropatterns viewer: draws a bake with the package's GLSL (served assembled for GLSL ES
// 3.00 by micropatterns.view). This file holds no shader logic and no precomputation: it
// uploads the bake's textures, sets the uniforms the server computed, derives the camera
// uniforms (micropatterns.scene.Camera.basis) and handles interaction.
"use strict";

(() => {
  const $ = (id) => document.getElementById(id);
  const params = new URLSearchParams(location.search);

  const S = {
    config: null,
    pattern: null,        // the page_pattern JSON of the pattern on screen
    gpu: null,            // its programs and textures
    cam: { tx: 0, ty: 0, dist: 1, pitch: 0.8, yaw: 0, fov: 1.0472 },
    scale: 1, modeL: 2, modeR: 0, split: false, splitX: 0.5,
    colourFilter: "diagonal",             // ours: "diagonal" or "correlated" (2D maps only)
    shading: "colour",                    // "colour" or "specular" (two noises as slopes)
    shadeL: "lean", shadeR: "mean",       // shading modes (micropatterns.shading.MODES)
    probes: 1, aniso: 4, probeSplit: 2, spp: 64, res: 1,   // replaced by /api/config defaults
    cursor: null,         // canvas pixel under the mouse, or null
    frameMs: [],
    temporalFrame: 0,     // temporal mode: frames accumulated since the view last changed
    dirty: true,
    files: {},            // upload field -> File
  };
  let gl = null;
  let target = null;      // linear RGB float target: { fbo, tex, w, h }
  let targetFormat = null;
  let accum = null;       // the temporal mode's running average, same format: { fbo, tex, w, h }

  // ------------------------------------------------------------------ messages
  function message(text) { $("message").textContent = text || ""; }
  // The overlay on the canvas: `busy(text)` while a bake runs (busy("") hides it), and every
  // error, which stays until the next action clears it or the user clicks it away.
  function overlay(text, kind) {
    const o = $("overlay");
    // Just below the canvas's top edge (the stage centres a fixed-size canvas; the labels
    // take the first rows), so it is on the picture wherever the picture is.
    o.style.top = `${Math.max(0, $("view").offsetTop) + 30}px`;
    o.textContent = text || "";
    o.className = text ? kind : "";
    o.hidden = !text;
  }
  function busy(text) { overlay(text, "busy"); }
  function error(text) {
    $("error").textContent = text || "";
    if (text) overlay(text, "failed");
    else if ($("overlay").className === "failed") overlay("");
  }

  async function fetchJSON(url, init) {
    const r = await fetch(url, init);
    let body = null;
    try { body = await r.json(); } catch (e) { body = null; }
    if (!r.ok) throw new Error((body && body.error) || `${url}: HTTP ${r.status}`);
    return body;
  }

  async function fetchBin(url) {
    const r = await fetch(url);
    if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
    return r.arrayBuffer();
  }

  // ------------------------------------------------------------------ GL plumbing
  function compile(type, source, what) {
    const sh = gl.createShader(type);
    gl.shaderSource(sh, source);
    gl.compileShader(sh);
    if (!gl.getShaderParameter(sh, gl.COMPILE_STATUS)) {
      const log = (gl.getShaderInfoLog(sh) || "").split("\n").find((l) => /error/i.test(l)) || "unknown error";
      gl.deleteShader(sh);
      throw new Error(`shader ${what} failed to compile: ${log.trim()}`);
    }
    return sh;
  }

  function program(vsrc, fsrc, what) {
    const vs = compile(gl.VERTEX_SHADER, vsrc, "quad.vert");
    const fs = compile(gl.FRAGMENT_SHADER, fsrc, what);
    const p = gl.createProgram();
    gl.attachShader(p, vs);
    gl.attachShader(p, fs);
    gl.linkProgram(p);
    gl.deleteShader(vs);
    gl.deleteShader(fs);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) {
      throw new Error(`shader ${what} failed to link: ${gl.getProgramInfoLog(p)}`);
    }
    const uniforms = {};
    const n = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < n; i++) {
      const info = gl.getActiveUniform(p, i);
      const name = info.name.replace(/\[0\]$/, "");
      uniforms[name] = { loc: gl.getUniformLocation(p, info.name), type: info.type, size: info.size };
    }
    return { p, uniforms };
  }

  // Uniform values arrive as numbers or (nested) arrays; the active uniform's type picks
  // the setter, and arrays the compiler shortened are cut to the length it kept.
  function setUniforms(prog, values) {
    for (const [name, v] of Object.entries(values)) {
      const u = prog.uniforms[name];
      if (!u) continue;
      const a = Array.isArray(v) ? v.flat(Infinity) : [v];
      const t = u.type;
      const cut = (c) => a.slice(0, c * u.size);
      switch (t) {
        case gl.FLOAT: gl.uniform1fv(u.loc, cut(1)); break;
        case gl.FLOAT_VEC2: gl.uniform2fv(u.loc, cut(2)); break;
        case gl.FLOAT_VEC3: gl.uniform3fv(u.loc, cut(3)); break;
        case gl.FLOAT_VEC4: gl.uniform4fv(u.loc, cut(4)); break;
        case gl.INT: case gl.BOOL: case gl.SAMPLER_2D: gl.uniform1iv(u.loc, cut(1)); break;
        case gl.INT_VEC2: gl.uniform2iv(u.loc, cut(2)); break;
        case gl.INT_VEC4: gl.uniform4iv(u.loc, cut(4)); break;
        case gl.UNSIGNED_INT: gl.uniform1uiv(u.loc, cut(1)); break;
        case gl.UNSIGNED_INT_VEC2: gl.uniform2uiv(u.loc, cut(2)); break;
        default: throw new Error(`uniform ${name}: unhandled GL type 0x${t.toString(16)}`);
      }
    }
  }

  // The bake's texels, as stored: float16 -> HALF_FLOAT into RGBA16F / R16F, float32 ->
  // FLOAT, srgb8 (the colour table) -> SRGB8_ALPHA8, decoded to linear by the GPU before it
  // filters; 4 channels (moments, colour table) or 1 (the covariance C12).
  function texelData(data, dtype, channels) {
    const one = channels === 1;
    const format = one ? gl.RED : gl.RGBA;
    if (dtype === "srgb8") return { data, type: gl.UNSIGNED_BYTE, internal: gl.SRGB8_ALPHA8, format };
    return dtype === "float16"
      ? { data, type: gl.HALF_FLOAT, internal: one ? gl.R16F : gl.RGBA16F, format }
      : { data, type: gl.FLOAT, internal: one ? gl.R32F : gl.RGBA32F, format };
  }

  // Every level of the project's pyramid uploaded as it is: never generateMipmap (the levels
  // are deblurred means and exact block variances, not box-filtered copies).
  function mipTexture(levels, dtype, side, channels = 4) {
    const tex = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
    levels.forEach((buf, l) => {
      const s = Math.max(1, side >> l);
      const d = texelData(buf, dtype, channels);
      gl.texImage2D(gl.TEXTURE_2D, l, d.internal, s, s, 0, d.format, d.type, d.data);
    });
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_BASE_LEVEL, 0);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAX_LEVEL, levels.length - 1);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.REPEAT);
    return tex;
  }

  function tableTexture(buf, dtype, nx, ny) {
    const tex = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    const d = texelData(buf, dtype, 4);
    gl.texImage2D(gl.TEXTURE_2D, 0, d.internal, nx, ny, 0, d.format, d.type, d.data);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    return tex;
  }

  function ensureTarget(w, h) {
    if (target && target.w === w && target.h === h) return target;
    if (target) { gl.deleteFramebuffer(target.fbo); gl.deleteTexture(target.tex); }
    target = floatTarget(w, h);
    return target;
  }

  // The temporal mode accumulates in its own target: the footprint probe writes a pixel of
  // `target` after each frame, which an average kept there would carry on.
  function ensureAccum(w, h) {
    if (accum && accum.w === w && accum.h === h) return accum;
    if (accum) { gl.deleteFramebuffer(accum.fbo); gl.deleteTexture(accum.tex); }
    accum = floatTarget(w, h);
    S.temporalFrame = 0;
    return accum;
  }

  function floatTarget(w, h) {
    const tex = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texStorage2D(gl.TEXTURE_2D, 1, targetFormat, w, h);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    const fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
    if (gl.checkFramebufferStatus(gl.FRAMEBUFFER) !== gl.FRAMEBUFFER_COMPLETE) {
      throw new Error("the float render target is not supported by this WebGL2");
    }
    return { fbo, tex, w, h };
  }

  // ------------------------------------------------------------------ patterns
  async function loadPattern(info) {
    const manifest = await fetchJSON(info.manifest);
    const files = manifest.files;
    const nlev = manifest.levels;
    // Two noises: the covariance pyramid too (the correlated colour filter and lean read it).
    const hasCov = info.channels === 2 && !!files.covariance_l0;
    const entries = [];
    for (let l = 0; l < nlev; l++) entries.push(files[`moments_l${l}`]);
    if (hasCov) for (let l = 0; l < nlev; l++) entries.push(files[`covariance_l${l}`]);
    entries.push(files.colour_table);
    // The bake's own decoder of its .bin files (micropatterns.export, served at /micropatterns-bin.js).
    const { texels } = await import("/micropatterns-bin.js");
    const bufs = await Promise.all(entries.map(async (f) => texels(await fetchBin(info.base + f.bin), f)));
    const table = bufs.pop();
    const covBufs = hasCov ? bufs.splice(nlev, nlev) : [];
    const sh = info.shaders;
    const progs = {};
    for (const m of Object.keys(sh.plane)) progs[m] = program(sh.vertex, sh.plane[m], `plane.frag (MP_MODE ${m})`);
    const present = program(sh.vertex, sh.present, "view_present.frag");
    const footprint = program(sh.vertex, sh.footprint, "view_footprint.frag");
    const [ny, nx] = files.colour_table.shape;
    const next = {
      progs, present, footprint,
      variants: {},       // correlated / shading programs, compiled when first drawn
      moments: mipTexture(bufs, files.moments_l0.dtype, manifest.example_side),
      covariance: hasCov ? mipTexture(covBufs, files.covariance_l0.dtype, manifest.example_side, 1) : null,
      table: tableTexture(table, files.colour_table.dtype, nx, ny),
      vao: gl.createVertexArray(),
    };
    const old = S.gpu;
    S.gpu = next;
    S.pattern = info;
    S.manifest = manifest;
    S.frameMs = [];
    if (old) {
      for (const p of [...Object.values(old.progs), ...Object.values(old.variants), old.present, old.footprint]) {
        gl.deleteProgram(p.p);
      }
      gl.deleteTexture(old.moments);
      if (old.covariance) gl.deleteTexture(old.covariance);
      gl.deleteTexture(old.table);
      gl.deleteVertexArray(old.vao);
    }
    $("pattern-label").textContent = info.label;
    syncPatternControls();
    showInputs();
    if (window.mpDesign) window.mpDesign.onPattern(info);   // the gallery, the design panel (design.js)
    requestRender();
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

  // ------------------------------------------------------------------ camera
  // Mirrors micropatterns.scene.Camera.basis: yaw 0 looks along +y, pitch below the horizon.
  function basis(pitch, yaw) {
    const h = [Math.sin(yaw), Math.cos(yaw), 0];
    const cp = Math.cos(pitch), sp = Math.sin(pitch);
    const f = [cp * h[0], cp * h[1], -sp];
    const r = [Math.cos(yaw), -Math.sin(yaw), 0];
    const u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]];
    return { f, r, u };
  }

  function eye() {
    const c = S.cam;
    const { f } = basis(c.pitch, c.yaw);
    return [c.tx - c.dist * f[0], c.ty - c.dist * f[1], -c.dist * f[2]];
  }

  // A preset (eye, pitch, yaw, fov) as an orbit around the point it looks at on the plane.
  function setCamera(name) {
    const p = S.config.cameras[name];
    const { f } = basis(p.pitch, p.yaw);
    const t = p.eye[2] / -f[2];
    S.cam = { tx: p.eye[0] + t * f[0], ty: p.eye[1] + t * f[1], dist: t, pitch: p.pitch, yaw: p.yaw, fov: p.fov_y };
    requestRender();
  }

  function viewUniforms(w, h) {
    const c = S.cam;
    const { f, r, u } = basis(c.pitch, c.yaw);
    return {
      mp_view_kind: 0,
      mp_view_size: [w, h],
      mp_view_eye: eye(),
      mp_view_forward: f, mp_view_right: r, mp_view_up: u,
      mp_view_tan_half: Math.tan(c.fov / 2),
      mp_view_scale: S.scale,
      mp_view_far: S.config.far,
      mp_view_footprint_texels: 0,
    };
  }

  // ------------------------------------------------------------------ drawing
  // The toggles apply to two-noise patterns only (a 1D map has no cross term and no slopes).
  function twoNoises() { return !!(S.pattern && S.pattern.channels === 2 && S.gpu && S.gpu.covariance); }
  function specular() { return S.shading === "specular" && twoNoises(); }
  function correlated() { return S.colourFilter === "correlated" && twoNoises(); }

  // A program of the server's variants (kind "correlated" by plane.frag mode, "shading" by
  // shading mode), compiled on first use.
  function variant(kind, key) {
    const g = S.gpu;
    const id = `${kind}:${key}`;
    if (!g.variants[id]) {
      const src = S.pattern.shaders[kind][key];
      if (!src) throw new Error(`the server sent no ${kind} shader for ${key}`);
      g.variants[id] = program(S.pattern.shaders.vertex, src,
                               kind === "shading" ? `shading.frag (${key})` : `plane.frag (MP_MODE ${key}, correlated)`);
    }
    return g.variants[id];
  }

  function bindTextures() {
    const g = S.gpu;
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, g.moments);
    gl.activeTexture(gl.TEXTURE1);
    gl.bindTexture(gl.TEXTURE_2D, g.covariance);
    gl.activeTexture(gl.TEXTURE2);
    gl.bindTexture(gl.TEXTURE_2D, g.table);
  }

  function refStrata() { return Math.max(1, Math.round(Math.sqrt(S.spp))); }

  // The shaded plane (shading.frag): one draw, the reference's n² strata included (as
  // micropatterns.shading.ShadingRenderer does); the light is the server's Lighting.
  function drawShading(mode, x0, w, h, view) {
    const prog = variant("shading", mode);
    gl.useProgram(prog.p);
    bindTextures();
    setUniforms(prog, S.pattern.uniforms);
    setUniforms(prog, view);
    setUniforms(prog, S.config.lighting);
    setUniforms(prog, { mp_sky: S.config.sky, ...estimatorUniforms(),
                        mp_ref_n: refStrata(), mp_ref_seed: S.config.ref_seed_mix });
    gl.scissor(x0, 0, w, h);
    gl.disable(gl.BLEND);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  // One side of the screen: a colour mode (plane.frag) or, with shading on, a shading mode.
  function drawSide(left, x0, w, h, view) {
    if (specular()) drawShading(left ? S.shadeL : S.shadeR, x0, w, h, view);
    else drawMode(left ? S.modeL : S.modeR, x0, w, h, view);
  }

  // The estimator's uniforms by the names /api/config gives (micropatterns.core.settings.SETTINGS).
  function estimatorUniforms() {
    const value = { probes: S.probes, max_aniso: S.aniso, split: S.probeSplit };
    return Object.fromEntries(Object.entries(S.config.estimator_uniforms).map(([k, u]) => [u, value[k]]));
  }

  function drawMode(mode, x0, w, h, view) {
    const g = S.gpu;
    const corr = correlated() && String(mode) in S.pattern.shaders.correlated;
    const prog = corr ? variant("correlated", String(mode)) : g.progs[String(mode)];
    gl.useProgram(prog.p);
    bindTextures();
    setUniforms(prog, S.pattern.uniforms);
    setUniforms(prog, view);
    setUniforms(prog, { mp_sky: S.config.sky, ...estimatorUniforms() });
    gl.scissor(x0, 0, w, h);
    if (isTemporal(mode)) { drawTemporal(prog, x0, w, h); return; }
    if (mode !== 3) {
      gl.disable(gl.BLEND);
      gl.drawArrays(gl.TRIANGLES, 0, 3);
      return;
    }
    // The reference: n² strata in passes of at most 64, summed by additive blending (as
    // micropatterns.gl.renderer.GPURenderer does).
    const n = refStrata();
    gl.clearColor(0, 0, 0, 0);
    gl.clear(gl.COLOR_BUFFER_BIT);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.ONE, gl.ONE);
    gl.blendEquation(gl.FUNC_ADD);
    setUniforms(prog, { mp_ref_n: n, mp_ref_seed: S.config.ref_seed_mix });
    for (let first = 0; first < n * n; first += S.config.reference_pass) {
      setUniforms(prog, { mp_ref_first: first, mp_ref_count: Math.min(S.config.reference_pass, n * n - first) });
      gl.drawArrays(gl.TRIANGLES, 0, 3);
    }
    gl.disable(gl.BLEND);
  }

  // The temporal mode (core/temporal.py): frame n of the jitter blended into the running
  // average with weight 1 / (n + 1), up to the server's window, then an exponential average of
  // that weight, as TAA keeps one; the side is then copied into the frame's target.
  function isTemporal(mode) { return mode === S.config.modes.temporal; }
  function temporalShown() {
    return !specular() && (isTemporal(S.modeL) || (S.split && isTemporal(S.modeR)));
  }
  function drawTemporal(prog, x0, w, h) {
    const a = ensureAccum(target.w, target.h);
    const n = S.temporalFrame;
    const weight = 1 / (Math.min(n, S.config.temporal_window - 1) + 1);
    gl.bindFramebuffer(gl.FRAMEBUFFER, a.fbo);
    setUniforms(prog, { mp_frame: n >>> 0, mp_frame_weight: weight, mp_ref_seed: S.config.ref_seed_mix });
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.ONE, gl.CONSTANT_ALPHA);
    gl.blendColor(0, 0, 0, 1 - weight);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.disable(gl.BLEND);
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, a.fbo);
    gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, target.fbo);
    gl.blitFramebuffer(x0, 0, x0 + w, h, x0, 0, x0 + w, h, gl.COLOR_BUFFER_BIT, gl.NEAREST);
    gl.bindFramebuffer(gl.FRAMEBUFFER, target.fbo);
  }

  function splitPixel(w) { return Math.round(S.splitX * w); }

  function draw() {
    const canvas = $("view");
    const w = canvas.width, h = canvas.height;
    const t = ensureTarget(w, h);
    const view = viewUniforms(w, h);
    gl.bindVertexArray(S.gpu.vao);
    gl.bindFramebuffer(gl.FRAMEBUFFER, t.fbo);
    gl.viewport(0, 0, w, h);
    gl.enable(gl.SCISSOR_TEST);
    const sx = splitPixel(w);
    if (S.split) {
      if (sx > 0) drawSide(true, 0, sx, h, view);
      if (sx < w) drawSide(false, sx, w - sx, h, view);
    } else {
      drawSide(true, 0, w, h, view);
    }
    if (temporalShown()) S.temporalFrame += 1;
    gl.disable(gl.SCISSOR_TEST);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, w, h);
    const pr = S.gpu.present;
    gl.useProgram(pr.p);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, t.tex);
    setUniforms(pr, { mp_present_frame: 0, mp_present_split: S.split ? sx : -1, mp_present_line: [1, 1, 1] });
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    $("label-left").textContent = sideLabel(true);
    $("label-right").textContent = S.split ? sideLabel(false) : "";
  }

  function sideLabel(left) {
    if (specular()) return `specular: ${left ? S.shadeL : S.shadeR}`;
    const names = Object.fromEntries(Object.entries(S.config.modes).map(([k, v]) => [v, k]));
    const name = names[left ? S.modeL : S.modeR];
    if (name === "temporal") return `temporal (${S.temporalFrame} frames)`;
    if (name !== "filtered") return name;
    return correlated() ? "ours (correlated)" : "ours";
  }

  const syncPixel = new Uint8Array(4);
  // One frame, timed to completion: llvmpipe (and any GPU) runs the draw only when a result
  // is needed, so the timed frame ends with a read back of the canvas.
  function frame(readAll) {
    const canvas = $("view");
    const t0 = performance.now();
    draw();
    if (readAll) {
      const buf = readAll;
      gl.readPixels(0, 0, canvas.width, canvas.height, gl.RGBA, gl.UNSIGNED_BYTE, buf);
    } else {
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, syncPixel);
    }
    const ms = performance.now() - t0;
    S.frameMs.push(ms);
    if (S.frameMs.length > 30) S.frameMs.shift();
    return ms;
  }

  function showTiming() {
    const a = S.frameMs.slice(-5);
    if (!a.length) return;
    const ms = a.reduce((x, y) => x + y, 0) / a.length;
    $("fps").textContent = `${(1000 / ms).toFixed(1)} FPS · ${ms.toFixed(1)} ms/frame`;
  }

  // The footprint under the cursor, from scene.glsl itself (view_footprint.frag) on one
  // pixel of the float target (after the frame was presented, so it can be overwritten).
  function probeFootprint() {
    if (!S.cursor || !S.gpu) { $("footprint").textContent = "footprint: move the cursor over the plane"; return; }
    const canvas = $("view");
    const w = canvas.width, h = canvas.height;
    const [px, py] = S.cursor;
    const wy = h - 1 - py;
    const fp = S.gpu.footprint;
    gl.bindFramebuffer(gl.FRAMEBUFFER, target.fbo);
    gl.viewport(0, 0, w, h);
    gl.enable(gl.SCISSOR_TEST);
    gl.scissor(px, wy, 1, 1);
    gl.useProgram(fp.p);
    setUniforms(fp, viewUniforms(w, h));
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.disable(gl.SCISSOR_TEST);
    const out = new Float32Array(4);
    gl.readPixels(px, wy, 1, 1, gl.RGBA, gl.FLOAT, out);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    const side = S.pattern.side;
    if (out[2] < 0) {
      $("footprint").textContent = `footprint at (${px}, ${py}): sky`;
      S.lastFootprint = null;
      return;
    }
    const a = out[2] * side, b = out[3] * side;
    S.lastFootprint = { pixel: [px, py], uv: [out[0], out[1]], texels: [a, b], long: Math.max(a, b) };
    $("footprint").textContent =
      `footprint ${fmt(Math.max(a, b))} texels (edges ${fmt(a)} × ${fmt(b)}) at uv (${out[0].toFixed(2)}, ${out[1].toFixed(2)})`;
  }

  function fmt(x) { return x >= 100 ? x.toFixed(0) : x >= 10 ? x.toFixed(1) : x.toFixed(2); }

  // Every change of the view restarts the temporal mode's average; only its own refinement
  // (`refine`) and the continuous redraw of a still view carry it on.
  function requestRender(refine = false) {
    if (!refine) S.temporalFrame = 0;
    if (S.dirty) return;
    S.dirty = true;
    requestAnimationFrame(tick);
  }

  function tick() {
    if (!S.gpu) { S.dirty = false; return; }
    S.dirty = false;
    try {
      frame(null);
      showTiming();
      probeFootprint();
    } catch (e) {
      error(String(e.message || e));
      return;
    }
    if ($("continuous").checked || (temporalShown() && S.temporalFrame < S.config.temporal_window)) requestRender(true);
  }

  // ------------------------------------------------------------------ interaction
  const pointers = new Map();
  let drag = null;

  function canvasPixel(e) {
    const c = $("view");
    const r = c.getBoundingClientRect();
    return [(e.clientX - r.left) * c.width / r.width, (e.clientY - r.top) * c.height / r.height];
  }

  function worldPerPixel() {
    return 2 * S.cam.dist * Math.tan(S.cam.fov / 2) / $("view").height;
  }

  function pan(dx, dy) {
    const { r } = basis(S.cam.pitch, S.cam.yaw);
    const g = [Math.sin(S.cam.yaw), Math.cos(S.cam.yaw)];   // ground direction of the view
    const k = worldPerPixel();
    const along = k / Math.max(Math.sin(S.cam.pitch), 0.05);
    S.cam.tx += -dx * k * r[0] + dy * along * g[0];
    S.cam.ty += -dx * k * r[1] + dy * along * g[1];
  }

  function orbit(dx, dy) {
    S.cam.yaw -= dx * 0.006;
    S.cam.pitch = Math.min(Math.PI / 2, Math.max(0.005, S.cam.pitch + dy * 0.004));
  }

  function zoom(factor) {
    S.cam.dist = Math.min(500, Math.max(1e-3, S.cam.dist * factor));
  }

  function setupInteraction() {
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

  // ------------------------------------------------------------------ controls
  function option(sel, value, text) {
    const o = document.createElement("option");
    o.value = value;
    o.textContent = text;
    sel.append(o);
  }

  function setupControls() {
    const cfg = S.config;
    const cams = $("cameras");
    for (const name of Object.keys(cfg.cameras)) {
      const b = document.createElement("button");
      b.type = "button";
      b.textContent = name;
      b.dataset.camera = name;
      b.addEventListener("click", () => setCamera(name));
      cams.append(b);
    }
    for (const f of cfg.colour_filters) option($("colour-filter"), f, f);
    for (const [v, t] of [["colour", "colour"], ["specular", "specular (the noises as slopes)"]]) option($("shading"), v, t);
    fillModeSelects();
    for (const k of [1, 2, 4, 8, 16, 32]) option($("aniso"), k, String(k));
    $("aniso").value = String(S.aniso);
    for (const [v, t] of [[0, "automatic"], [1, "1 (the seed's estimator)"], [2, "2×2"], [4, "4×4"]]) option($("probes"), v, t);
    if (![...$("probes").options].some((o) => Number(o.value) === S.probes)) option($("probes"), S.probes, `${S.probes}×${S.probes}`);
    $("probes").value = String(S.probes);
    for (const v of [16, 64, 256, 1024]) option($("spp"), v, String(v));
    $("spp").value = String(S.spp);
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
    bind("resolution", (el) => { S.res = Number(el.value); sizeCanvas(); });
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

  // The colour filter and shading toggles need two noises: disabled (and shown as off) for
  // a 1D map.
  function syncPatternControls() {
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

  async function choosePreset(name) {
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

  // ------------------------------------------------------------------ upload
  function setFile(field, file) {
    if (file) {
      S.files[field] = file;
    } else {
      delete S.files[field];
      // Forget the picker's selection too, or picking the same file again fires no change.
      document.querySelector(`input[data-field="${field}"]`).value = "";
    }
    const slot = document.querySelector(`.slot[data-field="${field}"] .file`);
    slot.textContent = file ? `${file.name} (${(file.size / 1024).toFixed(0)} kB)` : (field === "noise2" ? "optional" : "drop or pick");
  }

  // Files dropped on the plane: a name that says colour map / palette / cm is the map, else
  // the last file; the others are the noises in name order.
  function assignDropped(list) {
    const files = [...list].sort((a, b) => a.name.localeCompare(b.name));
    if (files.length < 2 || files.length > 3) {
      error("drop two noises and a colour map, or one noise and a 1D colour map");
      return;
    }
    let i = files.findIndex((f) => /(colou?r.?map|palette|(^|[^a-z])cm)/i.test(f.name));
    if (i < 0) i = files.length - 1;
    const cmap = files.splice(i, 1)[0];
    ["noise1", "noise2", "colormap"].forEach((f) => setFile(f, null));
    files.forEach((f, k) => setFile(`noise${k + 1}`, f));
    setFile("colormap", cmap);
    upload();
  }

  function setupUpload() {
    for (const slot of document.querySelectorAll(".slot")) {
      const field = slot.dataset.field;
      const input = slot.querySelector("input");
      input.addEventListener("change", () => setFile(field, input.files[0] || null));
      slot.addEventListener("dragover", (e) => { e.preventDefault(); slot.classList.add("over"); });
      slot.addEventListener("dragleave", () => slot.classList.remove("over"));
      slot.addEventListener("drop", (e) => {
        e.preventDefault();
        e.stopPropagation();
        slot.classList.remove("over");
        if (e.dataTransfer.files.length) setFile(field, e.dataTransfer.files[0]);
      });
    }
    const stage = $("stage");
    stage.addEventListener("dragover", (e) => { e.preventDefault(); $("drop-hint").hidden = false; });
    stage.addEventListener("dragleave", () => { $("drop-hint").hidden = true; });
    stage.addEventListener("drop", (e) => {
      e.preventDefault();
      $("drop-hint").hidden = true;
      assignDropped(e.dataTransfer.files);
    });
    $("upload").addEventListener("click", () => upload());
    $("clear-files").addEventListener("click", () => ["noise1", "noise2", "colormap"].forEach((f) => setFile(f, null)));
  }

  async function upload() {
    error("");
    if (!S.files.noise1 || !S.files.colormap) {
      error("pick noise 1 and a colour map (and noise 2 for a 2D colour map)");
      return;
    }
    const total = Object.values(S.files).reduce((n, f) => n + f.size, 0);
    if (total > S.config.max_upload) {
      error(`the files are ${(total / 1048576).toFixed(1)} MB: at most ${S.config.max_upload / 1048576} MB can be uploaded`);
      return;
    }
    const form = new FormData();
    for (const f of S.config.upload_fields) if (S.files[f]) form.append(f, S.files[f], S.files[f].name);
    message("uploading and baking…");
    const names = S.config.upload_fields.filter((f) => S.files[f]).map((f) => S.files[f].name);
    busy(`uploading and baking ${names.join(", ")}…`);
    try {
      const info = await fetchJSON("/api/upload", { method: "POST", body: form });
      await loadPattern(info);
      busy("");
      message(`showing ${info.label}`);
    } catch (e) {
      busy("");
      message("");
      error(String(e.message || e));
    }
  }

  // ------------------------------------------------------------------ start
  $("overlay").addEventListener("click", () => { if ($("overlay").className === "failed") overlay(""); });

  function sizeCanvas() {
    const c = $("view");
    const fixed = params.get("size");
    if (fixed) {
      const [w, h] = fixed.split("x").map(Number);
      c.width = w; c.height = h || w;
      c.style.width = `${c.width}px`;
      c.style.height = `${c.height}px`;
      document.body.classList.add("fixed");
      return;
    }
    const r = c.getBoundingClientRect();
    // Below full resolution the canvas is drawn smaller and the browser scales it up: a
    // software renderer (llvmpipe) stays interactive.
    const k = (window.devicePixelRatio || 1) * S.res;
    c.classList.toggle("scaled", S.res < 1);
    const w = Math.max(1, Math.round(r.width * k)), h = Math.max(1, Math.round(r.height * k));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; requestRender(); }
  }

  async function main() {
    const c = $("view");
    sizeCanvas();
    if (!params.get("size")) new ResizeObserver(sizeCanvas).observe($("stage"));
    gl = c.getContext("webgl2", { antialias: false, alpha: false, depth: false, stencil: false, preserveDrawingBuffer: true });
    if (!gl) { error("this browser has no WebGL2: the viewer needs it"); return; }
    if (!gl.getExtension("EXT_color_buffer_float")) {
      error("this WebGL2 cannot render to float textures (EXT_color_buffer_float): the viewer needs it");
      return;
    }
    // A float32 bake's textures filter only with this (float16 and srgb8 ones always do).
    gl.getExtension("OES_texture_float_linear");
    // The reference sums its passes by blending: 32-bit float blending needs EXT_float_blend.
    targetFormat = gl.getExtension("EXT_float_blend") ? gl.RGBA32F : gl.RGBA16F;
    const dbg = gl.getExtension("WEBGL_debug_renderer_info");
    S.renderer = dbg ? gl.getParameter(dbg.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
    $("renderer").textContent = S.renderer;
    try {
      S.config = await fetchJSON("/api/config");
      const d = S.config.defaults;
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
      setupControls();
      // The preset gallery and the design panel (design.js) drive the page through these.
      if (window.mpDesign) window.mpDesign.init({ config: S.config, fetchJSON, loadPattern, choosePreset, busy, error, message });
      setupInteraction();
      setCamera(d.camera);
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
    get state() {
      return { cam: { ...S.cam }, scale: S.scale, modeL: S.modeL, modeR: S.modeR, split: S.split, splitX: S.splitX,
               probes: S.probes, aniso: S.aniso, spp: S.spp, pattern: S.pattern && S.pattern.id,
               colourFilter: S.colourFilter, shading: S.shading, shadeL: S.shadeL, shadeR: S.shadeR,
               effective: { correlated: correlated(), specular: specular() },
               label: S.pattern && S.pattern.label, footprint: S.lastFootprint || null,
               temporalFrame: S.temporalFrame };
    },
    viewUniforms: () => viewUniforms($("view").width, $("view").height),
    eye,
    set(opts) {
      if (opts.camera) setCamera(opts.camera);
      for (const k of ["scale", "modeL", "modeR", "split", "splitX", "probes", "aniso", "spp", "colourFilter", "shading",
                       "shadeL", "shadeR"]) if (k in opts) S[k] = opts[k];
      syncPatternControls();
      if (opts.cam) Object.assign(S.cam, opts.cam);
      S.frameMs = [];
      S.temporalFrame = 0;
      frame(null);
      probeFootprint();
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
})();
