// micropatterns-three.js — a micropatterns bake in three.js (WebGLRenderer, WebGL2; WebGPURenderer: TSL, at the end), one ES module.
// Written by `micropatterns bake` (micropatterns.export.three) into DIR/three/; do not edit.
// No build step: it imports `three` as a bare specifier, which your import map (or bundler) resolves.
//
//   import { loadMicroPattern } from './bake/three/micropatterns-three.js';
//   const mp = await loadMicroPattern('./bake/', renderer);   // null: the bake this file is in
//   ground.material = mp.material;                            // uv = (x, -z) of the world position
//
// What it holds is read at load time from the bake, never copied here: manifest.json (shapes,
// dtype, which textures to bind) and the GLSL ES 3.00 include (the shader, this bake's values
// baked in). What it does for you, and why (the traps of doing it by hand):
// * the textures come from the .bin files (inflated, in any encoding of the manifest) as DataTextures
//   with the samplers the include needs:
//   every stored level of the moment pyramid as mipmaps (never generated: they are not plain
//   averages), trilinear, repeat, no anisotropy, no colour space (data); the colour table
//   clamped, bilinear, one level. three's KTX2Loader gives uncompressed float KTX2 files
//   nearest filtering and clamped wrapping (the ground shows streaks, or is silently worse), and
//   throws unless detectSupport(renderer) ran: it is not used. setSamplers() fixes a texture
//   loaded elsewhere.
// * the material is a ShaderMaterial with glslVersion GLSL3 (three writes the #version line; one
//   of your own is a compile error) and its own `out vec4`.
// * a ShaderMaterial does not encode for renderer.outputColorSpace: the material encodes to sRGB
//   (mp_linear_to_srgb) or writes linear RGB (post-processing), as options.outputColorSpace or,
//   by default, renderer.outputColorSpace says.
// * three is y-up and the include's plane is z-up: uv = scale * (x, -z) of the world position
//   by default (the z-up world (x, y, z) is three's (x, z, -y)); options.axes picks another plane.
// * the footprint is not dFdx(uv), whose differences over 2 x 2 pixel quads are far off near the
//   horizon, but the exact derivative of the pixel's ray meeting its triangle's plane (below).

import * as THREE from 'three';
// The .bin files' decoder (every encoding of the manifest), written by the bake beside manifest.json.
import { texels } from '../micropatterns-bin.js';

// The bake format this module reads, from micropatterns.export.bake (filled in by the bake).
const FORMAT = "@FORMAT@";
const VERSION = @VERSION@;
const MANIFEST = "@MANIFEST@";
// The bake directory this module was written into (DIR/three/..).
const HERE = new URL('../', import.meta.url);
// Estimator overrides a user may set (the include's OVERRIDES; see its header). Not
// MP_NO_DERIVATIVES: the material and the chunk are fragment code and take dFdx themselves.
const OVERRIDES = @OVERRIDES@;
// The include's entry points, over the footprint of mp_three_footprint (unfiltered needs none).
const ENTRIES = { filtered: 'mp_filtered_grad(uv, dx, dy)', naive: 'mp_naive_grad(uv, dx, dy)',
                  unfiltered: 'mp_unfiltered(uv)' };

/**
 * The uv expression (GLSL, of a vec3 `p`) for `axes`: two world axes, each optionally negated.
 * @param {string} axes - e.g. 'x,-z' (three's y-up ground plane, the default), 'x,y' (z-up).
 */
export function uvExpression(axes = 'x,-z') {
  const parts = String(axes).split(',').map((s) => s.trim());
  if (parts.length !== 2 || !parts.every((s) => /^-?[xyz]$/.test(s)) || parts[0].slice(-1) === parts[1].slice(-1))
    throw new Error(`micropatterns: axes ${JSON.stringify(axes)}: give two different world axes, e.g. 'x,-z' or 'x,y'`);
  return `vec2(${parts.map((s) => (s[0] === '-' ? `-p.${s[1]}` : `p.${s}`)).join(', ')})`;
}

/**
 * Give `texture` the sampler settings the include needs (also for a texture you loaded yourself,
 * e.g. with KTX2Loader, which gives float textures nearest filtering and clamped wrapping).
 * @param {THREE.Texture} texture
 * @param {'moments'|'covariance'|'table'} kind - the pyramids: trilinear and repeat; the table: clamped, bilinear.
 */
