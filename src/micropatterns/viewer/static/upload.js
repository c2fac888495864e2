// micropatterns viewer: a pattern's bake onto the GPU. Its .bin files come in one answer
// (GET /cache/ID/texels), are decoded by the bake's own decoder (micropatterns.export's
// bin_texels.js, served at /micropatterns-bin.js) and uploaded level by level as stored; its
// programs are compiled from the server's sources, once per text (gl.js's cachedProgram).

import { TEXEL_BYTES, texels } from "/micropatterns-bin.js";
import { cachedProgram, gl, keepPrograms, programsCompiled } from "./gl.js";
import { isLiveTable } from "./live_table.js";
import { S, fetchBin } from "./state.js";

const shown = [];       // what to call after each pattern is loaded (onPattern)

/**
 * Call `fn(info)` after each pattern is loaded, in the order of registration.
 * @param {function(object): void} fn
 */
export function onPattern(fn) { shown.push(fn); }

// The bake's texels, as stored: float16 -> HALF_FLOAT into RGBA16F / R16F, float32 ->
// FLOAT, srgb8 (the colour table) -> SRGB8_ALPHA8, decoded to linear by the GPU before it
// filters; 4 channels (moments, colour table) or 1 (the covariance C12).
function texelData(data, dtype, channels) {
  const one = channels === 1;
  const format = one ? gl.RED : gl.RGBA;
  if (dtype === "srgb8") return { data, type: gl.UNSIGNED_BYTE, internal: gl.SRGB8_ALPHA8, format };
  return dtype === "float16"
    ? { data, type: gl.HALF_FLOAT, internal: one ? gl.R16F : gl.RGBA16F, format }
    : { data, type: gl.FLOAT, internal: one ? gl.R32F : gl.RGBA32F, format };
}

// Every level of the project's pyramid uploaded as it is: never generateMipmap (the levels
// are deblurred means and exact block variances, not box-filtered copies).
function mipTexture(levels, dtype, side, channels = 4) {
  const tex = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
  levels.forEach((buf, l) => {
    const s = Math.max(1, side >> l);
    const d = texelData(buf, dtype, channels);
    gl.texImage2D(gl.TEXTURE_2D, l, d.internal, s, s, 0, d.format, d.type, d.data);
  });
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_BASE_LEVEL, 0);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAX_LEVEL, levels.length - 1);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.REPEAT);
  return tex;
}

function tableTexture(buf, dtype, nx, ny) {
  const tex = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  const d = texelData(buf, dtype, 4);
  gl.texImage2D(gl.TEXTURE_2D, 0, d.internal, nx, ny, 0, d.format, d.type, d.data);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
  return tex;
}

/**
 * A file sent with only its first `sent` channels (the others zero: bundle.trim), as stored.
 * @param {ArrayBuffer} part
 * @param {object} file - its manifest entry (shape, dtype)
 * @param {number} sent
 * @returns {ArrayBuffer}
 */
export function withZeros(part, file, sent) {
  const ch = file.shape[2];
  if (sent === ch) return part;
  const n = file.shape[0] * file.shape[1], item = TEXEL_BYTES[file.dtype];
  if (sent === 0) return new ArrayBuffer(n * ch * item);
  // A texel's channels sent as one word where they fit one (moments_l0: two float16, one
  // Uint32 a texel): one copy a texel, not one a channel.
  const word = { 1: Uint8Array, 2: Uint16Array, 4: Uint32Array }[sent * item];
  if (word && (ch * item) % (sent * item) === 0) {
    const src = new word(part), out = new word((n * ch * item) / (sent * item)), step = ch / sent;
    for (let i = 0; i < n; i++) out[i * step] = src[i];
    return out.buffer;
  }
  const T = { 1: Uint8Array, 2: Uint16Array, 4: Uint32Array }[item];
  const src = new T(part), out = new T(n * ch);
  for (let i = 0, j = 0, o = 0; i < n; i++, o += ch) for (let c = 0; c < sent; c++) out[o + c] = src[j++];
  return out.buffer;
}

/**
 * Load the pattern `info` (a page_pattern JSON of the server): its textures and programs
 * replace those on screen, then the onPattern functions run.
 * @param {object} info
 * @returns {Promise<void>}
 */
