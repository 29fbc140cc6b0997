// ONNX Runtime timing of the RegNetX-400MF trunk at 1x3x192x256 (export_onnx.py), with 1 and 2
// intra-op threads: node bench_ort.js [model.onnx] [seconds per setting]
'use strict';
const ort = require('onnxruntime-node');
const path = require('path');

async function timeSession(model, threads, seconds) {
  const session = await ort.InferenceSession.create(model, {
    intraOpNumThreads: threads,
    interOpNumThreads: 1,
    executionMode: 'sequential',
    graphOptimizationLevel: 'all',
  });
  const data = new Float32Array(3 * 192 * 256);
  for (let i = 0; i < data.length; ++i) data[i] = Math.sin(i * 0.37);
  const feeds = { rgb: new ort.Tensor('float32', data, [1, 3, 192, 256]) };
  for (let i = 0; i < 20; ++i) await session.run(feeds);  // warm-up
  const times = [];
  const end = process.hrtime.bigint() + BigInt(Math.round(seconds * 1e9));
  while (process.hrtime.bigint() < end) {
    const t0 = process.hrtime.bigint();
    await session.run(feeds);
    times.push(Number(process.hrtime.bigint() - t0) / 1e6);
  }
  times.sort((a, b) => a - b);
  const mean = times.reduce((a, b) => a + b, 0) / times.length;
  return { threads, runs: times.length, median: times[times.length >> 1], mean, min: times[0] };
}

(async () => {
  const model = process.argv[2] || path.join(__dirname, 'regnet_x_400mf_trunk.onnx');
  const seconds = Number(process.argv[3] || 3);
  console.log(`onnxruntime-node ${require('onnxruntime-node/package.json').version}, ${model}`);
  for (const threads of [1, 2]) {
    const r = await timeSession(model, threads, seconds);
    console.log(`ORT threads=${r.threads} runs=${r.runs} median=${r.median.toFixed(3)} ms ` +
                `mean=${r.mean.toFixed(3)} ms min=${r.min.toFixed(3)} ms ` +
                `(${(0.81 / (r.median * 1e-3)).toFixed(1)} GFLOP/s at 0.81 GFLOP)`);
  }
})();
