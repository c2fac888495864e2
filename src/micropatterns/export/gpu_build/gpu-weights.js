// gpu-weights.js — the colour table's blur weights (gpu-table.js's passes read them), as the
// passes' float32 layouts. Pure JavaScript, no WebGL.
//
// Each copy is the exact Gaussian blur of the clamped piecewise-linear map (colorfilter's
// blur_matrix, through Ψ(z) = zΦ(z) + φ(z)). The weights are computed in float64 with the same
// formula as Python: an error in Ψ is multiplied by σ / h in the second difference, which
// float32 in a shader would not survive. Each row keeps only its weights from the first to the
// last above BAND (the blurs' iterations: see BAND).
//
// Why plain loops over typed arrays and no callback a row: these weights are on the first
// frame of a --gpu-build bake, in code run once per page, cold. Written as a callback and a
// weight(n) closure per row they took 83 ms (camo) and 188 ms (green) on node's first call,
// against 13 and 38 ms once warm; the JIT's cold tiers are what the closures cost. Then Φ by
// Marsaglia's series (up to ~100 iterations a value, interpreted) and Ψ three times a t: 44–95
// ms (camo) and 117–208 ms (green) on node's first call at a load of 5, against 7–15 and 35–61
// ms with Cody's erfc, Ψ once per t of one parity (half of them by symmetry) and a 2D map's
// two equal ladders made once (docs/engine.md, "The table's cold weights").

/**
 * Weights below this are left out of a row's sum (rows sum to 1). The blurs' iterations are
 * what the table costs on the GPU (camo: 6.10 M of the x blur at 1e-9, 5.25 M at 1e-6, 4.89 M
 * at 1e-5, 4.32 M at 1e-4; the y blur 2.06, 1.77, 1.65, 1.46 M), against the table's error
 * from Python's, the worst preset's (tests/export/test_gpu_build.py, llvmpipe): 143.8 dB at
 * 1e-9, 115.7 at 1e-6, 94.3 at 1e-5 (rgb), the bar being 60 dB. The tails left out at 1e-6
 * are at most 7e-6 (camo) and 3e-5 (green: σ up to 256 texels) of a row's sum. Camo's table
 * took 85 ms at 1e-6, 1e-5 and 1e-4 against 111 ms at 1e-9 (medians of 10 builds, one WebGL2
 * context, llvmpipe, a load of 17; at a load of 7 the four were not apart; docs/engine.md,
 * "The table's cold weights"): 1e-6 keeps 56 dB above the bar for 14 % fewer iterations, and
 * 1e-5 adds only 7 % fewer for 21 dB less.
 */
const BAND = 1e-6;
const INV_SQRT_2PI = 0.39894228040143267794;
const INV_SQRT_PI = 0.56418958354775628695;

// W. J. Cody's rational approximations of erf and erfc (Math. Comp. 23(107), 1969; netlib
// specfun's CALERF, as many libms): relative error below 1e-16 in float64, a fixed cost (no
// series run to convergence: Marsaglia's, here before, ran up to ~100 iterations a value, in
// the interpreter on a cold first call). Horner's rule written out: no loop, no array reads.

// erfc(y) exp(y^2) for y > 0.46875 (Cody's two outer ranges: to 4, then in 1/y^2).
function erfcScaled(y) {
  if (y <= 4) {
    const num = ((((((((2.15311535474403846e-8 * y + 5.64188496988670089e-1) * y + 8.88314979438837594e00) * y
      + 6.61191906371416295e01) * y + 2.98635138197400131e02) * y + 8.81952221241769090e02) * y
      + 1.71204761263407058e03) * y + 2.05107837782607147e03) * y + 1.23033935479799725e03);
    const den = ((((((((y + 1.57449261107098347e01) * y + 1.17693950891312499e02) * y + 5.37181101862009858e02) * y
      + 1.62138957456669019e03) * y + 3.29079923573345963e03) * y + 4.36261909014324716e03) * y
      + 3.43936767414372164e03) * y + 1.23033935480374942e03);
    return num / den;
  }
  const v = 1 / (y * y);
  const num = (((((1.63153871373020978e-2 * v + 3.05326634961232344e-1) * v + 3.60344899949804439e-1) * v
    + 1.25781726111229246e-1) * v + 1.60837851487422766e-2) * v + 6.58749161529837803e-4);
  const den = (((((v + 2.56852019228982242e00) * v + 1.87295284992346725e00) * v + 5.27905102951428412e-1) * v
    + 6.05183413124413191e-2) * v + 2.33520497626869185e-3);
  return (INV_SQRT_PI - v * num / den) / y;
}

