// mp-bake.js — a micropatterns bake's files for three.js: the manifest, an include and the
// textures (DataTextures from the .bin files, with the samplers the include needs).
// Written by `micropatterns bake` (micropatterns.export.three) into DIR/three/; do not edit.
//
// Why the samplers are set here and not left to a loader: every stored level of the moment
// pyramid is a mipmap (never generated: they are not plain averages), trilinear, repeat, no
// anisotropy, no colour space (data); the colour table clamped, bilinear, one level. three's
// KTX2Loader gives float textures nearest filtering and clamped wrapping (the ground shows
// streaks, or is silently worse): setSamplers() fixes a texture loaded elsewhere.

import * as THREE from 'three';
// The .bin files' decoder (every encoding of the manifest), written by the bake beside manifest.json.
import { texels } from '../micropatterns-bin.js';

// The bake format this module reads, from micropatterns.export.bake (filled in by the bake).
const FORMAT = "@FORMAT@";
const VERSION = @VERSION@;
const MANIFEST = "@MANIFEST@";
// The bake directory this module was written into (DIR/three/..).
const HERE = new URL('../', import.meta.url);
/** Estimator overrides a user may set (the include's OVERRIDES; see its header). Not
 * MP_NO_DERIVATIVES: the materials are fragment code and take dFdx themselves. */
export const OVERRIDES = @OVERRIDES@;

/**
 * Give `texture` the sampler settings the include needs (also for a texture you loaded yourself,
 * e.g. with KTX2Loader, which gives float textures nearest filtering and clamped wrapping).
 * @param {THREE.Texture} texture
 * @param {'moments'|'covariance'|'table'} kind - the pyramids: trilinear and repeat; the table: clamped, bilinear.
 * @returns {THREE.Texture} texture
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
export async function binTexture(base, manifest, names, kind) {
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

/**
 * The manifest of the bake at `url`, checked against the format this module reads.
 * @param {string|URL|null} url - The bake directory (relative to the page); null: the one this module is in.
 * @returns {Promise<{base: URL, manifest: object}>}
 */
export async function readManifest(url) {
  const base = bakeURL(url);
  const manifest = await get(new URL(MANIFEST, base), 'json');
  if (manifest.format !== FORMAT || manifest.version !== VERSION)
    throw new Error(`micropatterns: ${new URL(MANIFEST, base)} is ${manifest.format} version ${manifest.version}; `
                    + `this module reads ${FORMAT} version ${VERSION}: use the module written with the bake`);
  return { base, manifest };
}

/**
 * The bake's include `file` (a manifest path) and its textures, each loaded once.
 * @param {URL} base - The bake directory.
 * @param {object} manifest - Its manifest (readManifest).
 * @param {string} file - The include's path in the bake (manifest.shaders.es300 or .wgsl_params).
 * @param {GPUDevice|null} [device] - A WebGPURenderer's device (renderer.backend.device): a --gpu-build
 *   bake's textures are built on it and bound as ExternalTextures; null: DataTextures.
 * @returns {Promise<{include: string, textures: {moments: THREE.DataTexture, table: THREE.DataTexture,
 *   covariance?: THREE.DataTexture}}>}
 */
export async function readBake(base, manifest, file, device = null) {
  const levels = (name) => Array.from({ length: manifest.levels }, (_, l) => `${name}_l${l}`);
  const correlated = manifest.colour_table.filter === 'correlated' && manifest.channels === 2;
  if (manifest.gpu_build) {
    const built = device ? deviceTextures(base, manifest, correlated, device) : gpuTextures(base, manifest, correlated);
    const [include, textures] = await Promise.all([get(new URL(file, base), 'text'), built]);
    return { include, textures };
  }
  const [include, moments, table, covariance] = await Promise.all([
    get(new URL(file, base), 'text'),
    binTexture(base, manifest, levels('moments'), 'moments'),
    binTexture(base, manifest, ['colour_table'], 'table'),
    correlated ? binTexture(base, manifest, levels('covariance'), 'covariance') : null,   // read by that filter only
  ]);
  return { include, textures: covariance ? { moments, table, covariance } : { moments, table } };
}

// A --gpu-build bake (examples and folded map only): its gpu-build.js builds the textures in a
// WebGL2 context of its own and gives their texels, which become float32 DataTextures here,
// for the WebGL renderer (and WebGPURenderer's WebGL2 fallback backend).
async function gpuTextures(base, manifest, correlated) {
  const { buildTexels } = await import(new URL(manifest.gpu_build.module, base).href);
  const built = await buildTexels(manifest, (name) => get(new URL(name, base), 'arrayBuffer'));
  const side = manifest.example_side, [w, h] = manifest.colour_table.atlas_size;
  const texture = (data, kind, red) => {
    const mips = kind === 'table' ? null : data.map((d, l) => ({ data: d, width: side >> l, height: side >> l }));
    const tex = new THREE.DataTexture(mips ? mips[0].data : data, mips ? side : w, mips ? side : h,
                                      red ? THREE.RedFormat : THREE.RGBAFormat, THREE.FloatType);
    if (mips) tex.mipmaps = mips;
    tex.unpackAlignment = 1;
    tex.name = `micropatterns ${kind}`;
    return setSamplers(tex, kind);
  };
  const textures = { moments: texture(built.moments, 'moments', false), table: texture(built.table, 'table', false) };
  if (correlated) textures.covariance = texture(built.covariance, 'covariance', true);
  return textures;
}

// A --gpu-build bake on WebGPURenderer's own device: the bake's gpu-build-webgpu.js draws the
// textures there (no WebGL2 context, no read-back) and three binds those GPUTextures as
// ExternalTextures, which it neither uploads nor destroys: their dispose() destroys them here.
async function deviceTextures(base, manifest, correlated, device) {
  const { ATTACHMENT_BYTES, loadGpuBuildWebGPU } = await import(new URL(manifest.gpu_build.webgpu_module, base).href);
  const has = device.limits.maxColorAttachmentBytesPerSample;
  if (has < ATTACHMENT_BYTES)
    throw new Error(`micropatterns: a --gpu-build bake is built on the renderer's device, whose maxColorAttachmentBytesPerSample `
                    + `is ${has} (the passes need ${ATTACHMENT_BYTES}): make it with new THREE.WebGPURenderer({ requiredLimits: `
                    + `{ maxColorAttachmentBytesPerSample: ${ATTACHMENT_BYTES} } }) (an adapter without it: bake with --web)`);
  const built = await loadGpuBuildWebGPU(device, manifest, (name) => get(new URL(name, base), 'arrayBuffer'));
  const texture = (gpu, kind) => {
    const tex = new THREE.ExternalTexture(gpu);
    tex.image = { width: gpu.width, height: gpu.height };
    tex.format = gpu.format.startsWith('rgba') ? THREE.RGBAFormat : THREE.RedFormat;
    // The bind group's sample type: FloatType is 'float' only with 'float32-filterable' (then the build is float32).
    tex.type = gpu.format.endsWith('32float') ? THREE.FloatType : THREE.HalfFloatType;
    tex.name = `micropatterns ${kind}`;
    tex.addEventListener('dispose', () => gpu.destroy());
    return setSamplers(tex, kind);
  };
  const textures = { moments: texture(built.moments, 'moments'), table: texture(built.table, 'table') };
  if (correlated) textures.covariance = texture(built.covariance, 'covariance');
  return textures;
}
