// gpu-pyramid.js — the moment and covariance pyramids (micropatterns.core.moments.MomentPyramid)
// built on the GPU from the field's examples, level by level as Python builds them:
//
//   raw level 0  = (c, c²[, c₁c₂]) of the centred examples c = E0 − ē (ē: the float64 mean, as
//                   float32; the passes that read the examples centre them, gpu-examples.glsl);
//   raw level l+1 = the mean of raw level l over 2×2 blocks (exact block statistics of level 0,
//                   never the spread of coarser means);
//   stored level l: centred form V = max(M − E², 0), C = X − E₁E₂; raw form as it is; with
//                   sharpen, levels ≥ 1 deblurred, E − ∇²E / 12 (5-point periodic; the raw form
//                   every channel), from the level's own raw values.
//
// The outputs are the bake's textures: moments RGBA (k = 2: E1 E2 V1 V2; k = 1: E V 0 0) and, for
// k = 2 where the bake stores it (its manifest's layout.covariance: the correlated filter, its
// one reader, or --covariance always), covariance R (C12), every level stored (never a GPU
// mipmap). Without it the passes draw into the moments alone: the cross moment is neither
// stored nor kept in the raw levels (one R32F target fewer a pass: the pyramids took 96 ms
// against 111 ms, camo 1024², medians of 5 builds in one page, each pass read back).

import { GLSL } from './gpu-sources.js';

// The passes (gpu-first.frag, gpu-half-ex.frag, gpu-half.frag, gpu-store.frag).
const { first: FIRST, 'half-ex': HALF_EX, half: HALF, store: STORE } = GLSL;

/** The pyramid's passes, for passes(gl).prepare before the examples arrive. */
export const PYRAMID_PASSES = [FIRST, HALF_EX, HALF, STORE];

/**
 * Build the pyramids of `examples` on the GPU.
 * @param {object} px - passes(gl) (gpu-passes.js) or webgpuPasses(device, wgsl) (gpu-passes-webgpu.js).
 * @param {Float32Array[]} examples - the k (1 or 2) examples in field units, each side² texels,
 *   row 0 first (the bake's level-0 order), uploaded as they are: the passes centre them.
 * @param {object} noise - { side, form: 'centred'|'raw', sharpen, mean, covariance } (manifest
 *   example_side, noise.moment_form, noise.sharpened); mean: ē per example in float64 when the
 *   caller has it (gpuInputs sums the codes as it decodes), else summed here; covariance: false
 *   where the bake stores none (default true).
 * @returns {{ moments, covariance, levels, mean }} moments: RGBA texture of every level;
 *   covariance: R texture (k = 2 and asked for, else null); mean: ē per example (float64, as the
 *   manifest's noise.mean).
 */
export function buildPyramids(px, examples, { side, form, sharpen, mean = null, covariance: withCov = true }) {
  const { formats: gl } = px;   // WebGL2's format names (gpu-passes.js; WebGPU's: gpu-passes-webgpu.js)
  const k = examples.length;
  if (k !== 1 && k !== 2) throw new Error(`the GPU build takes 1 or 2 examples, not ${k}`);
  if (!(side > 0 && (side & (side - 1)) === 0)) throw new Error(`example side ${side} is not a power of two`);
  const levels = Math.log2(side) + 1;
  examples.forEach((e) => {
    if (e.length !== side * side) throw new Error(`an example has ${e.length} texels, not ${side}x${side}`);
  });
  const means = mean ?? examples.map(meanOf);
  const ex = examples.map((e) => px.texture(gl.R32F, side, side, { data: e }));
  // k = 1 binds its one example as both (a pass's textures are all bound; gpu-examples.glsl).
  const exIn = { ex1: ex[0], ex2: ex[k - 1] };
  const bits = new Int32Array(Float32Array.from([means[0], means[k - 1]]).buffer);
  const centre = { mean1: bits[0], mean2: bits[1] };
  const internal = px.linear32 ? [gl.RGBA32F, gl.R32F] : [gl.RGBA16F, gl.R16F];
  const moments = px.texture(internal[0], side, side, { levels });
  const covariance = k === 2 && withCov ? px.texture(internal[1], side, side, { levels }) : null;
  // Without a covariance (k = 1, or none stored) the passes draw into the moments alone, and the
  // raw levels hold no cross moment: each pass's second output has no target (discarded).
  const stored = (l) => (covariance ? [[moments, l], [covariance, l]] : [[moments, l]]);
  const rawTargets = (s) => (covariance ? [px.texture(gl.RGBA32F, s, s), px.texture(gl.R32F, s, s)] : [px.texture(gl.RGBA32F, s, s)]);
  // Every sampler is bound (WebGPU's bind groups): without the cross moment, srcB is srcA, whose
  // reads feed only the discarded output.
  const rawIn = (raw) => ({ srcA: raw[0], srcB: raw[raw.length - 1] });
  const ints = { k, centred: form === 'centred' ? 1 : 0 };
  px.draw(FIRST, stored(0), { w: side, h: side, inputs: exIn, ints: { ...ints, ...centre } });
  // The raw levels are textures of their own: a pass never samples the texture it renders into.
  const scratch = [];
  let raw = null;
  for (let l = 1; l < levels; l++) {
    const s = side >> l;
    const next = rawTargets(s);
    if (l === 1) px.draw(HALF_EX, next, { w: s, h: s, inputs: exIn, ints: { k, ...centre } });
    else px.draw(HALF, next, { w: s, h: s, inputs: rawIn(raw) });
    raw = next;
    scratch.push(...raw);
    px.draw(STORE, stored(l), { w: s, h: s, inputs: rawIn(raw), ints: { ...ints, sharpen: sharpen ? 1 : 0 } });
  }
  scratch.forEach((t) => px.remove(t));
  ex.forEach((t) => px.remove(t));
  return { moments, covariance, levels, mean: means };
}

// ē of float examples in float64 (Python's), for callers that hand in floats without it.
function meanOf(e) {
  let sum = 0;
  for (let i = 0; i < e.length; i++) sum += e[i];
  return sum / e.length;
}