export function setSamplers(texture, kind) {
  const pyramid = kind === 'moments' || kind === 'covariance';
  if (!pyramid && kind !== 'table') throw new Error(`micropatterns: setSamplers kind ${kind}: use moments, covariance or table`);
  texture.wrapS = texture.wrapT = pyramid ? THREE.RepeatWrapping : THREE.ClampToEdgeWrapping;
  texture.minFilter = pyramid ? THREE.LinearMipmapLinearFilter : THREE.LinearFilter;
  texture.magFilter = THREE.LinearFilter;
  texture.generateMipmaps = false;     // the stored levels, never the GPU's box filter
  texture.anisotropy = 1;              // the include places its own anisotropic probes
  // Data: no sRGB decode; only an srgb8 table (SRGB8_ALPHA8, already marked so) is decoded by the GPU.
  const srgbTable = kind === 'table' && texture.colorSpace === THREE.SRGBColorSpace;
  texture.colorSpace = srgbTable ? THREE.SRGBColorSpace : THREE.NoColorSpace;
  texture.flipY = false;               // row 0 is v low: upload rows in file order
  texture.premultiplyAlpha = false;
  texture.needsUpdate = true;
  return texture;
}

async function get(url, kind) {
  let r;
  try {
    r = await fetch(url);
  } catch (e) {
    throw new Error(`micropatterns: ${url}: ${e.message}: serve the bake over HTTP (browsers refuse file://)`);
  }
  if (!r.ok) throw new Error(`micropatterns: ${url}: HTTP ${r.status}`);
  return r[kind]();
}

function bakeURL(url) {
  if (url === undefined || url === null) return HERE;
  const base = globalThis.document?.baseURI ?? globalThis.location?.href ?? import.meta.url;
  const u = new URL(String(url), base);
  if (!u.pathname.endsWith('/')) u.pathname += '/';
  return u;
}

const TEXEL_TYPES = { float32: THREE.FloatType, float16: THREE.HalfFloatType, srgb8: THREE.UnsignedByteType };

// One texture from the .bin files `names` (level 0 first), in the storage the manifest names:
// float16 / float32, or (the colour table) srgb8, an sRGB texture the GPU decodes to linear.
async function binTexture(base, manifest, names, kind) {
  const levels = await Promise.all(names.map(async (name) => {
    const file = manifest.files[name];
    const data = await texels(await get(new URL(file.bin, base), 'arrayBuffer'), file);
    return { data, width: file.shape[1], height: file.shape[0] };
  }));
  const first = manifest.files[names[0]], one = first.shape[2] === 1;
  const tex = new THREE.DataTexture(levels[0].data, levels[0].width, levels[0].height,
                                    one ? THREE.RedFormat : THREE.RGBAFormat, TEXEL_TYPES[first.dtype]);
  if (kind !== 'table') tex.mipmaps = levels;   // every stored level, as the mip chain
  tex.unpackAlignment = 1;                      // 1x1 and 1-channel levels have rows of 2 bytes
  tex.name = `micropatterns ${kind}`;
  if (first.dtype === 'srgb8') tex.colorSpace = THREE.SRGBColorSpace;   // SRGB8_ALPHA8: decoded before filtering
  return setSamplers(tex, kind);
}

