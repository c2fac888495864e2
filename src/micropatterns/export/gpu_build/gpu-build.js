// gpu-build.js — a pattern's textures built on the GPU (WebGL2, float render targets) from what
// only Python makes: the field's examples (Gaussianised, in field units) and the folded colour
// map. The example page, the three.js module and the viewer import it; the textures are those
// of a bake (micropatterns.export.bake), upload-ready, and Python's stay the reference
// (tests/export/test_gpu_build.py compares them level by level).
//
//   import { loadGpuBuild } from './gpu-build.js';   // beside manifest.json and micropatterns-bin.js
//   const { moments, covariance, table, rebuildTable } = await loadGpuBuild(gl, manifest, get);
//   rebuildTable(newTexels);   // a colour edit: only the table's passes run again

import { passes } from './gpu-passes.js';
import { colourTableBuilder, TABLE_PASSES } from './gpu-table.js';
import { tableWeights } from './gpu-weights.js';
import { buildPyramids, PYRAMID_PASSES } from './gpu-pyramid.js';
import { inflated, texels } from './micropatterns-bin.js';

export { passes, colourTableBuilder, buildPyramids };

function sampler(gl, t, min, wrap) {
  gl.bindTexture(gl.TEXTURE_2D, t);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, min);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, wrap);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, wrap);
}

/**
 * The bake's textures of a pattern, built on the GPU, with the manifest's samplers.
 * @param {WebGL2RenderingContext} gl
 * @param {object} manifest - the bake's manifest (example_side, noise, colour_table, colormap).
 * @param {object} inputs - { examples: Float32Array[] (k, each side², row 0 first),
 *   colormap: Float32Array (the folded map's linear RGB, (ry, rx, 3) row-major),
 *   mean: ē per example, float64 (optional: summed from the examples without it) }.
 * @returns {{ moments, covariance, table, levels, mean, rebuildTable(texels), px }}
 */
export function gpuBuild(gl, manifest, { examples, colormap, mean = null }) {
  const px = passes(gl);
  const pyr = pyramidsOf(px, manifest, examples, mean);
  const builder = tableBuilderOf(px, manifest);
  return withSamplers(gl, pyr, builder.build(colormap), builder, px);
}

/** The manifest's pyramids of the examples (gpuBuild, loadGpuBuild and the WebGPU build read the manifest alike). */
export const pyramidsOf = (px, manifest, examples, mean = null) => buildPyramids(px, examples,
  { side: manifest.example_side, form: manifest.noise.moment_form, sharpen: manifest.noise.sharpened, mean });
/** The manifest's colour table builder (its weights made here unless given: gpu-weights.js's tableWeights). */
export const tableBuilderOf = (px, manifest, weights) => colourTableBuilder(px, manifest.colour_table, manifest.colormap.resolution, weights);

// The built textures with the manifest's samplers, and the table's rebuild.
function withSamplers(gl, pyr, table, builder, px) {
  sampler(gl, pyr.moments, gl.LINEAR_MIPMAP_LINEAR, gl.REPEAT);
  if (pyr.covariance) sampler(gl, pyr.covariance, gl.LINEAR_MIPMAP_LINEAR, gl.REPEAT);
  sampler(gl, table, gl.LINEAR, gl.CLAMP_TO_EDGE);
  return { ...pyr, table, rebuildTable: (texels) => builder.build(texels), px };
}

// 2^(e − 25) for each float16 exponent field e (subnormals, e = 0, as 2^-24): a value is
// then (m + 1024) or m (subnormal) times it, exact in float32; 2 ** x per texel was most of the
// conversion (196,608 values for a 256² map).
const HALF_SCALE = Float32Array.from({ length: 32 }, (_, e) => 2 ** ((e || 1) - 25));

/** float16 bits -> float32 values. */
export function halfToFloat(bits) {
  const out = new Float32Array(bits.length);
  for (let i = 0; i < bits.length; i++) {
    const h = bits[i], e = (h >> 10) & 31, m = h & 1023, v = e === 31 ? (m ? NaN : Infinity) : (e ? m + 1024 : m) * HALF_SCALE[e];
    out[i] = h & 0x8000 ? -v : v;
  }
  return out;
}

/**
 * One example of a GPU-build bake from its file's inflated bytes (micropatterns-bin.js's
 * inflated: shuffle-zlib's two byte planes, else little-endian uint16): undo the gradient
 * predictor (micropatterns.export.gpu_inputs), then x = lo + q (hi - lo) / (2^bits - 1) in
 * float64, stored as float32. The residual is read from the planes here, not from an
 * interleaved copy: that unshuffle was a second loop over the 1024² texels on the first frame.
 * @param {Uint8Array} bytes - the file's bytes after inflating.
 * @param {object} entry - its entry in manifest.gpu_build.examples (shape, compression, bits, lo, hi).
 * @returns {{ values: Float32Array, mean: number }} mean: ē, Python's float64 mean of the
 *   decoded values, as lo + step Σq / N (Σq of integer codes is exact in float64), summed in
 *   the decoding loop so that no later loop reads the 1024² values again.
 */
