// gpu-passes-webgpu.js — the WebGPU plumbing of the GPU build (gpu-build-webgpu.js), the same
// interface as gpu-passes.js's WebGL2 one, so that gpu-pyramid.js and gpu-table.js issue the
// same passes on either: float textures, one full-screen render pass into a texture level,
// reading a level back. Each pass is drawn from its WGSL, which a bake with the wgsl target
// derives from the pass's GLSL ES file (micropatterns.export.gpu_wgsl: gpu-build-wgsl.json);
// a builder names a pass by its GLSL (gpu-sources.js), as it does for WebGL2.
//
// Render passes, not compute: WebGL2 has no compute stage and the passes have one source, so
// WebGPU draws the same fragment shaders into rgba32float / r32float targets.

import { GLSL } from './gpu-sources.js';
import { halfToFloat } from './gpu-inputs.js';

// The builders' texture formats by WebGL2's names. WebGPU has no RGB float format: RGB texels
// (the colour map) are stored RGBA, 'rgb32float' telling upload to pad them.
const FORMATS = { RGBA32F: 'rgba32float', RGB32F: 'rgb32float', RG32F: 'rg32float', R32F: 'r32float',
                  RGBA16F: 'rgba16float', R16F: 'r16float' };
const CHANNELS = { rgba32float: 4, rg32float: 2, r32float: 1, rgba16float: 4, r16float: 1 };
/** The colour attachment bytes per sample the passes need: the blurs' three rgba32float targets. */
export const ATTACHMENT_BYTES = 48;

/**
 * The GPU build's passes on a WebGPU device.
 * @param {GPUDevice} device - with 'float32-filterable' when the device has it (else float16 outputs).
 * @param {object} wgsl - the bake's gpu-build-wgsl.json: { vertex, passes: { name: { wgsl, textures, ints } } }.
 * @returns the interface of gpu-passes.js's passes(gl), with submit(): the passes drawn so far
 *   go to the GPU (a builder's draws are recorded, then submitted at once), and read() async.
 */
