// micropatterns viewer: the WebGL2 plumbing. Programs from the server's GLSL ES 3.00 sources,
// their uniforms set from JSON values, and the float render targets the frame draws into.
// This page holds no shader logic: every source comes from micropatterns.viewer.page.

import { S } from "./state.js";

/** The page's WebGL2 context (setContext). @type {WebGL2RenderingContext|null} */
export let gl = null;
/** The linear RGB float target of the frame: `{ fbo, tex, w, h }` (ensureTarget). */
export let target = null;
let targetFormat = null;
let accum = null;       // the temporal mode's running average, same format: { fbo, tex, w, h }

/**
 * Read one texel of the bound float target: it waits for the passes drawn into it (llvmpipe
 * runs a pass when its target is read), so idle work finishes in its own task.
 */
export function finishTarget() {
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.FLOAT, new Float32Array(4));
}

/**
 * Use `ctx` from now on, with float targets of `format` (RGBA32F where float blending works).
 * @param {WebGL2RenderingContext} ctx
 * @param {number} format
 */
export function setContext(ctx, format) {
  gl = ctx;
  targetFormat = format;
}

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

/**
 * A linked program of the vertex and fragment sources, with its active uniforms by name.
 * @param {string} vsrc
 * @param {string} fsrc
 * @param {string} what - the fragment shader's name, for errors
 * @returns {{p: WebGLProgram, uniforms: Object<string, {loc: WebGLUniformLocation, type: number, size: number}>}}
 */
export function program(vsrc, fsrc, what) {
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

const programs = new Map();   // vertex + "\0" + fragment text -> program (cachedProgram)
let compiled = 0;             // programs cachedProgram compiled, ever

/** How many programs cachedProgram has compiled so far (the tests' check that a noise edit compiles none). */
export function programsCompiled() { return compiled; }

/**
 * program(), compiled once per pair of texts: a pattern of the same kind (a noise edit, the
 * same channels and moment form) draws with the last one's programs. Every draw sets all of
 * a program's uniforms, so nothing of the last pattern stays in it.
 * @param {string} vsrc
 * @param {string} fsrc
 * @param {string} what
 */
export function cachedProgram(vsrc, fsrc, what) {
  const key = `${vsrc}\0${fsrc}`;
  if (!programs.has(key)) { programs.set(key, program(vsrc, fsrc, what)); compiled++; }
  return programs.get(key);
}

/**
 * Delete the cached programs that are not of `vsrc` with one of `fsrcs` (the sources of the
 * pattern now on screen).
 * @param {string} vsrc
 * @param {string[]} fsrcs
 */
export function keepPrograms(vsrc, fsrcs) {
  const keep = new Set(fsrcs.map((f) => `${vsrc}\0${f}`));
  for (const [key, p] of programs) {
    if (!keep.has(key)) { gl.deleteProgram(p.p); programs.delete(key); }
  }
}

/**
 * Set uniforms of `prog` (the one in use) from `values`: numbers or (nested) arrays by name.
 * Uniform values arrive as numbers or (nested) arrays; the active uniform's type picks
 * the setter, and arrays the compiler shortened are cut to the length it kept.
 * @param {{uniforms: object}} prog
 * @param {Object<string, number|Array>} values
 */
export function setUniforms(prog, values) {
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

/**
 * The frame's float target at `w` × `h`, made again when the size changes.
 * @param {number} w
 * @param {number} h
 * @returns {{fbo: WebGLFramebuffer, tex: WebGLTexture, w: number, h: number}}
 */
export function ensureTarget(w, h) {
  if (target && target.w === w && target.h === h) return target;
  if (target) { gl.deleteFramebuffer(target.fbo); gl.deleteTexture(target.tex); }
  target = floatTarget(w, h);
  return target;
}

/**
 * The temporal mode's accumulation target at `w` × `h`; a new one restarts the average.
 * The temporal mode accumulates in its own target: the footprint probe writes a pixel of
 * `target` after each frame, which an average kept there would carry on.
 * @param {number} w
 * @param {number} h
 */
export function ensureAccum(w, h) {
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
