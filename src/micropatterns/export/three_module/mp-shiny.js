// mp-shiny.js — a shiny pattern's filtered normal and roughness in three's own lighting
// (WebGLRenderer): the `shiny` option of addTo / material, on a bake with a slope pair.
// Written by `micropatterns bake` (micropatterns.export.three) into DIR/three/; do not edit.
//
// Why the include's slope functions and not a normal map: a normal map of the slopes sparkles
// at a distance (a pixel sees many bumps, one sample) or, mipmapped, loses the highlight (the
// averaged normal is smoother than the surface). mp_filtered_slopes gives the footprint's mean
// slope and slope covariance over the colour noises' own tiles and probes (LEAN, §6.5): the mean
// is the normal, the covariance widens the GGX lobe (docs/shading.md, "GGX mapping"), and three's
// direct light sums the footprint's cells of that spread (FACET_GLSL; docs/shading.md, "The cells").
// * MeshStandardMaterial: the mean normal, and roughness = the isotropic fold of the covariance
//   from the material's own roughness (mp_filtered_roughness's mapping);
// * MeshPhysicalMaterial: the anisotropic lobe (mp_three_anisotropy: roughness, anisotropy and
//   its direction), per pixel, through three's own anisotropy code.
// The normal is in the mapping's tangent frame, the mesh's shading normal up: world, u and v
// along its two world axes; uv, along the world directions of the mesh's uv (from screen
// derivatives: no tangent attribute); triplanar, each projection's slope along its own axes,
// blended (SLOPE_GLSL).

import * as THREE from 'three';
import { binTexture } from './mp-bake.js';

/** The cells per axis of the footprint's slope spread that BRDF_GGX sums (FACET_GLSL; also
 * mp-webgpu-shiny.js's): 3 x 3 = 9 lobes per light and pixel; 1 would be the one widened lobe. */
export const SHINY_CELLS = 3;

/** The values of the shiny option: true ('filtered'), 'mean' (the filtered mean normal at the
 * base roughness: no covariance) and 'unfiltered' (the slope at the point, base roughness: the
 * surface a supersampled reference averages). */
export const SHINY = ['filtered', 'mean', 'unfiltered'];

/**
 * The slope pair's textures of a bake with one (manifest.slopes), sampled as the moments.
 * @param {URL} base - The bake directory.
 * @param {object} manifest - Its manifest.
 * @returns {Promise<{slope_moments: THREE.DataTexture, slope_covariance: THREE.DataTexture}|null>}
 */
export async function readSlopes(base, manifest) {
  if (!manifest.slopes) return null;
  const levels = (name) => Array.from({ length: manifest.levels }, (_, l) => `${name}_l${l}`);
  const [slope_moments, slope_covariance] = await Promise.all([
    binTexture(base, manifest, levels('slope_moments'), 'moments'),
    binTexture(base, manifest, levels('slope_covariance'), 'covariance'),
  ]);
  return { slope_moments, slope_covariance };
}

/**
 * The shiny option's value as one of SHINY, or null when off; refuses what cannot be drawn.
 * @param {*} shiny - The option (false/undefined: off; true: 'filtered').
 * @param {object} how - The material's options (its mapping).
 * @param {object} manifest - The bake's manifest (a slope pair needed).
 * @returns {string|null}
 */
export function shinyMode(shiny, how, manifest) {
  if (shiny === undefined || shiny === false) return null;
  const mode = shiny === true ? 'filtered' : shiny;
  if (!SHINY.includes(mode)) throw new Error(`micropatterns: shiny ${JSON.stringify(shiny)}: use true, ${SHINY.map((s) => `'${s}'`).join(', ')}`);
  if (!manifest.slopes)
    throw new Error('micropatterns: shiny needs a bake with a slope pair (e.g. --preset shiny-stone): this bake has none');
  const mappings = Object.keys(SLOPE_GLSL);   // on both renderers (mp-webgpu-shiny.js's SLOPE_WGSL)
  if (!mappings.includes(how.mapping ?? 'world'))
    throw new Error(`micropatterns: shiny with mapping ${how.mapping}: use mapping ${mappings.map((m) => `'${m}'`).join(', ')}`);
  return mode;
}

