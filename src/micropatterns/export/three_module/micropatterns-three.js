// micropatterns-three.js — a micropatterns bake in three.js (WebGLRenderer, WebGL2; WebGPURenderer: TSL).
// Written by `micropatterns bake` (micropatterns.export.three) into DIR/three/ with the modules it
// imports (mp-*.js); do not edit. No build step: it imports `three` as a bare specifier, which
// your import map (or bundler) resolves.
//
//   import { loadMicroPattern } from './bake/three/micropatterns-three.js';
//   const mp = await loadMicroPattern('./bake/', renderer);   // null: the bake this file is in
//   ground.material = mp.material();                          // uv = (x, -z) of the world position
//
// One loaded pattern, any number of materials and mappings over the same textures (one upload):
//   rock.material = mp.material({ mapping: 'triplanar', lit: true });
//   mp.addTo(wallMaterial, { mapping: 'uv' });
// A bake with a slope pair (shiny-stone, shiny-bark): its filtered normal and roughness (mp-shiny.js):
//   floor.material = mp.addTo(new THREE.MeshStandardMaterial({ roughness: 0.3 }), { shiny: true });
// (WebGPURenderer: mp.material({ lit: true, shiny: true }) in any mapping, normalNode and roughnessNode, and with
// physical: true the anisotropic lobe's anisotropyNode: mp-webgpu-shiny.js.)
//
// What it holds is read at load time from the bake, never copied here: manifest.json (shapes,
// dtype, which textures to bind) and the include (the shader, this bake's values baked in).
// What it does for you, and why (the traps of doing it by hand):
// * the textures come from the .bin files with the samplers the include needs (mp-bake.js).
// * every material is one of three's own (MeshBasicMaterial by default): three's chunks encode
//   for renderer.outputColorSpace (linear RGB into render targets, so EffectComposer + OutputPass
//   encode once), tone map, fog, light and shadow it (mp-webgl.js).
// * three is y-up and the include's plane is z-up: the world mapping's uv = scale * (x, -z) by
//   default (the z-up world (x, y, z) is three's (x, z, -y)); options.axes picks another plane.
// * the point and footprint come from the pixel's ray meeting its triangle's plane, never from
//   dFdx(uv) or the interpolated world position (mp-glsl.js says why).

import * as THREE from 'three';
import { OVERRIDES, readBake, readManifest } from './mp-bake.js';
import { ENTRIES, MAPPINGS } from './mp-glsl.js';
import { readSlopes } from './mp-shiny.js';
import { webglPattern } from './mp-webgl.js';
import { webgpuPattern } from './mp-webgpu.js';

export { setSamplers } from './mp-bake.js';
export { uvExpression, MAPPINGS } from './mp-glsl.js';

function checkOptions(options) {
  const { mapping = 'world', filter = 'filtered', outputColorSpace } = options;
  if (!MAPPINGS.includes(mapping)) throw new Error(`micropatterns: mapping ${mapping}: use ${MAPPINGS.join(', ')}`);
  if (!ENTRIES[filter]) throw new Error(`micropatterns: filter ${filter}: use ${Object.keys(ENTRIES).join(', ')}`);
  if (outputColorSpace !== undefined)
    throw new Error('micropatterns: outputColorSpace is not an option: the materials are three\'s own and follow '
                    + 'renderer.outputColorSpace (linear RGB into a render target); drop it');
}