// mp_three_uv(p): uv of a world position (and, being linear, of a world vector);
// mp_three_footprint: the uv change per pixel right (dx) and up (dy), exact for the plane of the
// pixel's triangle: the derivative of the ray-plane intersection P = eye + t D (as
// micropatterns.scene computes it for the renderer), not dFdx(uv), whose differences over the
// 2 x 2 pixel quads are far off near the horizon, where P is far from affine in the pixel. D,
// the ray scaled to depth 1, is affine in the pixel, so its dFdx/dFdy are exact. Orthographic
// cameras (where uv is affine in the pixel) and a plane seen edge-on take dFdx(uv).
function footprintChunk(axes) {
  return /* glsl */ `uniform float mp_scale;
vec2 mp_three_uv(vec3 p) { return mp_scale * ${uvExpression(axes)}; }
void mp_three_footprint(vec3 world, out vec2 dx, out vec2 dy) {
  vec3 px = dFdx(world), py = dFdy(world), n = cross(px, py);   // the triangle's normal
  vec3 fwd = -vec3(viewMatrix[0][2], viewMatrix[1][2], viewMatrix[2][2]), c = world - cameraPosition;
  float t = dot(c, fwd);
  vec3 d = c / t, ddx = dFdx(d), ddy = dFdy(d);
  float nd = dot(n, d);
  bool exact = !isOrthographic && abs(nd) > 1e-4 * length(n) * length(d);
  nd = exact ? nd : 1.0;
  dx = mp_three_uv(exact ? t * (ddx - dot(n, ddx) / nd * d) : px);
  dy = mp_three_uv(exact ? t * (ddy - dot(n, ddy) / nd * d) : py);
}`;
}

const VERTEX = /* glsl */ `
out vec3 mp_world;
void main() {
#ifdef USE_INSTANCING
  vec4 w = modelMatrix * instanceMatrix * vec4(position, 1.0);
#else
  vec4 w = modelMatrix * vec4(position, 1.0);
#endif
  mp_world = w.xyz;
  gl_Position = projectionMatrix * viewMatrix * w;
}`;

const FRAGMENT = /* glsl */ `
in vec3 mp_world;
out vec4 mp_frag_colour;
void main() {
  vec3 c = mp_three(mp_world);   // every pixel, in uniform control flow: the include takes dFdx/dFdy
#if MP_THREE_SRGB
  c = mp_linear_to_srgb(c);
#endif
  mp_frag_colour = vec4(c, 1.0);
}`;

/**
 * Load a bake for three.js: its textures, a ready material and the GLSL to add it to your shaders.
 *
 * @param {string|URL|null} url - The bake directory (relative to the page); null: the one this module is in.
 * @param {THREE.WebGLRenderer} [renderer] - Its outputColorSpace is the default output; a float32 bake
 *   checks it can filter float textures.
 * @param {object} [options]
 * @param {string} [options.outputColorSpace] - THREE.SRGBColorSpace (encode, for the canvas) or
 *   THREE.LinearSRGBColorSpace (linear RGB, for post-processing); default renderer.outputColorSpace.
 * @param {number} [options.scale=1] - Example periods per world unit (also mp.uniforms.mp_scale.value later).
 * @param {string} [options.axes='x,-z'] - The world plane that maps to uv (see uvExpression).
 * @param {object} [options.defines] - Estimator overrides, e.g. { MP_PROBES: 2, MP_MAX_ANISO: 8 }.
 * @param {string} [options.filter='filtered'] - 'filtered', 'naive' (the naive MIP) or 'unfiltered'.
 * @returns {Promise<object>} { manifest, include, textures: { moments, table, covariance? }, uniforms,
 *   defines, material, chunk, addTo(material), dispose() }
 */