/**
 * A world axis of uvExpression's axes ('x', '-z', ...) as a vector: the tangent frame's u or v
 * (also mp-webgpu-shiny.js's).
 * @param {string} axis
 * @returns {number[]} [x, y, z]
 */
export function axisOf(axis) {
  return { x: [1, 0, 0], y: [0, 1, 0], z: [0, 0, 1] }[axis.slice(-1)].map((c) => (axis[0] === '-' ? -c : c));
}

// axisOf as a GLSL vec3.
function axisVector(axis) {
  return `vec3(${axisOf(axis).map((c) => c.toFixed(1)).join(', ')})`;
}

// The slopes of one footprint: the point's ('unfiltered') or the footprint's mean and covariance.
function slopesAt(mode, uv, dx, dy, mean, cov) {
  return mode === 'unfiltered' ? `${mean} = mp_slope_texel_estimate(${uv}, 0.0).mean;\n  ${cov} = vec3(0.0);`
    : `mp_filtered_slopes(${uv}, ${dx}, ${dy}, ${mean}, ${cov});`;
}

// Per mapping, the GLSL of mp_three_slopes(n, mean, cov, t, b): the footprint's mean slope and
// slope covariance in a tangent frame (t, b: view space, unit, about the view-space shading
// normal n), in which the normal is then N - mean.x t - mean.y b (a height's surface gradient).
// mp_three_hit and the mapping's varyings come from mp-glsl.js.
const SLOPE_GLSL = {
  // u and v along the mapping's two world axes.
  world: (mode, axes) => {
    const [u, v] = String(axes).split(',').map((s) => s.trim());
    return `void mp_three_slopes(vec3 n, out vec2 mean, out vec3 cov, out vec3 t, out vec3 b) {
  vec3 hit, dpx, dpy, px, py;
  mp_three_hit(mp_world, hit, dpx, dpy, px, py);
  ${slopesAt(mode, 'mp_three_uv(hit)', 'mp_three_uv(dpx)', 'mp_three_uv(dpy)', 'mean', 'cov')}
  t = normalize((viewMatrix * vec4(${axisVector(u)}, 0.0)).xyz);
  b = normalize((viewMatrix * vec4(${axisVector(v)}, 0.0)).xyz);
}`;
  },
  // The mesh's uv as mp-glsl.js's colour; u and v along the world directions in which the uv
  // grows (the triangle's dP/du, dP/dv, solved from the quad differences of the world position
  // and the uv: no tangent attribute), made orthonormal about n with their handedness kept.
  uv: (mode) => `void mp_three_slopes(vec3 n, out vec2 mean, out vec3 cov, out vec3 t, out vec3 b) {
  vec3 hit, dpx, dpy, px, py;
  mp_three_hit(mp_world, hit, dpx, dpy, px, py);
  vec2 ux = dFdx(mp_uv), uy = -dFdy(mp_uv);
  ${slopesAt(mode, 'mp_scale * (mp_uv + mp_uv_delta(hit - mp_world, px, py, ux, uy))',
             'mp_scale * mp_uv_delta(dpx, px, py, ux, uy)', 'mp_scale * mp_uv_delta(dpy, px, py, ux, uy)', 'mean', 'cov')}
  float det = ux.x * uy.y - ux.y * uy.x;   // (a, b) -> a ux + b uy; its inverse gives dP/du, dP/dv
  vec3 du = (uy.y * px - ux.y * py), dv = (ux.x * py - uy.x * px);
  if (abs(det) <= 1e-12 * (dot(ux, ux) + dot(uy, uy))) {   // uv degenerate here: any frame, the slope's direction is lost
    du = abs(n.x) < 0.9 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0);
    dv = cross(n, du);
    det = 1.0;
  } else {
    du = mat3(viewMatrix) * du;
    dv = mat3(viewMatrix) * dv;
  }
  t = normalize(du - n * dot(n, du)) * sign(det);
  b = dv - n * dot(n, dv) - t * dot(t, dv);
  b = normalize(b) * sign(det);
}`,
  // Each projection's slope along its two world axes (mp_triplanar_project's, in the library's
  // z-up frame), as the surface gradient of its height, blended with mp_triplanar_weights: the
  // mean sum w_i S_i, the covariance sum w_i^2 S_i C_i S_i^T (the projections' noises are
  // independent), each S_i the axes projected onto the tangent plane of n. Then expressed in a
  // frame about n (t from the heaviest projection's first axis). A projection of weight 0 is
  // skipped (no fetch; mp_filtered_slopes takes no derivative, so the branch is allowed).
  triplanar: (mode) => `void mp_three_slopes(vec3 n, out vec2 mean, out vec3 cov, out vec3 t, out vec3 b) {
  vec3 hit, dpx, dpy, px, py;
  mp_three_hit(mp_world, hit, dpx, dpy, px, py);
  vec3 p = mp_zup(hit), qx = mp_zup(dpx), qy = mp_zup(dpy);
  vec3 w = mp_triplanar_weights(mp_zup(normalize(mp_normal)));
  // The library's x, y, z in three's world, then view space: (x, y, z) -> three's (x, z, -y).
  mat3 axes = mat3(viewMatrix) * mat3(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
  vec3 s = vec3(0.0);
  mat3 c = mat3(0.0);
  int heavy = w.x >= w.y && w.x >= w.z ? 0 : (w.y >= w.z ? 1 : 2);
  t = vec3(0.0);
  for (int i = 0; i < 3; ++i) {
    vec3 a = axes[i == 0 ? 1 : 0], e = axes[i == 2 ? 1 : 2];   // mp_triplanar_project's (u, v) axes
    a -= n * dot(n, a);
    e -= n * dot(n, e);
    if (i == heavy) t = a;
    if (w[i] > 0.0) {
      vec2 m;
      vec3 k;
      ${slopesAt(mode, 'mp_scale * mp_triplanar_project(p, i)', 'mp_scale * mp_triplanar_project(qx, i)',
                 'mp_scale * mp_triplanar_project(qy, i)', 'm', 'k')}
      mat3 S = mat3(a, e, vec3(0.0));
      s += w[i] * (S * vec3(m, 0.0));
      c += (w[i] * w[i]) * (S * mat3(k.x, k.z, 0.0, k.z, k.y, 0.0, 0.0, 0.0, 0.0) * transpose(S));
    }
  }
  t = normalize(t);
  b = cross(n, t);
  mean = vec2(dot(s, t), dot(s, b));
  cov = vec3(dot(t, c * t), dot(b, c * b), dot(t, c * b));
}`,
};

