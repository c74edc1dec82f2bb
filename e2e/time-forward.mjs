// Latency of `POST /api/forward` for the built-in two-module arm (stiff-flop-2016), measured from
// a client on the same machine over one kept-alive connection: 20 warm-up requests, then 500
// timed ones cycling through 25 pressure sets (the page's default request: 24 backbone segments,
// 7 rings). Prints the median, 90th percentile and maximum [ms].
//
// Usage: node time-forward.mjs [path/to/softarm]   (default: ../target/release/softarm)

import { spawn } from 'node:child_process';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const binary = path.resolve(process.argv[2] || path.join(here, '..', 'target', 'release', 'softarm'));
const child = spawn(binary, ['serve', '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
const base = await new Promise((resolve) => {
  let text = '';
  child.stdout.on('data', (c) => {
    text += c;
    const m = text.match(/http:\/\/127\.0\.0\.1:\d+/);
    if (m) resolve(m[0]);
  });
});

const body = (k) => JSON.stringify({
  robot: 'stiff-flop-2016',
  pressures_kpa: [[(k % 5) * 2, 0, 1], [0, (k % 25) * 3, 10]],
  rings: 7,
});
const once = async (k) => {
  const t0 = process.hrtime.bigint();
  const r = await fetch(`${base}/api/forward`, { method: 'POST', body: body(k) });
  const v = await r.json();
  const t1 = process.hrtime.bigint();
  if (r.status !== 200 || !v.converged) throw new Error(`request ${k}: ${r.status} ${JSON.stringify(v).slice(0, 200)}`);
  return Number(t1 - t0) / 1e6;
};
for (let k = 0; k < 20; k++) await once(k);
const times = [];
for (let k = 0; k < 500; k++) times.push(await once(k));
times.sort((a, b) => a - b);
const q = (f) => times[Math.min(times.length - 1, Math.floor(f * times.length))];
console.log(`POST /api/forward (stiff-flop-2016, 500 requests): median ${q(0.5).toFixed(2)} ms, p90 ${q(0.9).toFixed(2)} ms, max ${times[times.length - 1].toFixed(2)} ms`);
child.kill();
