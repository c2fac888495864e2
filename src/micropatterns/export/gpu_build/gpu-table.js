// gpu-table.js — the pre-filtered colour table (micropatterns.core.colorfilter.ColorTable) built
// on the GPU from the folded colour map, on the σ ladder of the manifest's colour_table block.
//
// Each copy is the exact Gaussian blur of the clamped piecewise-linear map, separable: copy
// (i, j) = B_j C B_iᵀ. The blur weights depend only on the ladder and the map's resolution, so
// they are computed once, in float64 on the CPU (gpu-weights.js); the GPU does the two matrix
// products, which are what costs (a 256² map: ~10⁸ multiply-adds), and a colour edit reruns
// only those.

import { HEAD } from './gpu-passes.js';
import { tableWeights } from './gpu-weights.js';

// The y blur (2D maps): along(x, m) = Σ_n W(m, n) map(x, n). The weights come four to a texel
// (RGBA32F, a row padded with zeros to a multiple of 4): 1.25 fetches a tap, not 2, which is
// what llvmpipe spends its time on. A block of four reads from the multiple of 4 at or below
// the row's first weight (the weights outside its band are 0); only a block that runs past
// the map's last texel clamps its reads (its padding, times 0, reads the last texel).
const BLUR_Y = `${HEAD}
uniform sampler2D src;
uniform sampler2D weights;
uniform sampler2D band;
out vec4 colour;
vec3 tap(ivec2 p, int n) { return texelFetch(src, ivec2(p.x, n), 0).rgb; }
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int last = textureSize(src, 0).y - 1;
  vec2 b = texelFetch(band, ivec2(0, p.y), 0).xy;
  int n = int(b.x) / 4 * 4, end = int(b.y);
  vec3 acc = vec3(0.0);
  for (; n <= end && n + 3 <= last; n += 4) {
    vec4 w = texelFetch(weights, ivec2(n / 4, p.y), 0);
    acc += w.x * tap(p, n) + w.y * tap(p, n + 1) + w.z * tap(p, n + 2) + w.w * tap(p, n + 3);
  }
  if (n <= end) {   // the row's last block past the map's edge
    vec4 w = texelFetch(weights, ivec2(n / 4, p.y), 0);
    acc += w.x * tap(p, n) + w.y * tap(p, min(n + 1, last)) + w.z * tap(p, min(n + 2, last)) + w.w * tap(p, last);
  }
  colour = vec4(acc, 1.0);
}`;

// The x blur, the costly pass (it writes the whole atlas: 760² texels for camo, most of the
// table's taps), four atlas columns 4g..4g+3 a fragment: texel (n, g) of its weights holds
// those four columns' weights of map texel n, so one weight fetch and one fetch of the source
// serve four outputs (2 fetches per 4 taps, not 5). The four outputs' R, G and B go to three
// planes (one RGBA texel: the four columns), which UNPACK turns into the RGBA atlas.
const BLUR_X = `${HEAD}
uniform sampler2D src;
uniform sampler2D weights;
uniform sampler2D band;
layout(location = 0) out vec4 red;
layout(location = 1) out vec4 green;
layout(location = 2) out vec4 blue;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec2 b = texelFetch(band, ivec2(0, p.x), 0).xy;
  vec4 r = vec4(0.0), g = vec4(0.0), bl = vec4(0.0);
  for (int n = int(b.x); n <= int(b.y); n++) {
    vec4 w = texelFetch(weights, ivec2(n, p.x), 0);
    vec3 c = texelFetch(src, ivec2(n, p.y), 0).rgb;
    r += w * c.r;
    g += w * c.g;
    bl += w * c.b;
  }
  red = r;
  green = g;
  blue = bl;
}`;

const UNPACK = `${HEAD}
uniform sampler2D red;
uniform sampler2D green;
uniform sampler2D blue;
out vec4 colour;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy), q = ivec2(p.x / 4, p.y);
  int j = p.x % 4;
  colour = vec4(texelFetch(red, q, 0)[j], texelFetch(green, q, 0)[j], texelFetch(blue, q, 0)[j], 1.0);
}`;

/** The table's programs: the y blur, the x blur, the planes into the atlas. */
export const TABLE_PASSES = [BLUR_Y, BLUR_X, UNPACK];

/**
 * A builder of one bake's colour table: the weights are made and uploaded once; build(texels)
 * runs the GPU passes for a map of the same resolution (a colour edit) into the same texture.
 * @param {object} px - passes(gl) (gpu-passes.js).
 * @param {object} table - the manifest's colour_table block (ndim, atlas_size, axes).
 * @param {number[]} resolution - the folded map's texels per axis, x first (manifest colormap.resolution).
 * @param {object} [weights] - tableWeights(table, resolution) (gpu-weights.js), when made elsewhere.
 * @returns {{ texture, width, height, build(texels), dispose() }} texels: Float32Array of the map's
 *   linear RGB, (ry, rx, 3) row-major (1D: (rx, 3)); texture: RGBA32F (RGBA16F without filterable
 *   float32); dispose() deletes the builder's textures, the table's included.
 */
export function colourTableBuilder(px, table, resolution, weights = tableWeights(table, resolution)) {
  const { gl } = px;
  const rx = resolution[0], ry = table.ndim === 2 ? resolution[1] : 1;
  const [width, height] = table.atlas_size;
  const { x: gx, y: wy } = weights;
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
    gl.bindTexture(gl.TEXTURE_2D, map);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, rx, ry, gl.RGB, gl.FLOAT, texels);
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
    for (const t of [map, along, texture, ...planes, x.weights, x.band, y?.weights, y?.band]) if (t) gl.deleteTexture(t);
  }
  return { texture, width, height, build, dispose };
}
