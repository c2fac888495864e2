// gpu-inputs.js — a GPU-build bake's inputs (manifest.gpu_build: the field's examples and the
// folded colour map), fetched and decoded into what gpu-build.js's passes take. A module of
// its own, importing only micropatterns-bin.js, so that a page can start the downloads and
// their decoding (the page's thread's part of the first frame) while gpu-build.js and the
// modules it imports are still loading: the example page imports it beside micropatterns-bin.js.

import { inflated, texels } from './micropatterns-bin.js';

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