// erf(y) for |y| <= 0.46875.
function erfSmall(y) {
  const v = y * y;
  const num = ((((1.85777706184603153e-1 * v + 3.16112374387056560e00) * v + 1.13864154151050156e02) * v
    + 3.77485237685302021e02) * v + 3.20937758913846947e03);
  const den = ((((v + 2.36012909523441209e01) * v + 2.44024637934444173e02) * v + 1.28261652607737228e03) * v
    + 2.84423683343917062e03);
  return y * num / den;
}

/** Φ(x), the standard normal's distribution function (Cody's erfc): absolute error ~1e-16. */
export function ndtr(x) {
  const y = Math.abs(x) * Math.SQRT1_2;
  if (y <= 0.46875) return 0.5 + 0.5 * erfSmall(x * Math.SQRT1_2);
  const tail = 0.5 * Math.exp(-0.5 * x * x) * erfcScaled(y);
  return x < 0 ? tail : 1 - tail;
}

/**
 * Ψ(z) = z Φ(z) + φ(z) (E[ReLU(Z + z)], Z standard normal). For z < 0 both terms carry
 * exp(-z^2 / 2), so one exp serves them; for z > 0, Ψ(z) = z + Ψ(-z) (both positive: nothing
 * cancels). Past ±8.5, 0 or z: Φ(-8.5) = 9.5e-18 is below a double's resolution of Ψ's terms.
 */
export function psi(z) {
  if (z < -8.5) return 0;
  if (z > 8.5) return z;
  const a = Math.abs(z), y = a * Math.SQRT1_2;
  if (y <= 0.46875) return z * ndtr(z) + INV_SQRT_2PI * Math.exp(-0.5 * z * z);   // (ndtr's own central range)
  const m = Math.exp(-0.5 * z * z) * (INV_SQRT_2PI - 0.5 * a * erfcScaled(y));   // Ψ(-a)
  return z < 0 ? m : z + m;
}

/**
 * One axis's weights into the blur's layout (four atlas rows a texel): atlas row r's weight of
 * map texel n goes to weights[(r >> 2) * 4 nIn + (r & 3) + 4 n], and band[2 (r >> 2)],
 * band[2 (r >> 2) + 1] widen to hold the row's first and last weights above BAND (the band
 * starts empty: nIn, -1). Copies with σ = 0 are the identity.
 * @param {object} axis - manifest colour_table.axes[a] (lo, hi, sigmas, sizes, offsets).
 * @param {number} nIn - the map's texels along the axis.
 */
function axisWeights(axis, nIn, weights, band) {
  // Scratch for every copy, made once: a grid copy's Ψ at 2 nIn − r + 2 values of t.
  const values = new Float64Array(2 * nIn + 2), diff = new Float64Array(2 * nIn + 2);
  const p = new Float64Array(nIn + 2), w = new Float64Array(nIn);
  for (let c = 0; c < axis.sigmas.length; c++) {
    const sigma = axis.sigmas[c], nOut = axis.sizes[c], at = axis.offsets[c];
    if (sigma === 0 && nOut !== nIn) throw new Error(`colour table copy ${c} has σ = 0 but ${nOut} texels, not the map's ${nIn}`);
    if (sigma === 0 || nIn === 1) {   // the identity (or a one-texel map: its only weight is 1)
      for (let m = 0; m < nOut; m++) {
        const row = at + m, n = sigma === 0 ? m : 0, b = 2 * (row >> 2);
        weights[(row >> 2) * nIn * 4 + (row & 3) + 4 * n] = 1;
        band[b] = Math.min(band[b], n);
        band[b + 1] = Math.max(band[b + 1], n);
      }
    } else if (nIn % nOut === 0) gridCopy(axis, c, nIn, values, diff, weights, band);
    else directCopy(axis, c, nIn, p, w, weights, band);
  }
}

