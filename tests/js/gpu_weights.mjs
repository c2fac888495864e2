// gpu_weights.mjs — the GPU build's colour-table blur weights (gpu-weights.js's tableWeights) in
// node, for tests/export/test_gpu_weights.py to compare with colorfilter.blur_matrix.
//
//   node tests/js/gpu_weights.mjs PATH/TO/gpu-weights.js < tables.json
//
// stdin: { name: { table: manifest colour_table, resolution } }; stdout: { name: { x, y } }, each
// { weights, band } as base64 of the float32 arrays, plus groups and total; y null for 1D.
import { readFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';

const { tableWeights } = await import(pathToFileURL(process.argv[2]).href);
const b64 = (a) => Buffer.from(a.buffer, a.byteOffset, a.byteLength).toString('base64');
const out = {};
for (const [name, { table, resolution }] of Object.entries(JSON.parse(readFileSync(0, 'utf8')))) {
  const { x, y } = tableWeights(table, resolution);
  out[name] = {
    x: { weights: b64(x.weights), band: b64(x.band), groups: x.groups, total: x.total },
    y: y && { weights: b64(y.weights), band: b64(y.band), groups: y.groups, total: y.total },
  };
}
process.stdout.write(JSON.stringify(out));