// mp_cell_spread(cov, P): the footprint's slope covariance carried into the filtered normal's
// frame (to first order: P is the slope frame's axes on that frame's, over |N - mean|) and taken
// as what a pixel's box gives a locally linear slope field, a uniform spread: its half-widths
// sqrt(3 lambda) e1 and e2 along the eigen-axes (mp_ggx_anisotropic's alpha is sqrt(2 lambda)).
const SPREAD_GLSL = /* glsl */ `vec4 mp_cell_spread(vec3 cov, mat2 P) {
  mat2 c = P * mat2(cov.x, cov.z, cov.z, cov.y) * transpose(P);
  vec4 a = mp_ggx_anisotropic(vec3(c[0][0], c[1][1], c[0][1]), 0.0);
  return sqrt(1.5) * vec4(a.x * a.zw, a.y * vec2(-a.w, a.z));
}`;

// mp_three_shiny(n, roughness): in three's fragment shader after normal_fragment_maps, with
// `normal` the view-space shading normal and `roughness` the material's (roughnessFactor).
// The slope (bx, by) is the height's change along t and b, so the normal is N - bx t - by b
// whatever the frame's handedness. Physical: also the lobe's anisotropy vector, in three's
// tbn (set to this frame, about the shading normal).
function shinyFunctions(mode, how, physical) {
  const lobe = mode !== 'filtered' ? ''
    : physical ? `vec3 a = mp_three_anisotropy(mp_ggx_anisotropic(cov, roughness));
  roughness = a.x;
  mp_aniso_v = a.y * vec2(cos(a.z), sin(a.z));`
      : 'roughness = mp_engine_roughness(mp_ggx_isotropic(cov, roughness));';
  return /* glsl */ `vec2 mp_aniso_v = vec2(0.0);
${mode === 'filtered' ? SPREAD_GLSL : ''}
${SLOPE_GLSL[how.mapping ?? 'world'](mode, how.axes ?? 'x,-z')}
void mp_three_shiny(inout vec3 n, inout float roughness, out mat3 frame) {
  vec2 mean;
  vec3 cov, t, b;
  mp_three_slopes(n, mean, cov, t, b);
  vec3 m = mat3(t, b, n) * vec3(-mean, 1.0);
  n = normalize(m);
  // three's anisotropic GGX (D and V) assumes tbn orthonormal about the SHADING normal: the
  // slope frame's axes projected onto the tilted tangent plane (Gram-Schmidt, handedness kept).
  vec3 ts = normalize(t - n * dot(n, t));
  vec3 bs = normalize(b - n * dot(n, b) - ts * dot(ts, b));
  frame = mat3(ts, bs, n);${mode !== 'filtered' ? '' : `
  mp_cells = frame;
  mp_spread = mp_cell_spread(cov, mat2(dot(t, ts), dot(t, bs), dot(b, ts), dot(b, bs)) / length(m));`}
  ${lobe}
}`;
}