export function webgpuPasses(device, wgsl) {
  if (device.limits.maxColorAttachmentBytesPerSample < ATTACHMENT_BYTES) {
    throw new Error(`the GPU build's device needs maxColorAttachmentBytesPerSample ${ATTACHMENT_BYTES}: make it with requestGpuBuildDevice`);
  }
  const byGlsl = new Map(Object.entries(GLSL).map(([name, source]) => [source, name]));
  const missing = Object.keys(GLSL).filter((name) => !wgsl.passes[name]);
  if (missing.length) throw new Error(`the bake's WGSL has no pass ${missing.join(', ')}: bake it again with --targets ...,wgsl`);
  const usage = GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.RENDER_ATTACHMENT
              | GPUTextureUsage.COPY_SRC | GPUTextureUsage.COPY_DST;
  const vertex = device.createShaderModule({ code: wgsl.vertex });
  const modules = new Map();
  const pipelines = new Map();
  let encoder = null;
  // Destroyed after the submit that uses them (a destroyed texture fails the submit).
  let spent = [];

  function pipeline(name, formats) {
    const key = `${name} ${formats.join(' ')}`;
    if (!pipelines.has(key)) {
      if (!modules.has(name)) modules.set(name, device.createShaderModule({ code: wgsl.passes[name].wgsl }));
      pipelines.set(key, device.createRenderPipeline({
        layout: 'auto',
        vertex: { module: vertex, entryPoint: 'main' },
        fragment: { module: modules.get(name), entryPoint: 'main', targets: formats.map((format) => ({ format })) },
        primitive: { topology: 'triangle-list' },
      }));
    }
    return pipelines.get(key);
  }

  function texture(format, w, h, { levels = 1, data = null } = {}) {
    const t = device.createTexture({ size: [w, h], format: format === FORMATS.RGB32F ? FORMATS.RGBA32F : format,
                                     mipLevelCount: levels, usage });
    if (data) upload(t, format, w, h, data);
    return t;
  }

  function upload(t, format, w, h, data) {
    const n = CHANNELS[t.format];
    let texels = data;
    if (format === FORMATS.RGB32F) {   // RGB texels into the RGBA texture
      texels = new Float32Array(w * h * 4);
      for (let i = 0; i < w * h; i++) texels.set(data.subarray(3 * i, 3 * i + 3), 4 * i);
    }
    device.queue.writeTexture({ texture: t }, texels, { bytesPerRow: w * n * 4, rowsPerImage: h }, [w, h]);
  }

  /**
   * Record `source`'s pass (a GLSL of gpu-sources.js) into each of `targets` (a texture at
   * `level`, or [texture, level]); with `rects` ([x, y, w, h] each, texels from row 0, as
   * gpu-passes.js's scissor), only inside those, the rest of the targets kept (loaded, not cleared).
   */
  function draw(source, targets, { level = 0, inputs = {}, ints = {}, rects = null }) {
    const name = byGlsl.get(source);
    if (!name) throw new Error('the GPU build drew a pass that is not one of gpu-sources.js');
    const info = wgsl.passes[name];
    const views = targets.map((t) => (Array.isArray(t) ? t : [t, level]));
    const p = pipeline(name, views.map(([t]) => t.format));
    const entries = info.textures.map((tex, binding) => {
      if (!inputs[tex]) throw new Error(`the GPU build's ${name} pass needs its texture ${tex}`);
      return { binding, resource: inputs[tex].createView() };
    });
    if (info.ints.length) {
      const values = Int32Array.from({ length: Math.ceil(info.ints.length / 4) * 4 }, (_, i) => ints[info.ints[i]] ?? 0);
      const buffer = device.createBuffer({ size: values.byteLength, usage: GPUBufferUsage.UNIFORM, mappedAtCreation: true });
      new Int32Array(buffer.getMappedRange()).set(values);
      buffer.unmap();
      spent.push(buffer);
      entries.push({ binding: info.textures.length, resource: { buffer } });
    }
    encoder ??= device.createCommandEncoder();
    const pass = encoder.beginRenderPass({
      colorAttachments: views.map(([t, l]) => ({ view: t.createView({ baseMipLevel: l, mipLevelCount: 1 }),
                                                 loadOp: rects ? 'load' : 'clear', clearValue: [0, 0, 0, 0],
                                                 storeOp: 'store' })),
    });
    pass.setPipeline(p);
    pass.setBindGroup(0, device.createBindGroup({ layout: p.getBindGroupLayout(0), entries }));
    // The scissor's y counts from framebuffer row 0, which is texture row 0 (WebGL2's too).
    for (const r of rects ?? [null]) {
      if (r) pass.setScissorRect(...r);
      pass.draw(3);
    }
    pass.end();
  }

  function submit() {
    if (encoder) device.queue.submit([encoder.finish()]);
    encoder = null;
    spent.forEach((t) => t.destroy());
    spent = [];
  }

  /** Level `level` (w x h) of a float texture as RGBA float32, rows in texture order (row 0 first). */
  async function read(t, level, w, h) {
    submit();
    const n = CHANNELS[t.format], half = t.format.endsWith('16float'), size = half ? 2 : 4;
    const row = Math.ceil((w * n * size) / 256) * 256;   // WebGPU copies rows of a multiple of 256 bytes
    const buffer = device.createBuffer({ size: row * h, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ });
    const enc = device.createCommandEncoder();
    enc.copyTextureToBuffer({ texture: t, mipLevel: level }, { buffer, bytesPerRow: row }, [w, h]);
    device.queue.submit([enc.finish()]);
    await buffer.mapAsync(GPUMapMode.READ);
    const bytes = new Uint8Array(buffer.getMappedRange().slice(0));
    buffer.destroy();
    const out = new Float32Array(w * h * 4);
    for (let j = 0; j < h; j++) {
      const line = half ? halfToFloat(new Uint16Array(bytes.buffer, j * row, w * n))
        : new Float32Array(bytes.buffer, j * row, w * n);
      for (let i = 0; i < w; i++) for (let c = 0; c < n; c++) out[4 * (j * w + i) + c] = line[i * n + c];
    }
    return out;
  }

  // rects: draw() can keep its targets outside rectangles (gpu-table.js's edits).
  return { device, formats: FORMATS, linear32: device.features.has('float32-filterable'), rects: true, texture, upload,
           remove: (t) => spent.push(t), draw, submit, read };
}
