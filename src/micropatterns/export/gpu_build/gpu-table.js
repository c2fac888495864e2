// gpu-table.js — the pre-filtered colour table (micropatterns.core.colorfilter.ColorTable) built
// on the GPU from the folded colour map, on the σ ladder of the manifest's colour_table block.
//
// Each copy is the exact Gaussian blur of the clamped piecewise-linear map (colorfilter's
// blur_matrix, through Ψ(z) = zΦ(z) + φ(z)), separable: copy (i, j) = B_j C B_iᵀ. The blur
// weights depend only on the ladder and the map's resolution, so they are computed once, in
// float64 here, with the same formula as Python (an error in Ψ is multiplied by σ / h in the
// second difference, which float32 in a shader would not survive); the GPU does the two
// matrix products, which are what costs (a 256² map: ~10⁸ multiply-adds), and a colour edit
// reruns only those. Each row sums only where its weights exceed BAND: a row's weights sum
// to 1, so the tails below it (at most a few times 1e-8 of a colour in all, Gaussian tails
// falling off fast) change no float32 colour by more than its rounding.

import { GLSL } from './gpu-sources.js';

/** Weights below this are left out of a row's sum (rows sum to 1). */
const BAND = 1e-9;
const LOG_SQRT_2PI = 0.91893853320467274178;

/** Φ(x), Marsaglia's series (J. Stat. Soft. 11(4), 2004): absolute error ~1e-15, as scipy's ndtr. */
export function ndtr(x) {
  if (x < -8.5) return 0;   // Φ(-8.5) = 9.5e-18: below a double's resolution of Ψ's terms
  if (x > 8.5) return 1;
  const q = x * x;
  let s = x, t = 0, b = x, i = 1;
  while (s !== t) { t = s; i += 2; b *= q / i; s = t + b; }
  return 0.5 + s * Math.exp(-0.5 * q - LOG_SQRT_2PI);
}

const psi = (z) => z * ndtr(z) + Math.exp(-0.5 * z * z - LOG_SQRT_2PI);

/**
 * The rows of colorfilter.blur_matrix (nOut, nIn), row m holding E[C(X)]'s weights, X ~ N(μ_m, σ²),
 * each as each(m, first, last, weight): its weights above BAND lie in first..last (none: first
 * nIn, last -1) and weight(n) gives them, valid until the next row. No matrix is made: a row is
 * computed only within reach of its centre (the weights of a 1024-texel map's 3064 rows were
 * 3 million numbers, most of them zeros, made, scanned and copied twice).
 */
export function blurRows(nIn, lo, hi, sigma, nOut, each) {
  if (nIn === 1) {
    for (let m = 0; m < nOut; m++) each(m, 0, 0, () => 1);
    return;
  }
  const h = (hi - lo) / nIn, dz = h / sigma, s = sigma / h;
  const grid = psiGrid(nIn, lo, hi, sigma, nOut);
  // Ψ at the texel centres -1 .. nIn: z ± dz of texel n is texel n ∓ 1's z, so each row needs
  // nIn + 2 values of Ψ, not 3 nIn (the same numbers to a few ulps of z).
  const p = new Float64Array(nIn + 2), w = new Float64Array(nIn);
  // Past ±8.5 on both sides Ψ is 0 or z: the second difference is 0 (Python's is rounding
  // noise). z falls by dz a texel, so a row's other texels are within 8.5 / dz + 2 of its centre.
  const reach = Math.ceil(8.5 / dz) + 2;
  for (let m = 0; m < nOut; m++) {
    const centre = Math.round((m + 0.5) * nIn / nOut - 0.5);
    const n0 = Math.max(0, centre - reach), n1 = Math.min(nIn - 1, centre + reach);
    for (const k of [0, 1, nIn - 2, nIn - 1]) p[k + 1] = grid(m, k);
    for (let k = n0 - 1; k <= n1 + 1; k++) p[k + 1] = grid(m, k);
    for (let n = n0; n <= n1; n++) {
      const zn = grid.z(m, n);
      w[n] = zn - dz > 8.5 || zn + dz < -8.5 ? 0 : s * (p[n] - 2.0 * p[n + 1] + p[n + 2]);
    }
    // Edge texels extend to ±∞: one-sided ramps.
    const e0 = 1.0 - s * p[1] + s * p[2], e1 = s * (p[nIn - 1] - p[nIn]);
    const weight = (n) => (n === 0 ? e0 : n === nIn - 1 ? e1 : n >= n0 && n <= n1 ? w[n] : 0);
    const big = (n) => Math.abs(weight(n)) > BAND;
    // Outside the window only the edges can be non-zero.
    const lo1 = Math.max(n0, 1), hi1 = Math.min(n1, nIn - 2);
    let first = big(0) ? 0 : -1;
    for (let n = lo1; first < 0 && n <= hi1; n++) if (big(n)) first = n;
    if (first < 0 && big(nIn - 1)) first = nIn - 1;
    let last = first < 0 ? -1 : big(nIn - 1) ? nIn - 1 : first;
    if (first >= 0 && last !== nIn - 1) for (let n = hi1; n > first; n--) if (big(n)) { last = n; break; }
    each(m, first < 0 ? nIn : first, last, weight);
  }
}

