// gpu-build-webgpu.js — a pattern's textures built on WebGPU, with no WebGL2 context: the
// passes of gpu-build.js (gpu-pyramid.js, gpu-table.js, the same calls) drawn by
// gpu-passes-webgpu.js from their WGSL, which a bake with the wgsl target derives from the
// passes' GLSL ES files (micropatterns.export.gpu_wgsl, the bake's gpu-build-wgsl.json). The
// textures are GPUTextures, every level stored; Python's stay the reference
// (tests/export/test_gpu_build_webgpu.py compares them level by level).
//
//   import { loadGpuBuildWebGPU } from './gpu-build-webgpu.js';   // beside manifest.json
//   const { moments, covariance, table, rebuildTable } = await loadGpuBuildWebGPU(device, manifest, get);
//   rebuildTable(newTexels);   // a colour edit: only the table's passes run again, into `table`

import { pyramidsOf, tableBuilderOf } from './gpu-build.js';
import { gpuInputs } from './gpu-inputs.js';
import { ATTACHMENT_BYTES, webgpuPasses } from './gpu-passes-webgpu.js';

export { ATTACHMENT_BYTES };

/**
 * A device for the GPU build: 'float32-filterable' where the adapter has it, and the colour
 * attachment bytes of the blurs' three rgba32float targets (48 per sample; WebGPU's default
 * limit is 32).
 * @param {GPUAdapter} adapter
 * @returns {Promise<GPUDevice>}
 */
export async function requestGpuBuildDevice(adapter) {
  if (adapter.limits.maxColorAttachmentBytesPerSample < ATTACHMENT_BYTES) {
    throw new Error(`the GPU build needs ${ATTACHMENT_BYTES} colour attachment bytes per sample, this adapter has `
      + `${adapter.limits.maxColorAttachmentBytesPerSample}: use a bake with its textures (micropatterns bake --web)`);
  }
  return adapter.requestDevice({
    requiredFeatures: adapter.features.has('float32-filterable') ? ['float32-filterable'] : [],
    requiredLimits: { maxColorAttachmentBytesPerSample: ATTACHMENT_BYTES },
  });
}

/**
 * Fetch a GPU-build bake's inputs and its passes' WGSL, and build its textures on `device`.
 * @param {GPUDevice} device - from requestGpuBuildDevice (without 'float32-filterable' the
 *   textures are float16, as without OES_texture_float_linear in WebGL2).
 * @param {object} manifest - the bake's manifest (its gpu_build block names the WGSL file).
 * @param {function(string): Promise<ArrayBuffer>} get - a file of the bake by its path beside the manifest.
 * @returns {Promise<{ moments: GPUTexture, covariance: GPUTexture|null, table: GPUTexture, levels, mean,
 *   rebuildTable(texels): GPUTexture, px }>} moments rgba, covariance r (k = 2), every level;
 *   px.read(texture, level, w, h) reads a level back (async).
 */
export async function loadGpuBuildWebGPU(device, manifest, get) {
  const block = manifest.gpu_build;
  if (!block?.wgsl) {
    throw new Error('this bake has no WGSL of its GPU build: bake it with --gpu-build --targets glsl,es300,wgsl');
  }
  const { colormap, examples } = gpuInputs(manifest, get);
  const wgsl = JSON.parse(new TextDecoder().decode(await get(block.wgsl)));
  const px = webgpuPasses(device, wgsl);
  const builder = tableBuilderOf(px, manifest);
  const table = builder.build(await colormap);
  px.submit();   // the GPU draws the table while the examples decode
  const { values, mean } = await examples;
  const pyr = pyramidsOf(px, manifest, values, mean);
  px.submit();
  const rebuildTable = (texels) => {
    builder.build(texels);
    px.submit();
    return table;
  };
  return { ...pyr, table, rebuildTable, px };
}
