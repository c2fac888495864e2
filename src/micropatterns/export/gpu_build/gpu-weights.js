// gpu-weights.js — the colour table's blur weights (gpu-table.js's passes read them), as the
// passes' float32 layouts. Pure JavaScript, no WebGL.
//
// Each copy is the exact Gaussian blur of the clamped piecewise-linear map (colorfilter's
// blur_matrix, through Ψ(z) = zΦ(z) + φ(z)). The weights are computed in float64 with the same
// formula as Python: an error in Ψ is multiplied by σ / h in the second difference, which
// float32 in a shader would not survive. Each row keeps only the weights above BAND: a row's
// weights sum to 1, so the tails below it (at most a few times 1e-8 of a colour in all,
// Gaussian tails falling off fast) change no float32 colour by more than its rounding.
//
// Why plain loops over typed arrays and no callback a row: these weights are on the first
// frame of a --gpu-build bake, in code run once per page, cold. Written as a callback and a
// weight(n) closure per row they took 83 ms (camo) and 188 ms (green) on node's first call,
// against 13 and 38 ms once warm; the JIT's cold tiers are what the closures cost.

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

function psi(z) {
  return z * ndtr(z) + Math.exp(-0.5 * z * z - LOG_SQRT_2PI);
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
  const p = new Float64Array(nIn + 2), w = new Float64Array(nIn);
  for (let c = 0; c < axis.sigmas.length; c++) {
    const sigma = axis.sigmas[c], nOut = axis.sizes[c], at = axis.offsets[c];
    if (sigma === 0 && nOut !== nIn) throw new Error(`colour table copy ${c} has σ = 0 but ${nOut} texels, not the map's ${nIn}`);
    const lo = axis.lo, hi = axis.hi, h = (hi - lo) / nIn, dz = h / sigma, s = sigma / h;
    // Where nOut divides nIn (the ladder's copies halve), μ_m − c_k = (h / 2) t for the integer
    // t = (2m + 1) r − 2k − 1: a row's z repeat along the other rows, so Ψ is computed once per
    // t (about 4 nIn values for the copy, not nOut (nIn + 2)).
    const grid = sigma !== 0 && nIn > 1 && nIn % nOut === 0;
    const r = nIn / nOut, t0 = r - 2 * nIn - 1, step = h / (2 * sigma);
    let values = null;
    if (grid) {
      values = new Float64Array((2 * nOut - 1) * r + 2 - t0);
      for (let i = 0; i < values.length; i++) values[i] = psi((t0 + i) * step);
    }
    // Past ±8.5 on both sides Ψ is 0 or z: the second difference is 0 (Python's is rounding
    // noise). z falls by dz a texel, so a row's other texels are within 8.5 / dz + 2 of its centre.
    const reach = Math.ceil(8.5 / dz) + 2;
    for (let m = 0; m < nOut; m++) {
      const row = at + m, base = (row >> 2) * nIn * 4 + (row & 3), b = 2 * (row >> 2);
      if (sigma === 0 || nIn === 1) {   // the identity (or a one-texel map: its only weight is 1)
        const n = sigma === 0 ? m : 0;
        weights[base + 4 * n] = 1;
        band[b] = Math.min(band[b], n);
        band[b + 1] = Math.max(band[b + 1], n);
        continue;
      }
      const centre = Math.round((m + 0.5) * nIn / nOut - 0.5);
      const n0 = Math.max(0, centre - reach), n1 = Math.min(nIn - 1, centre + reach);
      // Ψ at the texel centres -1 .. nIn (p[k + 1], z of output texel m and input texel k, z =
      // (μ_m − c_k) / σ): z ± dz of texel n is texel n ∓ 1's z, so a row needs nIn + 2 values
      // of Ψ, not 3 nIn (the same numbers to a few ulps of z). Only the window and the edges.
      const tm = (2 * m + 1) * r - 1, mu = lo + (m + 0.5) * (hi - lo) / nOut;
      if (grid) {
        for (let k = n0 - 1; k <= n1 + 1; k++) p[k + 1] = values[tm - 2 * k - t0];
        p[1] = values[tm - t0];
        p[2] = values[tm - 2 - t0];
        p[nIn - 1] = values[tm - 2 * (nIn - 2) - t0];
        p[nIn] = values[tm - 2 * (nIn - 1) - t0];
      } else {
        for (let k = n0 - 1; k <= n1 + 1; k++) p[k + 1] = psi((mu - (lo + (k + 0.5) * h)) / sigma);
        p[1] = psi((mu - (lo + 0.5 * h)) / sigma);
        p[2] = psi((mu - (lo + 1.5 * h)) / sigma);
        p[nIn - 1] = psi((mu - (lo + (nIn - 1.5) * h)) / sigma);
        p[nIn] = psi((mu - (lo + (nIn - 0.5) * h)) / sigma);
      }
      for (let n = n0; n <= n1; n++) {
        const zn = grid ? (tm - 2 * n) * step : (mu - (lo + (n + 0.5) * h)) / sigma;
        w[n] = zn - dz > 8.5 || zn + dz < -8.5 ? 0 : s * (p[n] - 2.0 * p[n + 1] + p[n + 2]);
      }
      // Edge texels extend to ±∞: one-sided ramps.
      const e0 = 1.0 - s * p[1] + s * p[2], e1 = s * (p[nIn - 1] - p[nIn]);
      w[0] = e0;
      w[nIn - 1] = e1;
      // The band: outside the window only the edges can be non-zero.
      const lo1 = Math.max(n0, 1), hi1 = Math.min(n1, nIn - 2);
      let first = -1, last = -1;
      if (Math.abs(e0) > BAND) first = 0;
      for (let n = lo1; first < 0 && n <= hi1; n++) if (Math.abs(w[n]) > BAND) first = n;
      if (first < 0 && Math.abs(e1) > BAND) first = nIn - 1;
      if (first >= 0) {
        last = first;
        if (Math.abs(e1) > BAND) last = nIn - 1;
        else for (let n = hi1; n > first; n--) if (Math.abs(w[n]) > BAND) { last = n; break; }
        // Only the window and the edges (w holds other rows' weights elsewhere, 0 in this row;
        // the arrays are fresh, so zeros need no writing).
        for (let n = Math.max(first, n0), end = Math.min(last, n1); n <= end; n++) weights[base + 4 * n] = w[n];
        weights[base + 4 * first] = w[first];
        weights[base + 4 * last] = w[last];
        band[b] = Math.min(band[b], first);
        band[b + 1] = Math.max(band[b + 1], last);
      }
    }
  }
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
  const x = grouped(table.axes[0], resolution[0]);
  return { x, y: table.ndim === 2 ? grouped(table.axes[1], resolution[1]) : null };
}

// One axis's weights by groups of four atlas rows (tableWeights).
function grouped(axis, nIn) {
  const total = totalOf(axis), groups = Math.ceil(total / 4);
  const out = { weights: new Float32Array(groups * nIn * 4), band: new Float32Array(groups * 2), total, groups };
  for (let i = 0; i < out.band.length; i += 2) { out.band[i] = nIn; out.band[i + 1] = -1; }   // empty
  axisWeights(axis, nIn, out.weights, out.band);
  return out;
}