// Ψ(z) of output texel m and input texel k, z = (μ_m − c_k) / σ. Where nOut divides nIn (the
// ladder's copies halve), μ_m − c_k = (h / 2) t for the integer t = (2m + 1) r − 2k − 1: a row's
// z repeat along the other rows, so Ψ is computed once per t (about 4 nIn values for the copy,
// not nOut (nIn + 2)).
function psiGrid(nIn, lo, hi, sigma, nOut) {
  const h = (hi - lo) / nIn;
  const direct = (m, k) => (lo + (m + 0.5) * (hi - lo) / nOut - (lo + (k + 0.5) * h)) / sigma;
  if (nIn % nOut !== 0) {
    const f = (m, k) => psi(direct(m, k));
    f.z = direct;
    return f;
  }
  const r = nIn / nOut, t0 = r - 2 * nIn - 1, step = h / (2 * sigma);
  const values = Float64Array.from({ length: (2 * nOut - 1) * r + 2 - t0 }, (_, i) => psi((t0 + i) * step));
  const t = (m, k) => (2 * m + 1) * r - 2 * k - 1;
  const f = (m, k) => values[t(m, k) - t0];
  f.z = (m, k) => t(m, k) * step;
  return f;
}

/**
 * Every atlas texel's row of weights along one value axis, in atlas order, as
 * each(r, first, last, weight) (blurRows; the σ = 0 copy is the identity).
 * @param {object} axis - manifest colour_table.axes[a] (lo, hi, sigmas, sizes, offsets).
 * @param {number} nIn - the map's texels along the axis.
 */
export function axisRows(axis, nIn, each) {
  axis.sigmas.forEach((sigma, c) => {
    const n = axis.sizes[c], at = axis.offsets[c];
    if (sigma !== 0) {
      blurRows(nIn, axis.lo, axis.hi, sigma, n, (m, first, last, weight) => each(at + m, first, last, weight));
      return;
    }
    if (n !== nIn) throw new Error(`colour table copy ${c} has σ = 0 but ${n} texels, not the map's ${nIn}`);
    for (let r = 0; r < n; r++) each(at + r, r, r, () => 1);
  });
}

// The passes (gpu-blur-y.frag, gpu-blur-x.frag, gpu-unpack.frag): the y blur of a 2D map, the
// x blur into three planes of four atlas columns, the planes into the atlas.
const { 'blur-y': BLUR_Y, 'blur-x': BLUR_X, unpack: UNPACK } = GLSL;

/** The table's programs: the y blur, the x blur, the planes into the atlas. */
export const TABLE_PASSES = [BLUR_Y, BLUR_X, UNPACK];

/**
 * BLUR_Y's weights: row r of the atlas's texels along y as RGBA texels of four map texels each
 * (nIn padded to a multiple of 4; 0 outside the row's band), and its band: (total, ceil(nIn / 4))
 * RGBA and (total) first, last.
 */
function yWeights(axis, nIn) {
  const wide = Math.ceil(nIn / 4) * 4, total = axis.sizes.reduce((a, b) => a + b, 0);
  const weights = new Float32Array(total * wide), band = new Float32Array(total * 2);
  axisRows(axis, nIn, (r, first, last, weight) => {
    for (let n = first; n <= last; n++) weights[r * wide + n] = weight(n);
    band[2 * r] = first;
    band[2 * r + 1] = last;
  });
  return { weights, band, total };
}

