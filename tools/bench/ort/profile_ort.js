// ONNX Runtime per-stage profile of the RegNetX-400MF trunk (export_onnx.py): ms per run of the
// stem and of stages 1-4 (sums of ORT's per-node kernel times), with 1 and 2 intra-op threads.
//   node profile_ort.js [model.onnx] [runs]
// Prints "ORT-stage threads=T stem=.. stage1=.. ... nodes=.. run=.." (ms); compare with
// bench_net2d's BM_RegNetStages counters. ORT writes its JSON trace to a temporary folder.
'use strict';
const ort = require('onnxruntime-node');
const fs = require('fs');
const os = require('os');
const path = require('path');

// Node names keep the PyTorch module path: /stem/..., /trunk_output/block3/block3-4/...
function stageOf(name) {
  if (name.includes('stem')) return 'stem';
  const m = name.match(/block(\d)/);
  return m ? 'stage' + m[1] : 'other';
}

async function profile(model, threads, runs) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'ort-profile-'));
  const session = await ort.InferenceSession.create(model, {
    intraOpNumThreads: threads,
    interOpNumThreads: 1,
    executionMode: 'sequential',
    graphOptimizationLevel: 'all',
    enableProfiling: true,
    profileFilePrefix: path.join(dir, 'ort'),
  });
  const data = new Float32Array(3 * 192 * 256);
  for (let i = 0; i < data.length; ++i) data[i] = Math.sin(i * 0.37);
  const feeds = { rgb: new ort.Tensor('float32', data, [1, 3, 192, 256]) };
  const warmup = 20;
  for (let i = 0; i < warmup + runs; ++i) await session.run(feeds);
  session.endProfiling();
  const file = fs.readdirSync(dir).map((f) => path.join(dir, f))[0];
  const events = JSON.parse(fs.readFileSync(file, 'utf8'));
  fs.rmSync(dir, { recursive: true });
  // Per run: model_run events in order; node events fall inside one of them.
  const runEv = events.filter((e) => e.cat === 'Session' && e.name === 'model_run').slice(warmup);
  const t0 = runEv[0].ts;
  const nodes = events.filter((e) => e.cat === 'Node' && e.name.endsWith('_kernel_time') && e.ts >= t0);
  const perStage = {};
  let nodeSum = 0;
  for (const e of nodes) {
    const s = stageOf(e.name);
    perStage[s] = (perStage[s] || 0) + e.dur / 1000 / runEv.length;
    nodeSum += e.dur / 1000 / runEv.length;
  }
  const durs = runEv.map((e) => e.dur / 1000).sort((a, b) => a - b);
  const order = ['stem', 'stage1', 'stage2', 'stage3', 'stage4', 'other'];
  const parts = order.filter((s) => perStage[s] !== undefined).map((s) => `${s}=${perStage[s].toFixed(3)}`);
  console.log(`ORT-stage threads=${threads} ${parts.join(' ')} nodes=${nodeSum.toFixed(3)} ` +
              `run_median=${durs[durs.length >> 1].toFixed(3)} (ms, mean of ${runEv.length} runs)`);
}

(async () => {
  const model = process.argv[2] || path.join(__dirname, 'regnet_x_400mf_trunk.onnx');
  const runs = Number(process.argv[3] || 200);
  for (const threads of [1, 2]) await profile(model, threads, runs);
})();
