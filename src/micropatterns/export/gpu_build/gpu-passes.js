// gpu-passes.js — the WebGL2 plumbing of the GPU build (gpu-build.js): float textures, one
// full-screen pass into a texture level, and reading a level back. The shaders are
// gpu-sources.js's.
//
// Why float render targets: the build writes the bake's float textures (moments, covariance,
// colour table) as Python computes them, so every pass renders into RGBA32F / R32F, which
// WebGL2 allows only with EXT_color_buffer_float.

import { VERTEX } from './gpu-sources.js';

const contexts = new WeakMap();

/**
 * The GPU build's context: checks the extensions once and keeps the shared vertex array,
 * framebuffer and programs; one per WebGL2 context (a second call gives the same). Throws one
 * line naming what is missing.
 * @param {WebGL2RenderingContext} gl
 */
export function passes(gl) {
  if (!contexts.has(gl)) contexts.set(gl, newPasses(gl));
  return contexts.get(gl);
}

function newPasses(gl) {
  if (!gl.getExtension('EXT_color_buffer_float')) {
    throw new Error('the GPU build needs WebGL2 float render targets (EXT_color_buffer_float): use a bake with its textures (micropatterns bake --web)');
  }
  // Filterable float32 textures are optional: without them the outputs are float16 (what a bake stores by default).
  const linear32 = !!gl.getExtension('OES_texture_float_linear');
  const vao = gl.createVertexArray();
  const fbo = gl.createFramebuffer();
  // source -> { p, shaders, checked }: a program's status is asked once, when first drawn.
  const programs = new Map();

  function start(source) {
    let entry = programs.get(source);
    if (!entry) {
      const p = gl.createProgram();
      const shaders = [[gl.VERTEX_SHADER, VERTEX], [gl.FRAGMENT_SHADER, source]].map(([type, src]) => {
        const s = gl.createShader(type);
        gl.shaderSource(s, src);
        gl.compileShader(s);
        gl.attachShader(p, s);
        return s;
      });
      gl.linkProgram(p);
      entry = { p, shaders, checked: false };
      programs.set(source, entry);
    }
    return entry;
  }

  function program(source) {
    const entry = start(source);
    if (!entry.checked) {
      for (const s of entry.shaders) {
        if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(`GPU build shader: ${gl.getShaderInfoLog(s)}`);
      }
      if (!gl.getProgramParameter(entry.p, gl.LINK_STATUS)) throw new Error(`GPU build program: ${gl.getProgramInfoLog(entry.p)}`);
      entry.checked = true;
    }
    return entry.p;
  }

  /**
   * Start compiling and linking `sources` without waiting for them (asking a status waits):
   * the GPU process compiles while the page fetches and decodes the inputs.
   */
  function prepare(sources) {
    sources.forEach(start);
  }

  /** An immutable float texture (NEAREST, CLAMP) of `levels` levels, level 0 filled from `data` when given. */
  function texture(internal, w, h, { levels = 1, data = null } = {}) {
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.texStorage2D(gl.TEXTURE_2D, levels, internal, w, h);
    for (const [k, v] of [[gl.TEXTURE_MIN_FILTER, gl.NEAREST], [gl.TEXTURE_MAG_FILTER, gl.NEAREST],
      [gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE]]) gl.texParameteri(gl.TEXTURE_2D, k, v);
    if (data) upload(t, internal, w, h, data);
    return t;
  }

  /** Fill level 0 (w x h) of float texture `t` of format `internal` with `data`. */
  function upload(t, internal, w, h, data) {
    const format = { [gl.RGBA32F]: gl.RGBA, [gl.RGB32F]: gl.RGB, [gl.RG32F]: gl.RG, [gl.R32F]: gl.RED }[internal];
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, w, h, format, gl.FLOAT, data);
  }

  /**
   * Draw `source` over w x h of each of `targets` (one colour attachment each: a texture, at
   * level `level`, or [texture, its level]), with `inputs` bound to texture units in order and
   * the integer uniforms `ints` set; with `rects` ([x, y, w, h] each), only inside those, the
   * rest of the targets kept (an edit's table redraws only what its change reaches).
   */
  function draw(source, targets, { level = 0, w, h, inputs = {}, ints = {}, rects = null }) {
    const p = program(source);
    gl.useProgram(p);
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    targets.forEach((t, i) => gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0 + i, gl.TEXTURE_2D,
      ...(Array.isArray(t) ? t : [t, level])));
    gl.drawBuffers(targets.map((_, i) => gl.COLOR_ATTACHMENT0 + i));
    Object.entries(inputs).forEach(([name, t], unit) => {
      gl.activeTexture(gl.TEXTURE0 + unit);
      gl.bindTexture(gl.TEXTURE_2D, t);
      gl.uniform1i(gl.getUniformLocation(p, name), unit);
    });
    for (const [name, v] of Object.entries(ints)) gl.uniform1i(gl.getUniformLocation(p, name), v);
    gl.viewport(0, 0, w, h);
    gl.disable(gl.BLEND);
    gl.disable(gl.DEPTH_TEST);
    gl.disable(gl.SCISSOR_TEST);
    gl.bindVertexArray(vao);
    if (rects) {
      gl.enable(gl.SCISSOR_TEST);
      for (const r of rects) {
        gl.scissor(...r);
        gl.drawArrays(gl.TRIANGLES, 0, 3);
      }
      gl.disable(gl.SCISSOR_TEST);
    } else gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.bindVertexArray(null);
    // Detach, so a later pass may sample these textures without a feedback loop.
    targets.forEach((_, i) => gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0 + i, gl.TEXTURE_2D, null, 0));
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  /** Level `level` (w x h) of a float texture as RGBA float32, rows in texture order (row 0 first). */
  function read(t, level, w, h) {
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, t, level);
    gl.readBuffer(gl.COLOR_ATTACHMENT0);
    const out = new Float32Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.FLOAT, out);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, null, 0);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return out;
  }

  // formats: the builders' texture formats by WebGL2's names (the context holds them).
  // rects: draw() can keep its targets outside rectangles (gpu-table.js's edits).
  return { gl, formats: gl, linear32, rects: true, program, prepare, texture, upload, remove: (t) => gl.deleteTexture(t), draw, read };
}