// three's BRDF_GGX over the footprint's slope spread (docs/shading.md, "The cells"): the truth
// shades each unfiltered normal n_i with the base alpha0 and sums dot(n_i, l) V(alpha0; n_i)
// D(alpha0; n_i.h) over the footprint. Its normals are near uniform (a pixel's box over a locally
// linear slope field), so BRDF_GGX sums SHINY_CELLS^2 equal cells of that uniform spread, each at
// its centre's normal with the widened lobe of its own spread (a cell of width 2 sqrt(3) sigma / k
// has variance sigma^2 / k^2 per axis: D stays smooth however narrow alpha0 is), and V with the
// irradiance cosine at the cell's facet (mp_facet_v): the cell's normal moved towards h by
// w = 1 - alpha0^2 / alpha^2 per lobe axis, where the product of the cell's spread and the base
// lobe peaks. dot(n*, l) / dot(n, l) swaps RE_Direct's irradiance cosine for the facet's. Fresnel
// depends on v.h alone, the same for every cell. Physical: each cell's lobe anisotropic.
const FACET_GLSL = /* glsl */ `float mp_alpha0 = 1.0;
float mp_facet_v(vec3 n, vec3 l, vec3 v, vec3 h, vec3 toward, float dotNL) {
  vec3 f = normalize(n + toward / max(dot(n, h), 1e-4));
  float fl = saturate(dot(f, l));
  return V_GGX_SmithCorrelated(mp_alpha0, fl, saturate(dot(f, v))) * fl / max(dotNL, EPSILON);
}
mat3 mp_cells;    // the filtered normal's frame (t, b, n), view space (mp_three_shiny)
vec4 mp_spread;   // the slope spread in it: uniform within +-xy and +-zw (mp_cell_spread)
float mp_cells_vd(vec3 l, vec3 v, vec3 h, float dotNL) {
  const int K = ${SHINY_CELLS};
  float a02 = pow2(mp_alpha0), sum = 0.0;
  vec2 own = vec2(dot(mp_spread.xy, mp_spread.xy), dot(mp_spread.zw, mp_spread.zw)) / float(3 * K * K);
  vec3 e = mp_cells * vec3(own.x > 0.0 ? normalize(mp_spread.xy) : vec2(1.0, 0.0), 0.0);
  for (int i = 0; i < K; ++i) for (int j = 0; j < K; ++j) {
    vec2 z = (2.0 * vec2(float(i), float(j)) + 1.0) / float(K) - 1.0;   // the cell's centre
    vec3 n = normalize(mp_cells * vec3(-(z.x * mp_spread.xy + z.y * mp_spread.zw), 1.0));
    float nh = saturate(dot(n, h));
#ifdef USE_ANISOTROPY
    vec3 T = normalize(e - n * dot(n, e)), B = cross(n, T);
    float at = sqrt(a02 + 2.0 * own.x), ab = sqrt(a02 + 2.0 * own.y);
    float D = D_GGX_Anisotropic(at, ab, nh, dot(T, h), dot(B, h));
    vec3 toward = (1.0 - a02 / (at * at)) * dot(T, h) * T + (1.0 - a02 / (ab * ab)) * dot(B, h) * B;
#else
    float a = sqrt(a02 + own.x + own.y);
    float D = D_GGX(a, nh);
    vec3 toward = (1.0 - a02 / (a * a)) * (h - nh * n);
#endif
    sum += D * mp_facet_v(n, l, v, h, toward, dotNL);
  }
  return sum / float(K * K);
}
`;
const V_ISOTROPIC = 'V_GGX_SmithCorrelated( alpha, dotNL, dotNV )';
const V_ANISOTROPIC = 'float V = V_GGX_SmithCorrelated_Anisotropic( alphaT, alpha, dotTV, dotBV, dotTL, dotBL, dotNV, dotNL );';
const D_ISOTROPIC = 'float D = D_GGX( alpha, dotNH );';
const D_ANISOTROPIC = 'float D = D_GGX_Anisotropic( alphaT, alpha, dotNH, dotTH, dotBH );';

