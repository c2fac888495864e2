// check_ktx2.mjs — read .ktx2 files with ktx-parse (an independent KTX 2.0 reader) and
// print what tests/export/test_bake_ktx2_readers.py compares with the arrays: one JSON object, keyed by path.
//
//   node tests/js/check_ktx2.mjs FILE.ktx2 [FILE.ktx2 ...]
//
// Per file: the header fields, the data format descriptor, the key/value data (strings),
// per level its byte offset, length, SHA-256 and first and last texel (decoded as float32,
// float16 or uint8 per the DFD's bit length; a Zstandard-supercompressed level (scheme 2) is
// decoded first by three's zstddec (the decoder three's KTX2Loader uses), a ZLIB one (scheme 3,
// earlier bakes) by node's zlib, and the decoded SHA-256 given too), and whether ktx-parse's
// own writer reproduces the file byte for byte (a check of the container layout: alignment,
// padding, ordering).
import { createHash } from 'node:crypto';
import { readFileSync } from 'node:fs';
import { inflateSync } from 'node:zlib';
import { read, write } from 'ktx-parse';
import { ZSTDDecoder } from 'three/examples/jsm/libs/zstddec.module.js';

const zstd = new ZSTDDecoder();
await zstd.init();
const decode = { 0: (d) => d, 2: (d, n) => zstd.decode(d, n), 3: (d) => new Uint8Array(inflateSync(d)) };

function half(bits) {
	const s = bits & 0x8000 ? -1 : 1;
	const e = (bits >> 10) & 0x1f;
	const f = bits & 0x3ff;
	if (e === 0) return s * f * 2 ** -24;
	if (e === 31) return f ? Number.NaN : s * Number.POSITIVE_INFINITY;
	return s * (1 + f / 1024) * 2 ** (e - 15);
}

function texel(view, offset, channels, bytes) {
	const out = [];
	for (let c = 0; c < channels; c++) {
		const at = offset + c * bytes;
		out.push(bytes === 4 ? view.getFloat32(at, true) : bytes === 2 ? half(view.getUint16(at, true)) : view.getUint8(at));
	}
	return out;
}

function describe(path) {
	const buf = new Uint8Array(readFileSync(path));
	const ktx = read(buf);
	const dfd = ktx.dataFormatDescriptor[0];
	const channels = dfd.samples.length;
	const bytes = (dfd.samples[0].bitLength + 1) / 8;
	const levels = ktx.levels.map((level) => {
		const stored = level.levelData;
		const data = decode[ktx.supercompressionScheme](stored, Number(level.uncompressedByteLength));
		const view = new DataView(data.buffer, data.byteOffset, data.byteLength);
		const texelBytes = channels * bytes;
		return {
			byteOffset: stored.byteOffset,
			byteLength: stored.byteLength,
			uncompressedByteLength: Number(level.uncompressedByteLength),
			sha256: createHash('sha256').update(stored).digest('hex'),
			inflatedSha256: createHash('sha256').update(data).digest('hex'),
			inflatedLength: data.byteLength,
			first: texel(view, 0, channels, bytes),
			last: texel(view, data.byteLength - texelBytes, channels, bytes),
		};
	});
	const keyValue = {};
	for (const [key, value] of Object.entries(ktx.keyValue)) {
		keyValue[key] = typeof value === 'string' ? value : Buffer.from(value).toString('utf8').replace(/\0$/, '');
	}
	const rewritten = write(ktx, { keepWriter: true });
	return {
		vkFormat: ktx.vkFormat,
		typeSize: ktx.typeSize,
		pixelWidth: ktx.pixelWidth,
		pixelHeight: ktx.pixelHeight,
		pixelDepth: ktx.pixelDepth,
		layerCount: ktx.layerCount,
		faceCount: ktx.faceCount,
		levelCount: ktx.levelCount,
		supercompressionScheme: ktx.supercompressionScheme,
		dfd: {
			vendorId: dfd.vendorId,
			descriptorType: dfd.descriptorType,
			versionNumber: dfd.versionNumber,
			colorModel: dfd.colorModel,
			colorPrimaries: dfd.colorPrimaries,
			transferFunction: dfd.transferFunction,
			flags: dfd.flags,
			texelBlockDimension: dfd.texelBlockDimension,
			bytesPlane: dfd.bytesPlane,
			samples: dfd.samples.map((s) => ({
				bitOffset: s.bitOffset,
				bitLength: s.bitLength,
				channelType: s.channelType,
				samplePosition: s.samplePosition,
				sampleLower: s.sampleLower >>> 0,
				sampleUpper: s.sampleUpper >>> 0,
			})),
		},
		keyValue,
		levels,
		fileBytes: buf.byteLength,
		rewriteIdentical: Buffer.compare(Buffer.from(rewritten), Buffer.from(buf)) === 0,
	};
}

const paths = process.argv.slice(2);
if (paths.length === 0) {
	console.error('usage: node check_ktx2.mjs FILE.ktx2 [FILE.ktx2 ...]');
	process.exit(2);
}
const out = {};
for (const p of paths) out[p] = describe(p);
process.stdout.write(`${JSON.stringify(out)}\n`);
