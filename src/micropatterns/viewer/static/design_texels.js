// micropatterns viewer: a design's colour map as texels, in the page, so that a colour edit is
// drawn without the server (live_table.js builds its colour table on the GPU). A port of
// micropatterns.design.build.design_colormap for gradient stops and key grids (a phasor map
// stays the server's); tests/viewer/test_design_live.py checks it against Python on random
// designs, so the two cannot drift.

/** "#rrggbb" -> linear RGB (micropatterns.core.colormap.parse_colour, IEC 61966-2-1 decoding). @param {string} hex */
export function linear(hex) {
  return [1, 3, 5].map((i) => {
    const c = parseInt(hex.slice(i, i + 2), 16) / 255;
    return c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4;
  });
}

// Colormap.from_palette: stops interpolated in linear light (np.interp, held past the ends),
// or piecewise constant (each texel takes the last stop at or before it).
function stopsTexels(cm, res) {
  const pos = cm.stops.map(([p]) => p), cols = cm.stops.map(([, c]) => linear(c));
  const out = new Float64Array(res * 3);
  for (let i = 0; i < res; i++) {
    const x = (i + 0.5) / res;
    let k = 0;
    while (k + 1 < pos.length && pos[k + 1] <= x) k++;
    let c = cols[k];
    if (cm.smooth && x > pos[0] && k + 1 < pos.length) {
      const t = (x - pos[k]) / (pos[k + 1] - pos[k]);
      c = c.map((v, j) => v + t * (cols[k + 1][j] - v));
    }
    out.set(c, 3 * i);
  }
  return out;
}

// keys_texels: the keys bilinear in linear light, then each dab blended over in order
// (weight 1 inside 0.7 r, falling linearly to 0 at r).
function keysTexels(cm) {
  const grid = cm.keys.map((row) => row.map(linear));
  const res = cm.resolution, ky = grid.length, kx = grid[0].length;
  const tap = (t, n) => { const x = t * (n - 1), i = Math.min(Math.floor(x), n - 2); return [i, x - i]; };
  const out = new Float64Array(res * res * 3);
  const xs = Array.from({ length: res }, (_, i) => tap((i + 0.5) / res, kx));
  for (let j = 0; j < res; j++) {
    const ty = (j + 0.5) / res, [y0, fy] = tap(ty, ky), g0 = grid[y0], g1 = grid[y0 + 1];
    for (let i = 0; i < res; i++) {
      const [x0, fx] = xs[i], at = 3 * (j * res + i);
      for (let a = 0; a < 3; a++) {   // Python's order: along x first, then y
        const lo = g0[x0][a] * (1 - fx) + g0[x0 + 1][a] * fx, hi = g1[x0][a] * (1 - fx) + g1[x0 + 1][a] * fx;
        out[at + a] = lo * (1 - fy) + hi * fy;
      }
    }
  }
  // Dab by dab over the texels of its square only (its weight is 0 outside): each texel still
  // takes the dabs in order, so the texels are the same; a brush edit took 34 ms on a quiet
  // machine walking every dab at every texel.
  const span = (c, r) => [Math.max(0, Math.floor((c - r) * res - 0.5)), Math.min(res - 1, Math.ceil((c + r) * res - 0.5))];
  for (const [x, y, r, hex] of cm.paint) {
    const col = linear(hex), [i0, i1] = span(x, r), [j0, j1] = span(y, r);
    for (let j = j0; j <= j1; j++) {
      const ty = (j + 0.5) / res;
      if (Math.abs(ty - y) >= r) continue;
      for (let i = i0; i <= i1; i++) {
        const tx = (i + 0.5) / res;
        if (Math.abs(tx - x) >= r) continue;
        const w = Math.min(1, Math.max(0, (r - Math.hypot(tx - x, ty - y)) / (0.3 * r)));
        const at = 3 * (j * res + i);
        if (w > 0) for (let a = 0; a < 3; a++) out[at + a] = out[at + a] * (1 - w) + col[a] * w;
      }
    }
  }
  return out;
}

/**
 * The texels of a design's colour map, (ry, rx, 3) linear RGB row-major, or null where only
 * the server makes them (a phasor profile).
 * @param {object} cm - the design's colormap block
 * @param {number[]} resolution - the map's texels per axis, x first (the manifest's colormap.resolution)
 * @returns {Float64Array|null}
 */
export function designTexels(cm, resolution) {
  if (cm.stops) return stopsTexels(cm, resolution[0]);
  if (cm.keys) return keysTexels(cm);
  return null;
}