export async function loadMicroPattern(url, renderer, options = {}) {
  if (renderer?.isWebGPURenderer) return loadMicroPatternNode(url, renderer, options);   // TSL, below
  const base = bakeURL(url);
  const manifest = await get(new URL(MANIFEST, base), 'json');
  if (manifest.format !== FORMAT || manifest.version !== VERSION)
    throw new Error(`micropatterns: ${new URL(MANIFEST, base)} is ${manifest.format} version ${manifest.version}; `
                    + `this module reads ${FORMAT} version ${VERSION}: use the module written with the bake`);
  const float32 = Object.values(manifest.files).some((f) => f.dtype === 'float32');
  if (float32 && renderer?.extensions && !renderer.extensions.has('OES_texture_float_linear'))
    throw new Error('micropatterns: a float32 bake needs OES_texture_float_linear, which this renderer lacks: '
                    + 'bake with --dtype float16');
  const { scale = 1, axes = 'x,-z', defines: overrides = {}, filter = 'filtered' } = options;
  const entry = ENTRIES[filter];
  if (!entry) throw new Error(`micropatterns: filter ${filter}: use filtered, naive or unfiltered`);
  for (const name of Object.keys(overrides))
    if (!OVERRIDES.includes(name)) throw new Error(`micropatterns: unknown define ${name}: use ${OVERRIDES.join(', ')}`);
  const space = options.outputColorSpace ?? renderer?.outputColorSpace ?? THREE.SRGBColorSpace;
  const srgb = THREE.ColorManagement.getTransfer(space) === THREE.SRGBTransfer;

  const levels = (name) => Array.from({ length: manifest.levels }, (_, l) => `${name}_l${l}`);
  const correlated = manifest.colour_table.filter === 'correlated' && manifest.channels === 2;
  const [include, moments, table, covariance] = await Promise.all([
    get(new URL(manifest.shaders.es300, base), 'text'),
    binTexture(base, manifest, levels('moments'), 'moments'),
    binTexture(base, manifest, ['colour_table'], 'table'),
    correlated ? binTexture(base, manifest, levels('covariance'), 'covariance') : null,   // read by that filter only
  ]);
  const textures = covariance ? { moments, table, covariance } : { moments, table };
  const uniforms = {
    mp_moments: { value: moments },
    mp_table: { value: table },
    mp_covariance: { value: covariance ?? moments },   // declared by the include; read only when correlated
    mp_scale: { value: scale },
  };
  const defines = { ...overrides };
  // Global-scope GLSL for your own shader (after three's prefix, before main): the include, then
  // mp_three_uv(world) and mp_three(world), the pattern's linear colour at a world position.
  const chunk = `${include}
${footprintChunk(axes)}
vec3 mp_three(vec3 world) {
  vec2 uv = mp_three_uv(world), dx, dy;
  mp_three_footprint(world, dx, dy);
  return ${entry};
}
`;
  const material = new THREE.ShaderMaterial({
    name: 'micropatterns',
    glslVersion: THREE.GLSL3,
    uniforms,
    defines: { ...defines, MP_THREE_SRGB: srgb ? 1 : 0 },
    vertexShader: VERTEX,
    fragmentShader: chunk + FRAGMENT,
  });
  const key = `micropatterns:${base}:${axes}:${entry}:${JSON.stringify(defines)}`;
  return {
    manifest, include, textures, uniforms, defines, material, chunk,
    /** Add the pattern to a built-in material (MeshStandardMaterial, MeshBasicMaterial, ...): it multiplies
     * the diffuse colour, whose colour management and lighting stay three's. */
    addTo(target) {
      const before = target.onBeforeCompile;
      target.onBeforeCompile = (shader, r) => {
        before?.call(target, shader, r);
        Object.assign(shader.uniforms, uniforms);
        shader.defines = { ...shader.defines, ...defines };
        shader.vertexShader = shader.vertexShader
          .replace('void main() {', 'varying vec3 mp_world;\nvoid main() {')
          .replace('#include <project_vertex>', `#include <project_vertex>
#ifdef USE_INSTANCING
  mp_world = (modelMatrix * instanceMatrix * vec4(transformed, 1.0)).xyz;
#else
  mp_world = (modelMatrix * vec4(transformed, 1.0)).xyz;
#endif`);
        shader.fragmentShader = shader.fragmentShader
          .replace('void main() {', `varying vec3 mp_world;\n${chunk}\nvoid main() {\n  vec3 mp_colour = mp_three(mp_world);`)
          .replace('#include <map_fragment>', '#include <map_fragment>\n  diffuseColor.rgb *= mp_colour;');
      };
      target.customProgramCacheKey = () => key;   // not the program of the same material without the pattern
      target.needsUpdate = true;
      return target;
    },
    dispose() {
      material.dispose();
      for (const t of Object.values(textures)) t.dispose();
    },
  };
}

// ------------------------------------------------------------------------------ WebGPURenderer (TSL)
//
// The same pattern for three's WebGPURenderer, as a TSL node. Why not the WGSL include itself:
// micropatterns.wgsl declares its textures at module scope (@group(0) @binding(i)), and three
// numbers its own bindings, so a snippet's bindings collide with three's or are missing from its
// pipeline layout. TSL's wgslFn does take texture_2d<f32> and sampler parameters (fed with
// texture(t) and sampler(t)): the bake writes micropatterns_params.wgsl (with --targets ...,wgsl),
// the same code with every resource a leading function parameter, and this module calls its
// mp_filtered_grad from a small wgslFn that takes the footprint as the WebGL path does (below).
// Import map: 'three' -> three/build/three.webgpu.js (its TSL namespace is used; no 'three/tsl').