// three's lights_physical_pars_fragment with BRDF_GGX's V * D the cells' sum (FACET_GLSL); the
// clearcoat's BRDF, above it, has the same isotropic lines and keeps them.
function facetChunk() {
  const chunk = THREE.ShaderChunk.lights_physical_pars_fragment, at = chunk.indexOf('vec3 BRDF_GGX(');
  const brdf = chunk.slice(at);
  if (at < 0 || ![V_ISOTROPIC, V_ANISOTROPIC, D_ISOTROPIC, D_ANISOTROPIC].every((line) => brdf.includes(line)))
    throw new Error(`micropatterns: shiny: this three (r${THREE.REVISION}) has another BRDF_GGX; the module is written for three 0.187`);
  return chunk.slice(0, at) + FACET_GLSL + brdf
    .replace(V_ISOTROPIC, 'mp_cells_vd(lightDir, viewDir, halfDir, dotNL)')
    .replace(V_ANISOTROPIC, 'float V = mp_cells_vd(lightDir, viewDir, halfDir, dotNL);')
    .replace(D_ISOTROPIC, 'float D = 1.0;')
    .replace(D_ANISOTROPIC, 'float D = 1.0;');
}

/**
 * Put the shiny normal and roughness into a three material's shader (its onBeforeCompile).
 * @param {object} shader - three's shader (after the pattern's own edits: mp_three_uv is in it).
 * @param {THREE.Material} target - MeshStandardMaterial or MeshPhysicalMaterial.
 * @param {string} mode - One of SHINY.
 * @param {object} how - The material's { mapping, axes }.
 */
export function addShiny(shader, target, mode, how) {
  if (!target.isMeshStandardMaterial)
    throw new Error(`micropatterns: shiny on ${target.type}: it needs three's GGX, use MeshStandardMaterial or MeshPhysicalMaterial`);
  const physical = !!target.isMeshPhysicalMaterial && mode === 'filtered';
  const frame = physical ? 'tbn' : 'mp_frame';
  shader.fragmentShader = shader.fragmentShader
    .replace('void main() {', `${shinyFunctions(mode, how, physical)}\nvoid main() {`)
    .replace('#include <normal_fragment_maps>',
             `#include <normal_fragment_maps>\n  ${physical ? '' : 'mat3 mp_frame;\n  '}float mp_r0 = roughnessFactor;\n  mp_three_shiny(normal, roughnessFactor, ${frame});`);
  if (mode !== 'filtered') return;
  // three's own anisotropy code, with the per-pixel vector instead of the material's uniform.
  const physicalChunk = !physical ? '#include <lights_physical_fragment>'
    : THREE.ShaderChunk.lights_physical_fragment.replace('vec2 anisotropyV = anisotropyVector;', 'vec2 anisotropyV = mp_aniso_v;');
  // alpha0: the base roughness as three makes material.roughness of it (its minimum, the geometry's).
  shader.fragmentShader = shader.fragmentShader
    .replace('#include <lights_physical_pars_fragment>', facetChunk())
    .replace('#include <lights_physical_fragment>', `${physicalChunk}
  mp_alpha0 = pow2(min(max(mp_r0, 0.045) + geometryRoughness, 1.0));`);
}

/**
 * Prepare `target` for addShiny: a MeshPhysicalMaterial needs three's anisotropy on (its
 * USE_ANISOTROPY define; the strength and direction then come per pixel from the pattern).
 * @param {THREE.Material} target
 * @param {string} mode
 */
export function prepareShiny(target, mode) {
  if (target.isMeshPhysicalMaterial && mode === 'filtered' && !(target.anisotropy > 0)) target.anisotropy = 1;
}