/**
 * BLUR_X's weights: texel (n, g) holds atlas texels 4g..4g+3's weights of map texel n (each
 * within its own band, 0 elsewhere; past the atlas, 0), and group g's band is the union of its
 * four: (ceil(total / 4), nIn) RGBA and (ceil(total / 4)) first, last.
 */
function xWeights(axis, nIn) {
  const total = axis.sizes.reduce((a, b) => a + b, 0), groups = Math.ceil(total / 4);
  const weights = new Float32Array(groups * nIn * 4), band = new Float32Array(groups * 2);
  for (let g = 0; g < groups; g++) { band[2 * g] = nIn; band[2 * g + 1] = -1; }
  axisRows(axis, nIn, (r, first, last, weight) => {
    const g = r >> 2;
    for (let n = first; n <= last; n++) weights[(g * nIn + n) * 4 + (r & 3)] = weight(n);
    if (last >= first) {
      band[2 * g] = Math.min(band[2 * g], first);
      band[2 * g + 1] = Math.max(band[2 * g + 1], last);
    }
  });
  return { weights, band, total, groups };
}

/**
 * A builder of one bake's colour table: the weights are made and uploaded once; build(texels)
 * runs the GPU passes for a map of the same resolution (a colour edit) into the same texture.
 * @param {object} px - passes(gl) (gpu-passes.js) or webgpuPasses(device, wgsl) (gpu-passes-webgpu.js).
 * @param {object} table - the manifest's colour_table block (ndim, atlas_size, axes).
 * @param {number[]} resolution - the folded map's texels per axis, x first (manifest colormap.resolution).
 * @returns {{ texture, width, height, build(texels), dispose() }} texels: Float32Array of the map's
 *   linear RGB, (ry, rx, 3) row-major (1D: (rx, 3)); texture: RGBA32F (RGBA16F without filterable
 *   float32); dispose() deletes the builder's textures, the table's included.
 */
export function colourTableBuilder(px, table, resolution) {
  const { formats: gl } = px;   // WebGL2's format names (gpu-passes.js; WebGPU's: gpu-passes-webgpu.js)
  const rx = resolution[0], ry = table.ndim === 2 ? resolution[1] : 1;
  const [width, height] = table.atlas_size;
  const gx = xWeights(table.axes[0], rx), wy = table.axes[1] && yWeights(table.axes[1], ry);
  if (gx.total !== width || (wy?.total ?? 1) !== height) {
    throw new Error(`colour table atlas ${width}x${height} does not match its axes' copies`);
  }
  const x = { weights: px.texture(gl.RGBA32F, rx, gx.groups, { data: gx.weights }),
              band: px.texture(gl.RG32F, 1, gx.groups, { data: gx.band }) };
  const y = wy && { weights: px.texture(gl.RGBA32F, Math.ceil(ry / 4), height, { data: wy.weights }),
                    band: px.texture(gl.RG32F, 1, height, { data: wy.band }) };
  // The map is only read (texelFetch): RGB32F takes the texels as they come, no RGBA copy.
  const map = px.texture(gl.RGB32F, rx, ry);
  const along = y && px.texture(gl.RGBA32F, rx, height);
  const planes = [0, 1, 2].map(() => px.texture(gl.RGBA32F, gx.groups, height));
  const texture = px.texture(px.linear32 ? gl.RGBA32F : gl.RGBA16F, width, height);

  function build(texels) {
    if (texels.length !== rx * ry * 3) throw new Error(`colour map has ${texels.length / 3} texels, not ${rx}x${ry}`);
    px.upload(map, gl.RGB32F, rx, ry, texels);
    let src = map;
    if (y) {   // 2D: the y blur of every y copy first (Python's order), then the x blur
      px.draw(BLUR_Y, [along], { w: rx, h: height, inputs: { src: map, ...y } });
      src = along;
    }
    px.draw(BLUR_X, planes, { w: gx.groups, h: height, inputs: { src, ...x } });
    const [red, green, blue] = planes;
    px.draw(UNPACK, [texture], { w: width, h: height, inputs: { red, green, blue } });
    return texture;
  }
  function dispose() {
    for (const t of [map, along, texture, ...planes, x.weights, x.band, y?.weights, y?.band]) if (t) px.remove(t);
  }
  return { texture, width, height, build, dispose };
}