// A copy whose size divides the map's (the ladder's copies halve): μ_m − c_k = (h / 2) t for
// the integer t = (2m + 1) r − 2k − 1, so a row's z repeat along the other rows, and so do its
// interior weights, the second differences of Ψ over t (step 2): Ψ and the differences are
// computed once per t, not per row and texel. t − t0 is always even (t0 = r − 1 − 2 nIn has
// t's parity), so only those: 2 nIn − r + 2 values of Ψ at most, index j = (t − t0) / 2, and
// only half of them computed, the run being symmetric (t0 = −t1) and Ψ(z) = z + Ψ(−z).
function gridCopy(axis, c, nIn, values, diff, weights, band) {
  const sigma = axis.sigmas[c], nOut = axis.sizes[c], at = axis.offsets[c];
  const h = (axis.hi - axis.lo) / nIn, s = sigma / h, r = nIn / nOut;
  const t0 = r - 1 - 2 * nIn, len = 1 - t0, step = h / (2 * sigma), dz = h / sigma;
  const half = Math.floor(-t0 / 2);   // the last j with t <= 0
  for (let j = 0; j <= half; j++) values[j] = psi((t0 + 2 * j) * step);
  for (let j = half + 1; j < len; j++) values[j] = (t0 + 2 * j) * step + values[-t0 - j];
  // Past ±8.5 on both sides Ψ is 0 or z: the second difference is 0 (Python's is rounding
  // noise). nz0..nz1: where it is not 0; band0..band1: where it is above BAND.
  let nz0 = len, nz1 = -1, band0 = len, band1 = -1;
  for (let j = 1; j < len - 1; j++) {
    const z = (t0 + 2 * j) * step;
    const d = z - dz > 8.5 || z + dz < -8.5 ? 0 : s * (values[j + 1] - 2.0 * values[j] + values[j - 1]);
    diff[j] = d;
    if (d !== 0) { if (nz0 === len) nz0 = j; nz1 = j; }
    if (d > BAND || d < -BAND) { if (band0 === len) band0 = j; band1 = j; }
  }
  for (let m = 0; m < nOut; m++) {
    // Texel n's weight is diff[jm − n]; the edges' are the one-sided ramps of texels 0, nIn − 1.
    const jm = m * r + nIn;   // (tm − t0) / 2, tm = (2m + 1) r − 1
    const e0 = 1.0 - s * values[jm] + s * values[jm - 1];
    const e1 = s * (values[jm - (nIn - 2)] - values[jm - (nIn - 1)]);
    emitRow(diff, jm, -1, e0, e1, Math.max(1, jm - nz1), Math.min(nIn - 2, jm - nz0),
            Math.max(1, jm - band1), Math.min(nIn - 2, jm - band0), nIn, at + m, weights, band);
  }
}

// Any other copy: each row's Ψ at the texel centres -1 .. nIn (p[k + 1], z = (μ_m − c_k) / σ):
// z ± dz of texel n is texel n ∓ 1's z, so a row needs nIn + 2 values of Ψ, not 3 nIn (the
// same numbers to a few ulps of z). Only the row's reach and the edges.
function directCopy(axis, c, nIn, p, w, weights, band) {
  const sigma = axis.sigmas[c], nOut = axis.sizes[c], at = axis.offsets[c], lo = axis.lo, hi = axis.hi;
  const h = (hi - lo) / nIn, dz = h / sigma, s = sigma / h;
  // z falls by dz a texel, so a row's other texels are within 8.5 / dz + 2 of its centre.
  const reach = Math.ceil(8.5 / dz) + 2;
  for (let m = 0; m < nOut; m++) {
    const centre = Math.round((m + 0.5) * nIn / nOut - 0.5), mu = lo + (m + 0.5) * (hi - lo) / nOut;
    const n0 = Math.max(1, centre - reach), n1 = Math.min(nIn - 2, centre + reach);
    for (let k = n0 - 1; k <= n1 + 1; k++) p[k + 1] = psi((mu - (lo + (k + 0.5) * h)) / sigma);
    p[1] = psi((mu - (lo + 0.5 * h)) / sigma);
    p[2] = psi((mu - (lo + 1.5 * h)) / sigma);
    p[nIn - 1] = psi((mu - (lo + (nIn - 1.5) * h)) / sigma);
    p[nIn] = psi((mu - (lo + (nIn - 0.5) * h)) / sigma);
    for (let n = n0; n <= n1; n++) {
      const zn = (mu - (lo + (n + 0.5) * h)) / sigma;
      w[n] = zn - dz > 8.5 || zn + dz < -8.5 ? 0 : s * (p[n] - 2.0 * p[n + 1] + p[n + 2]);
    }
    emitRow(w, 0, 1, 1.0 - s * p[1] + s * p[2], s * (p[nIn - 1] - p[nIn]), n0, n1, n0, n1, nIn, at + m, weights, band);
  }
}