// mp_three_node: the footprint of footprintChunk, the exact derivative of the pixel's ray meeting
// its triangle's plane, but with the ray D (scaled to depth 1) made from the fragment's position
// and the camera's matrices instead of from the interpolated world position: D is affine in the
// pixel, so D one pixel right (down: WebGPU's rows) minus D is its exact derivative. The world
// position is a varying, and SwiftShader's differences of it are ~1 % off per pixel (measured:
// 47.5 dB against render --bake at the horizon, where the footprint is most sensitive); it
// gives only the plane (normal and distance). Orthographic cameras and a plane seen edge-on take
// dpdx(uv). `resources` is the leading parameter list of the params include's entry points.
function nodeWGSL(resources, call) {
  return /* wgsl */ `fn mp_three_node(world: vec3<f32>, eye: vec3<f32>, coord: vec2<f32>, size: vec2<f32>, proj_inv: mat4x4<f32>, cam_world: mat4x4<f32>, ortho: f32, scale: f32, ${resources}) -> vec3<f32> {
  let px = dpdx(world);
  let py = dpdy(world);
  let n = cross(px, py);
  let d = mp_three_ray(coord, size, proj_inv, cam_world);
  let ddx = mp_three_ray(coord + vec2<f32>(1.0, 0.0), size, proj_inv, cam_world) - d;
  let ddy = mp_three_ray(coord + vec2<f32>(0.0, 1.0), size, proj_inv, cam_world) - d;
  let exact = ortho < 0.5 && abs(dot(n, d)) > 1e-4 * length(n) * length(d);
  let nd = select(1.0, dot(n, d), exact);
  let t = dot(n, world - eye) / nd;
  let uv = mp_three_uv(select(world, eye + t * d, exact), scale);
  let dx = mp_three_uv(select(px, t * (ddx - dot(n, ddx) / nd * d), exact), scale);
  let dy = mp_three_uv(select(py, t * (ddy - dot(n, ddy) / nd * d), exact), scale);
  return ${call};
}`;
}

// The view ray through viewport pixel position `coord` (rows down), in world space, scaled to
// view depth 1: any point of it (NDC depth 0.5) seen from the eye.
const RAY_WGSL = /* wgsl */ `fn mp_three_ray(coord: vec2<f32>, size: vec2<f32>, proj_inv: mat4x4<f32>, cam_world: mat4x4<f32>) -> vec3<f32> {
  let ndc = vec2<f32>(2.0 * coord.x / size.x - 1.0, 1.0 - 2.0 * coord.y / size.y);
  let v = proj_inv * vec4<f32>(ndc, 0.5, 1.0);
  let dv = v.xyz / v.w;
  return (cam_world * vec4<f32>(dv / -dv.z, 0.0)).xyz;
}`;

/**
 * Load a bake for three's WebGPURenderer: its textures and a TSL colour node (linear RGB; three
 * encodes it for renderer.outputColorSpace) with a ready MeshBasicNodeMaterial.
 * loadMicroPattern(url, renderer) comes here when renderer.isWebGPURenderer.
 *
 * @param {string|URL|null} url - The bake directory; null: the one this module is in.
 * @param {object} renderer - A WebGPURenderer (from 'three', mapped to three.webgpu.js).
 * @param {object} [options] - scale, axes and filter as loadMicroPattern; no defines (the WGSL
 *   holds the bake's estimator: bake again to change it).
 * @returns {Promise<object>} { manifest, include, textures, uniforms: { mp_scale }, colorNode,
 *   material, dispose() }
 */
