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
import { decodeExample, gpuInputs, halfToFloat } from './gpu-inputs.js';

export { passes, colourTableBuilder, buildPyramids, decodeExample, gpuInputs, halfToFloat };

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

/**
 * The manifest's pyramids of the examples (gpuBuild, loadGpuBuild and the WebGPU build read the
 * manifest alike): the covariance only where the bake stores one (its layout names it, as
 * write_bake decides: the correlated filter or --covariance always).
 */
export const pyramidsOf = (px, manifest, examples, mean = null) => buildPyramids(px, examples,
  { side: manifest.example_side, form: manifest.noise.moment_form, sharpen: manifest.noise.sharpened, mean,
    covariance: 'covariance' in manifest.layout });
/** The manifest's colour table builder (its weights made here unless given: gpu-weights.js's tableWeights). */
export const tableBuilderOf = (px, manifest, weights) => colourTableBuilder(px, manifest.colour_table, manifest.colormap.resolution, weights);

// The built textures with the manifest's samplers, and the table's rebuild.
function withSamplers(gl, pyr, table, builder, px) {
  sampler(gl, pyr.moments, gl.LINEAR_MIPMAP_LINEAR, gl.REPEAT);
  if (pyr.covariance) sampler(gl, pyr.covariance, gl.LINEAR_MIPMAP_LINEAR, gl.REPEAT);
  sampler(gl, table, gl.LINEAR, gl.CLAMP_TO_EDGE);
  return { ...pyr, table, rebuildTable: (texels) => builder.build(texels), px };
}

/**
 * Fetch a GPU-build bake's inputs (manifest.gpu_build) and build its textures.
 * @param {WebGL2RenderingContext} gl
 * @param {object} manifest
 * @param {function(string): Promise<ArrayBuffer>} get - a file of the bake by its path beside the manifest.
 * @param {object} [inputs] - gpuInputs(manifest, get) (gpu-inputs.js), when the page started
 *   it before this module was in (the example page does: the files download and decode
 *   while these modules load).
 */
export async function loadGpuBuild(gl, manifest, get, inputs = gpuInputs(manifest, get)) {
  const px = passes(gl), all = [...TABLE_PASSES, ...PYRAMID_PASSES];
  // The programs compile in the GPU process while this thread fetches and decodes.
  px.prepare(all);
  // Every file is asked for at once; the map (small) comes in first. The table depends only
  // on the map (and its weights) and the pyramids only on the examples, so each's passes are
  // issued as soon as its inputs are in, whichever comes first, and the GPU process draws
  // them while this thread decodes the rest (on llvmpipe the table is most of the build).
  const { colormap, examples } = inputs;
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