// One atlas row's weights into the layout: interior texel n's is arr[off + stride n] for n in
// n0..n1 (0 elsewhere in 1..nIn − 2; above BAND only within s0..s1), the edges' e0, e1. Only
// the weights from the row's first to its last above BAND are written (the arrays are fresh:
// zeros need no writing).
function emitRow(arr, off, stride, e0, e1, n0, n1, s0, s1, nIn, row, weights, band) {
  const base = (row >> 2) * nIn * 4 + (row & 3), b = 2 * (row >> 2);
  let first = -1, last = -1;
  if (e0 > BAND || e0 < -BAND) first = 0;
  for (let n = s0, i = off + stride * s0; first < 0 && n <= s1; n++, i += stride) if (arr[i] > BAND || arr[i] < -BAND) first = n;
  if (first < 0 && (e1 > BAND || e1 < -BAND)) first = nIn - 1;
  if (first < 0) return;
  last = first;
  if (e1 > BAND || e1 < -BAND) last = nIn - 1;
  else for (let n = s1, i = off + stride * s1; n > first; n--, i -= stride) if (arr[i] > BAND || arr[i] < -BAND) { last = n; break; }
  const start = Math.max(first, n0), end = Math.min(last, n1);
  for (let n = start, i = off + stride * start, o = base + 4 * start; n <= end; n++, i += stride, o += 4) weights[o] = arr[i];
  if (first === 0) weights[base] = e0;
  if (last === nIn - 1) weights[base + 4 * (nIn - 1)] = e1;
  band[b] = Math.min(band[b], first);
  band[b + 1] = Math.max(band[b + 1], last);
}

const totalOf = (axis) => axis.sizes.reduce((a, b) => a + b, 0);

/**
 * The blur weights of a bake's colour table, as gpu-table.js's passes read them.
 *
 * Each axis in the blur's layout (gpu-blur.glsl): texel (n, g) of `weights` holds atlas rows
 * (along that axis) 4g..4g+3's weights of map texel n (each within its own band, 0 elsewhere;
 * past the atlas, 0), and group g's band is the union of its four: (groups, nIn) RGBA and
 * (groups) first, last. x: the atlas's columns; y (2D maps, else null): its rows.
 * @param {object} table - the manifest's colour_table block (ndim, axes).
 * @param {number[]} resolution - the folded map's texels per axis, x first.
 * @returns {{ x: { weights, band, total, groups }, y: { weights, band, total, groups } | null }}
 */
export function tableWeights(table, resolution) {
  const [ax, ay] = table.axes, x = grouped(ax, resolution[0]);
  if (table.ndim !== 2) return { x, y: null };
  // A square map's two axes usually share their ladder (every 2D preset's do): then so do
  // their weights, the same layout (the passes only read them).
  return { x, y: resolution[1] === resolution[0] && sameLadder(ax, ay) ? x : grouped(ay, resolution[1]) };
}

const same = (a, b) => a.length === b.length && a.every((v, i) => v === b[i]);
const sameLadder = (a, b) => a.lo === b.lo && a.hi === b.hi && same(a.sigmas, b.sigmas) && same(a.sizes, b.sizes) && same(a.offsets, b.offsets);

// One axis's weights by groups of four atlas rows (tableWeights).
function grouped(axis, nIn) {
  const total = totalOf(axis), groups = Math.ceil(total / 4);
  const out = { weights: new Float32Array(groups * nIn * 4), band: new Float32Array(groups * 2), total, groups };
  for (let i = 0; i < out.band.length; i += 2) { out.band[i] = nIn; out.band[i + 1] = -1; }   // empty
  axisWeights(axis, nIn, out.weights, out.band);
  return out;
}