export async function loadMicroPatternNode(url, renderer, options = {}) {
  const TSL = THREE.TSL;
  if (!TSL || !THREE.MeshBasicNodeMaterial)
    throw new Error("micropatterns: WebGPURenderer needs 'three' mapped to three/build/three.webgpu.js "
                    + '(the import map or bundler alias): this three has no TSL');
  const base = bakeURL(url);
  const manifest = await get(new URL(MANIFEST, base), 'json');
  if (manifest.format !== FORMAT || manifest.version !== VERSION)
    throw new Error(`micropatterns: ${new URL(MANIFEST, base)} is ${manifest.format} version ${manifest.version}; `
                    + `this module reads ${FORMAT} version ${VERSION}: use the module written with the bake`);
  const file = manifest.shaders.wgsl_params;
  if (!file)
    throw new Error(`micropatterns: ${base} has no WGSL include: bake it with --targets glsl,es300,wgsl `
                    + '(needs naga and glslangValidator) for WebGPURenderer');
  if (manifest.dtype !== 'float16' && !renderer?.hasFeature?.('float32-filterable'))
    throw new Error("micropatterns: a float32 bake needs the WebGPU feature 'float32-filterable': bake with --dtype float16");
  const { scale = 1, axes = 'x,-z', filter = 'filtered' } = options;
  const entry = ENTRIES[filter];
  if (!entry) throw new Error(`micropatterns: filter ${filter}: use filtered, naive or unfiltered`);
  if (options.defines && Object.keys(options.defines).length)
    throw new Error('micropatterns: WebGPURenderer takes no defines (the WGSL holds the bake\'s estimator): '
                    + 'bake again with the values');
  const levels = (name) => Array.from({ length: manifest.levels }, (_, l) => `${name}_l${l}`);
  const correlated = manifest.colour_table.filter === 'correlated' && manifest.channels === 2;
  const [include, moments, table, covariance] = await Promise.all([
    get(new URL(file, base), 'text'),
    binTexture(base, manifest, levels('moments'), 'moments'),
    binTexture(base, manifest, ['colour_table'], 'table'),
    correlated ? binTexture(base, manifest, levels('covariance'), 'covariance') : null,
  ]);
  const textures = covariance ? { moments, table, covariance } : { moments, table };
  // The resource parameters, as the include declares them (mp_<name>_t, mp_<name>_s, ...).
  const sig = include.match(/^fn mp_filtered_grad\((.*)\) ->/m);
  const resources = sig && sig[1].split(',').map((s) => s.trim()).filter((s) => /:\s*(texture_2d<f32>|sampler)$/.test(s));
  if (!resources?.length) throw new Error(`micropatterns: ${new URL(file, base)} has no mp_filtered_grad with texture parameters`);
  const nodes = { mp_moments: TSL.texture(moments), mp_table: TSL.texture(table) };
  nodes.mp_covariance = covariance ? TSL.texture(covariance) : nodes.mp_moments;   // read only when correlated
  const args = {};
  for (const p of resources) {
    const name = p.split(':')[0].trim(), m = name.match(/^(\w+)_([ts])$/);
    if (!m || !nodes[m[1]]) throw new Error(`micropatterns: ${file} takes ${name}, which this module does not know`);
    args[name] = m[2] === 't' ? nodes[m[1]] : TSL.sampler(nodes[m[1]]);
  }
  const names = resources.map((p) => p.split(':')[0].trim()).join(', ');
  const call = entry.replace('(uv', `(${names}, uv`);
  const uvFn = TSL.wgsl(`fn mp_three_uv(p: vec3<f32>, mp_scale: f32) -> vec2<f32> { return mp_scale * ${uvExpression(axes)}; }`);
  const fn = TSL.wgslFn(nodeWGSL(resources.join(', '), call), [TSL.wgsl(include), uvFn, TSL.wgsl(RAY_WGSL)]);
  const mpScale = TSL.uniform(scale);
  const ortho = TSL.uniform(0).onRenderUpdate(({ camera }) => (camera?.isOrthographicCamera ? 1 : 0));
  const colorNode = fn({ world: TSL.positionWorld, eye: TSL.cameraPosition, coord: TSL.viewportCoordinate,
                         size: TSL.viewportSize, proj_inv: TSL.cameraProjectionMatrixInverse,
                         cam_world: TSL.cameraWorldMatrix, ortho, scale: mpScale, ...args });
  const material = new THREE.MeshBasicNodeMaterial({ name: 'micropatterns' });
  material.colorNode = colorNode;
  return {
    manifest, include, textures, uniforms: { mp_scale: mpScale }, colorNode, material,
    dispose() {
      material.dispose();
      for (const t of Object.values(textures)) t.dispose();
    },
  };
}
