// micropatterns-bin.js — the texels of a micropatterns bake's .bin files, for WebGL2 pages.
// Written by `micropatterns bake` (package data micropatterns/export/bin_texels.js) beside
// manifest.json; imported by example/index.html, three/micropatterns-three.js and the viewer.
// No dependency, no build step.
//
//   import { texels } from './micropatterns-bin.js';
//   const data = await texels(await (await fetch(file.bin)).arrayBuffer(), manifest.files[name]);
//
// A file is stored as its manifest entry says (micropatterns.export.encodings): `dtype`
// float16 / float32 / uint16 (little-endian; uint16: a GPU-build bake's example codes) or srgb8 (RGBA8, sRGB-encoded: upload as SRGB8_ALPHA8),
// `compression` none, zlib (one zlib stream, RFC 1950: DecompressionStream("deflate")) or
// shuffle-zlib (zlib of the bytes in planes: plane p holds byte floor(p / channels) of channel
// p % channels of every texel, in file order).

/** Bytes per channel of each texel encoding. */
export const TEXEL_BYTES = { float32: 4, float16: 2, srgb8: 1, uint16: 2 };

/**
 * One .bin file's bytes as stored before its compression (shuffle-zlib: still in planes): for
 * readers that take the planes themselves (gpu-build.js's examples decode from them, not
 * through an interleaved copy).
 * @param {ArrayBuffer} bytes - the file as fetched.
 * @param {object} file - its manifest entry (compression).
 * @returns {Promise<Uint8Array>}
 */
export async function inflated(bytes, file) {
  const b = new Uint8Array(bytes);
  if ((file.compression || 'none') === 'none') return b;
  const stream = new Blob([b]).stream().pipeThrough(new DecompressionStream('deflate'));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

/**
 * The texels of one .bin file as the typed array texImage2D takes: Uint16Array (float16 bits),
 * Float32Array or Uint8Array (srgb8), channels interleaved, rows in file order.
 * @param {ArrayBuffer} bytes - the file as fetched.
 * @param {object} file - its entry in manifest.files (dtype, shape, compression).
 */
export async function texels(bytes, file) {
  let b = await inflated(bytes, file);
  if (file.compression === 'shuffle-zlib') {
    const item = TEXEL_BYTES[file.dtype], ch = file.shape[2], n = b.length / (item * ch), out = new Uint8Array(b.length);
    for (let p = 0; p < item * ch; p++) {
      const at = (p % ch) * item + Math.floor(p / ch), plane = b.subarray(p * n, (p + 1) * n);
      for (let i = 0; i < n; i++) out[i * ch * item + at] = plane[i];
    }
    b = out;
  }
  if (file.dtype === 'float32') return new Float32Array(b.buffer);
  return file.dtype === 'float16' || file.dtype === 'uint16' ? new Uint16Array(b.buffer) : b;
}