/**
 * Load a bake for three.js: its textures, once, and the materials that draw it.
 *
 * @param {string|URL|null} url - The bake directory (relative to the page); null: the one this module is in.
 * @param {THREE.WebGLRenderer|object} [renderer] - A float32 bake checks it can filter float
 *   textures; a WebGPURenderer gets TSL nodes (the bake needs --targets ...,wgsl), and builds a
 *   --gpu-build bake on its own device: make it with
 *   { requiredLimits: { maxColorAttachmentBytesPerSample: 48 } } (the passes' colour targets).
 * @param {object} [options] - The pattern's defaults (each material's options override them):
 * @param {string} [options.mapping='world'] - 'world' (a world plane), 'uv' (the mesh's uv) or 'triplanar'.
 * @param {number} [options.scale=1] - Example periods per world (uv) unit (also mp.uniforms.mp_scale.value later).
 * @param {string} [options.axes='x,-z'] - The world plane of the world mapping (see uvExpression).
 * @param {object} [options.defines] - Estimator overrides, e.g. { MP_PROBES: 2, MP_MAX_ANISO: 8 } (WebGL only).
 * @param {string} [options.filter='filtered'] - 'filtered', 'naive' (the naive MIP) or 'unfiltered'.
 * @returns {Promise<object>} the pattern: { manifest, include, textures: { moments, table, covariance? },
 *   uniforms, material(options), addTo(material, options) (WebGL), chunk (WebGL),
 *   colorNode, colorNodeFor(options) and shinyNodesFor(options) (WebGPU), dispose() }
 */
export async function loadMicroPattern(url, renderer, options = {}) {
  checkOptions(options);
  const { base, manifest } = await readManifest(url);
  if (renderer?.isWebGPURenderer) return loadNode(base, manifest, renderer, options);
  const float32 = Object.values(manifest.files).some((f) => f.dtype === 'float32');
  if (float32 && renderer?.extensions && !renderer.extensions.has('OES_texture_float_linear'))
    throw new Error('micropatterns: a float32 bake needs OES_texture_float_linear, which this renderer lacks: '
                    + 'bake with --dtype float16');
  for (const name of Object.keys(options.defines ?? {}))
    if (!OVERRIDES.includes(name)) throw new Error(`micropatterns: unknown define ${name}: use ${OVERRIDES.join(', ')}`);
  const [bake, slopes] = await Promise.all([readBake(base, manifest, manifest.shaders.es300), readSlopes(base, manifest)]);
  return webglPattern({ manifest, ...bake, slopes }, options);
}

async function loadNode(base, manifest, renderer, options) {
  if (!THREE.TSL || !THREE.MeshBasicNodeMaterial)
    throw new Error("micropatterns: WebGPURenderer needs 'three' mapped to three/build/three.webgpu.js "
                    + '(the import map or bundler alias): this three has no TSL');
  const file = manifest.shaders.wgsl_params;
  if (!file)
    throw new Error(`micropatterns: ${base} has no WGSL include: bake it with --targets glsl,es300,wgsl `
                    + '(needs naga and glslangValidator) for WebGPURenderer');
  if (manifest.dtype !== 'float16' && !renderer.hasFeature?.('float32-filterable'))
    throw new Error("micropatterns: a float32 bake needs the WebGPU feature 'float32-filterable': bake with --dtype float16");
  if (options.defines && Object.keys(options.defines).length)
    throw new Error('micropatterns: WebGPURenderer takes no defines (the WGSL holds the bake\'s estimator): '
                    + 'bake again with the values');
  // A --gpu-build bake is built on the renderer's device; on the WebGL2 fallback backend, in a context of its own.
  const device = renderer.backend?.isWebGPUBackend ? renderer.backend.device : null;
  const [bake, slopes] = await Promise.all([readBake(base, manifest, file, device), readSlopes(base, manifest)]);
  return webgpuPattern({ manifest, file, ...bake, slopes }, options);
}

/**
 * loadMicroPattern for a WebGPURenderer (kept for pages that call it by this name).
 * @param {string|URL|null} url
 * @param {object} renderer - A WebGPURenderer (from 'three', mapped to three.webgpu.js).
 * @param {object} [options] - As loadMicroPattern's.
 */
export async function loadMicroPatternNode(url, renderer, options = {}) {
  checkOptions(options);
  const { base, manifest } = await readManifest(url);
  return loadNode(base, manifest, renderer, options);
}