export async function loadPattern(info) {
  const t0 = performance.now();
  const manifest = info.bake_manifest;
  const files = manifest.files;
  const nlev = manifest.levels;
  // The texels the server lists (page.texel_names: moments, the covariance of two noises, the
  // table), fetched in one request and cut at the sizes it gives; the table on screen is kept
  // where it is the server's of the same digest (not one drawn live).
  const was = S.gpu;
  const holds = !!was && was.tableDigest === info.texels.table && !isLiveTable(was.table);
  // A design's answer may carry its texels (micropatterns.viewer.bundle: without the table
  // where the page held it when it asked, each file without its trailing zero channels).
  const b = info.bundle;
  if (b && !b.names.includes("colour_table") && !holds) {
    // The table on screen is not the one it left out any more (a colour edit drawn meanwhile).
    delete info.bundle;
    return loadPattern(info);
  }
  const keepTable = b ? !b.names.includes("colour_table") : holds;
  const names = b ? b.names : keepTable ? info.texels.names.slice(0, -1) : info.texels.names;
  const sizes = b ? b.bytes : info.texels.bytes;
  const all = b ? b.data : await fetchBin(keepTable ? `${info.texels.url}?table=0` : info.texels.url);
  // Another pattern came meanwhile (its load deleted the table kept): fetch it all.
  // (Only after the fetch: with a bundle nothing was awaited since `was`.)
  if (keepTable && S.gpu !== was) return loadPattern(info);
  const tFiles = performance.now();
  let at = b ? b.at : 0;
  const bufs = await Promise.all(names.map((name, i) => {
    const part = all.slice(at, at + sizes[i]);
    at += sizes[i];
    // A file sent without a channel (covariance_l0: zeros) is uploaded as null, which WebGL
    // defines as zeros: the same texels, without their bytes built and copied to the GPU.
    if (b && b.sent[i] === 0) return null;
    return texels(b ? withZeros(part, files[name], b.sent[i]) : part, files[name]);
  }));
  const tDecoded = performance.now();
  delete info.bundle;     // its bytes are the textures' now
  const hasCov = names.includes("covariance_l0");
  const table = keepTable ? null : bufs.pop();
  const covBufs = hasCov ? bufs.splice(nlev, nlev) : [];
  // The programs, by their text: a noise edit's are the last pattern's (compiling them again
  // on llvmpipe took 1.4-1.6 s).
  const sh = info.shaders;
  const compiled = programsCompiled();
  const progs = {};
  for (const m of Object.keys(sh.plane)) progs[m] = cachedProgram(sh.vertex, sh.plane[m], `plane.frag (MP_MODE ${m})`);
  const present = cachedProgram(sh.vertex, sh.present, "view_present.frag");
  const footprint = cachedProgram(sh.vertex, sh.footprint, "view_footprint.frag");
  const tCompiled = performance.now();
  const [ny, nx] = files.colour_table.shape;
  const next = {
    progs, present, footprint,
    moments: mipTexture(bufs, files.moments_l0.dtype, manifest.example_side),
    covariance: hasCov ? mipTexture(covBufs, files.covariance_l0.dtype, manifest.example_side, 1) : null,
    table: keepTable ? was.table : tableTexture(table, files.colour_table.dtype, nx, ny),
    tableDigest: info.texels.table,
    vao: gl.createVertexArray(),
  };
  const tUploaded = performance.now();
  const old = S.gpu;
  S.gpu = next;
  S.pattern = info;
  S.manifest = manifest;
  S.frameMs = [];
  keepPrograms(sh.vertex, [...Object.values(sh.plane), ...Object.values(sh.correlated), ...Object.values(sh.shading),
                           ...Object.values(sh.colour_pass), sh.present, sh.footprint]);
  if (old) {
    gl.deleteTexture(old.moments);
    if (old.covariance) gl.deleteTexture(old.covariance);
    // live_table.js's builder keeps its own; a table kept is the new pattern's.
    if (!isLiveTable(old.table) && old.table !== next.table) gl.deleteTexture(old.table);
    gl.deleteVertexArray(old.vao);
  }
  for (const fn of shown) fn(info);
  S.loadStages = { bytes: at - (b ? b.at : 0), bundled: !!b, files: tFiles - t0, decode: tDecoded - tFiles, compile: tCompiled - tDecoded, compiled: programsCompiled() - compiled,
                   upload: tUploaded - tCompiled, shown: performance.now() - tUploaded };
}
