// gpu-sources.js — the GPU build's GLSL ES 3.00 passes, read from their files beside this
// module: gpu-<pass>.frag, gpu-fullscreen.vert and the gpu-*.glsl parts they #include. Those
// files are the passes' one source: WebGL2 compiles them as they are once this module has
// put each #include line's file in its place (GLSL ES has no #include), and a bake with the
// wgsl target derives their WGSL from the same files (micropatterns.export.gpu_wgsl resolves
// the includes alike). Read at import (top-level await), so the builders stay synchronous.

const INCLUDE = /^#include "([\w.-]+)"$/gm;
const files = new Map();

function file(name) {
  if (!files.has(name)) {
    files.set(name, fetch(new URL(name, import.meta.url)).then((r) => {
      if (!r.ok) throw new Error(`the GPU build's ${name} did not load (HTTP ${r.status}): serve it beside gpu-sources.js`);
      return r.text();
    }));
  }
  return files.get(name);
}

/** A pass's file with its #include lines replaced by their files (one level, as gpu_wgsl.py). */
async function source(name) {
  const text = await file(name);
  const parts = await Promise.all([...text.matchAll(INCLUDE)].map((m) => file(m[1])));
  let i = 0;
  return text.replace(INCLUDE, () => parts[i++]);
}

/** The passes, by the name of their file gpu-<name>.frag (micropatterns.export.gpu_wgsl.PASSES). */
export const PASSES = ['first', 'half-ex', 'half', 'store', 'blur-y', 'blur-x', 'unpack'];

/** Each pass's fragment shader, by name, ready for gl.shaderSource. */
export const GLSL = Object.fromEntries(await Promise.all(PASSES.map(async (n) => [n, await source(`gpu-${n}.frag`)])));

/** The full-screen triangle every pass draws. */
export const VERTEX = await source('gpu-fullscreen.vert');