export function decodeExample(bytes, entry) {
  const [h, w] = entry.shape, n = w * h, q = new Uint16Array(n), x = new Float32Array(n);
  if (bytes.length !== 2 * n) throw new Error(`example ${entry.bin} has ${bytes.length} bytes, not 2 x ${w}x${h}`);
  // Byte 0 (low) and byte 1 of texel t: planes at t and n + t; interleaved at 2t and 2t + 1.
  const planes = entry.compression === 'shuffle-zlib', stride = planes ? 1 : 2, high = planes ? n : 1;
  let sum = 0;
  const step = (entry.hi - entry.lo) / (2 ** entry.bits - 1), lo = entry.lo;
  // left and up-left ride along the row, so the loop reads q only above (a hot path at load:
  // 2 × 1024² texels for camo).
  for (let j = 0, at = 0; j < h; j++) {
    let left = 0, diag = 0;
    for (let i = 0; i < w; i++, at++) {
      const b = at * stride, r = bytes[b] | (bytes[b + high] << 8);
      const up = j ? q[at - w] : 0, v = (r + left + up - diag) & 0xffff;
      q[at] = v;
      x[at] = lo + v * step;
      sum += v;
      left = v;
      diag = up;
    }
  }
  return { values: x, mean: lo + step * (sum / n) };
}

/**
 * Fetch a GPU-build bake's inputs (manifest.gpu_build) and build its textures.
 * @param {WebGL2RenderingContext} gl
 * @param {object} manifest
 * @param {function(string): Promise<ArrayBuffer>} get - a file of the bake by its path beside the manifest.
 */
export async function loadGpuBuild(gl, manifest, get) {
  const px = passes(gl), all = [...TABLE_PASSES, ...PYRAMID_PASSES];
  // The programs compile in the GPU process while this thread fetches and decodes.
  px.prepare(all);
  // Every file is asked for at once; the map (small) comes in first. The table depends only
  // on the map (and its weights) and the pyramids only on the examples, so each's passes are
  // issued as soon as its inputs are in, whichever comes first, and the GPU process draws
  // them while this thread decodes the rest (on llvmpipe the table is most of the build).
  const { colormap, examples } = gpuInputs(manifest, get);
  // The table's weights (JavaScript) are made while the files download. Not in a worker: on
  // this project's 2 cores a module worker brought green's first frame in later, camo's not
  // sooner above the noise (docs/engine.md, "The table's weights off the page's thread").
  const weights = tableWeights(manifest.colour_table, manifest.colormap.resolution);
  // Every program's status is asked once, before the first draw, so that no later call waits
  // on the GPU process's queue (the other build's passes).
  let checked = false;
  const issue = (draw) => (inputs) => {
    if (!checked) all.forEach((source) => px.program(source));
    checked = true;
    const out = draw(inputs);
    gl.flush();
    return out;
  };
  const tableBuilt = colormap.then(issue((map) => {
    const builder = tableBuilderOf(px, manifest, weights);
    return { builder, table: builder.build(map) };
  }));
  const pyrBuilt = examples.then(issue(({ values, mean }) => pyramidsOf(px, manifest, values, mean)));
  const [{ builder, table }, pyr] = await Promise.all([tableBuilt, pyrBuilt]);
  return withSamplers(gl, pyr, table, builder, px);
}

/**
 * A GPU-build bake's inputs (manifest.gpu_build), every file asked for at once: the map (small)
 * comes in first. The table depends only on it and the pyramids only on the examples, so a
 * build issues the table's passes as soon as the map is in and the GPU draws them while this
 * thread inflates and decodes the examples (on llvmpipe the table is most of the build; drawn
 * after the examples, nothing overlapped it).
 * @returns {{ colormap: Promise<Float32Array>, examples: Promise<{ values: Float32Array[], mean: number[] }>}}
 *   the map, and the examples with ē of each (gpuBuild's examples and mean).
 */
export function gpuInputs(manifest, get) {
  const block = manifest.gpu_build;
  if (!block) throw new Error('this bake holds its textures: load its files, not a GPU build');
  const colormap = get(block.colormap.bin).then((b) => texels(b, block.colormap)).then(halfToFloat);
  const examples = Promise.all(block.examples.map(async (entry) => decodeExample(await inflated(await get(entry.bin), entry), entry)))
    .then((decoded) => ({ values: decoded.map((d) => d.values), mean: decoded.map((d) => d.mean) }));
  return { colormap, examples };
}

/**
 * A GPU-build bake's textures as texels, built in a WebGL2 context of their own and read back:
 * for renderers that upload texels themselves (three.js's WebGLRenderer; its WebGPURenderer
 * builds on its own device with gpu-build-webgpu.js).
 * @returns {Promise<{ moments: Float32Array[], covariance: Float32Array[]|null, table: Float32Array }>}
 *   moments and table RGBA, covariance one channel, level 0 first, rows in file order.
 */
export async function buildTexels(manifest, get) {
  const canvas = typeof OffscreenCanvas === 'undefined' ? document.createElement('canvas') : new OffscreenCanvas(1, 1);
  const gl = canvas.getContext('webgl2');
  if (!gl) throw new Error('the GPU build needs WebGL2: use a bake with its textures (micropatterns bake --web)');
  try {
    const built = await loadGpuBuild(gl, manifest, get);
    const side = manifest.example_side, [w, h] = manifest.colour_table.atlas_size;
    const levels = (tex, red) => Array.from({ length: built.levels }, (_, l) => {
      const rgba = built.px.read(tex, l, side >> l, side >> l);
      return red ? rgba.filter((_, i) => i % 4 === 0) : rgba;
    });
    return { moments: levels(built.moments, false), covariance: built.covariance && levels(built.covariance, true),
             table: built.px.read(built.table, 0, w, h) };
  } finally {
    gl.getExtension('WEBGL_lose_context')?.loseContext();
  }
}
