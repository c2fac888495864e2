// gpu-weights-worker.js — the colour table's blur weights (gpu-weights.js) made in a module
// worker, so that the page's thread inflates and decodes the examples and issues the
// pyramids' passes meanwhile (gpu-build.js's tableWeightsOffThread starts it). The arrays come
// back transferred, not copied.

import { tableWeights } from './gpu-weights.js';

self.onmessage = ({ data: { table, resolution } }) => {
  try {
    const w = tableWeights(table, resolution);
    self.postMessage({ weights: w }, [w.x.weights.buffer, w.x.band.buffer, ...(w.y ? [w.y.weights.buffer, w.y.band.buffer] : [])]);
  } catch (err) {
    self.postMessage({ error: String(err.message || err) });
  }
};
