// softarm live viewer: controls, a small orthographic SVG renderer (orbit, pan, zoom) and the
// calls to the JSON API of `softarm serve` (docs/api.md). No dependencies, no network beyond the
// page's own server.
'use strict';

const $ = (id) => document.getElementById(id);
const MODULE_COLOURS = ['#3d6fb6', '#d9822b', '#2f9e74', '#8e5bb5', '#c2455e', '#6b7d2a'];
const CHANNEL_COLOURS = ['#d62728', '#2ca02c', '#1f77b4'];
const DEG = Math.PI / 180;
// Exported SVG/PNG files carry their own font choice (the page's CSS does not go with them).
const SVG_FONT = 'system-ui, "DejaVu Sans", Arial, sans-serif';

const S = {
  robots: [],         // built-in (and --robot) names
  robot: null,        // the request's "robot": a name or TOML text
  custom: null,       // pasted TOML, when one is in use
  desc: null,         // POST /api/robot answer
  mode: 'forward',
  pressures: [],      // kPa, per module, per channel
  gravity: true,
  load: { module: 0, force: [0, 0, 0] },
  targets: [],        // mm, per module (inverse mode)
  selected: 0,        // module whose target is dragged
  forward: null,      // last /api/forward answer
  inverse: null,      // last /api/inverse or /api/inverse_bounded answer
  bounded: true,      // inverse mode: pressures within the bounds (/api/inverse_bounded)
  workspace: null,    // last /api/workspace answer, drawn as dots when `showWorkspace`
  showWorkspace: false,
  shown: null,        // the answer drawn (forward or inverse)
  camera: { yaw: -35 * DEG, pitch: 18 * DEG, scale: 4, pan: [0, 0] },
  section: null,      // last /api/section answer
};

// ---------------------------------------------------------------------------------------------
// Requests: at most one in flight; a newer one supersedes any that waited (never a growing queue).

const channel = () => ({ inFlight: false, pending: null, sent: 0, answered: 0 });
const solver = channel();    // forward and inverse statics
const sectioner = channel(); // the section view
window.viewer = {
  state: S, solver, sectioner,
  idle: () => [solver, sectioner, window.viewer.workspacer].every((c) => !c || (!c.inFlight && !c.pending)),
};

async function post(path, body) {
  const r = await fetch(path, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(body),
  });
  let data;
  try { data = await r.json(); } catch (e) { data = { error: `HTTP ${r.status}` }; }
  if (!r.ok) throw new Error(data.error || `HTTP ${r.status}`);
  return data;
}

function submit(job, ch = solver) {
  if (ch.inFlight) { ch.pending = job; return; }
  ch.inFlight = true;
  ch.sent += 1;
  post(job.path, job.body)
    .then((data) => { if (!ch.pending) { job.done(data, job.body); showError(null); } })
    .catch((e) => { if (!ch.pending) { showError(e.message); if (job.failed) job.failed(e); } })
    .finally(() => {
      ch.inFlight = false;
      ch.answered += 1;
      const next = ch.pending;
      ch.pending = null;
      if (next) submit(next, ch);
    });
}

function loadsBody() {
  const n = S.desc.modules.length;
  const body = { robot: S.robot, gravity: S.gravity, rings: 7 };
  if (S.load.force.some((v) => v !== 0)) {
    body.tip_forces_n = Array.from({ length: n }, (_, i) => (i === S.load.module ? S.load.force.slice() : [0, 0, 0]));
  }
  return body;
}

function solve() {
  if (!S.desc) return;
  if (S.mode === 'inverse') {
    const body = Object.assign(loadsBody(), { tips_mm: S.targets.map((t) => t.slice()) });
    const path = S.bounded ? '/api/inverse_bounded' : '/api/inverse';
    submit({ path, body, done: showInverse, failed: () => setStatus('fail', 'inverse statics: no solution for these targets (see the message)') });
  } else {
    const body = Object.assign(loadsBody(), { pressures_kpa: S.pressures.map((p) => p.slice()) });
    submit({ path: '/api/forward', body, done: showForward, failed: () => setStatus('fail', 'forward statics failed') });
  }
}

// ---------------------------------------------------------------------------------------------
// Robot and controls.

async function init() {
  const list = await (await fetch('/api/robots')).json();
  S.robots = list.robots;
  fillRobotSelect(list.default);
  await loadRobot(list.default);
  bindControls();
}

function fillRobotSelect(current) {
  const sel = $('robot-select');
  sel.innerHTML = '';
  for (const name of S.robots) sel.add(new Option(name, name));
  if (S.custom !== null) sel.add(new Option(`pasted: ${S.desc ? S.desc.name : 'TOML'}`, '\u0000custom'));
  sel.value = current;
}

async function loadRobot(robot) {
  const desc = await post('/api/robot', { robot });
  S.robot = robot;
  S.desc = desc;
  S.pressures = desc.modules.map(() => [0, 0, 0]);
  S.load.module = desc.modules.length - 1;
  S.forward = S.inverse = S.shown = S.section = S.workspace = null;
  S.targets = [];
  buildControls();
  resetView();
  setMode(S.mode === 'inverse' ? 'forward' : S.mode);
  solve();
  if (S.showWorkspace) requestWorkspace();
}

// The workspace overlay: fetched once per robot, gravity and load (its own request channel).
const workspacer = channel();
window.viewer.workspacer = workspacer;
function requestWorkspace() {
  if (!S.desc || !S.showWorkspace) return;
  const body = loadsBody();
  delete body.rings;
  body.points = Math.max(1, Math.min(1500, Math.floor(20000 / S.desc.modules.length)));
  S.workspaceBody = body;
  submit({ path: '/api/workspace', body, done: (data) => { S.workspace = data; draw(); } }, workspacer);
}

function buildControls() {
  const d = S.desc;
  const sliders = $('sliders');
  sliders.innerHTML = '';
  d.modules.forEach((m, n) => {
    const block = document.createElement('div');
    block.className = 'module-block';
    block.innerHTML = `<h4 style="color:${MODULE_COLOURS[n % 6]}">module ${n + 1} · 0 – ${fmt(m.max_pressure_kpa, 0)} kPa</h4>`;
    for (let k = 0; k < 3; k++) {
      const row = document.createElement('div');
      row.className = 'slider-row';
      row.innerHTML = `<span class="ch" style="color:${CHANNEL_COLOURS[k]}">p${k + 1}</span>` +
        `<input type="range" id="p-${n + 1}-${k + 1}" min="0" max="${m.max_pressure_kpa}" step="0.5" value="0" aria-label="module ${n + 1} channel ${k + 1} pressure (kPa)">` +
        `<output id="pv-${n + 1}-${k + 1}">0.0</output>`;
      const input = row.querySelector('input');
      input.addEventListener('input', () => {
        S.pressures[n][k] = Number(input.value);
        row.querySelector('output').textContent = fmt(S.pressures[n][k], 1);
        solve();
      });
      block.appendChild(row);
    }
    sliders.appendChild(block);
  });
  for (const id of ['load-module', 'section-module']) {
    const sel = $(id);
    sel.innerHTML = '';
    d.modules.forEach((_, n) => sel.add(new Option(String(n + 1), String(n))));
  }
  $('load-module').value = String(S.load.module);
  buildTargets();
}

function buildTargets() {
  const box = $('targets');
  box.innerHTML = '';
  S.desc.modules.forEach((_, n) => {
    const row = document.createElement('div');
    row.className = 'target-row';
    row.innerHTML = `<label><input type="radio" name="selected" value="${n}" ${n === S.selected ? 'checked' : ''}> module ${n + 1}</label>` +
      ['x', 'y', 'z'].map((a, i) => `<input type="number" step="0.5" id="t-${n + 1}-${a}" aria-label="module ${n + 1} target ${a} (mm)" data-n="${n}" data-i="${i}">`).join('');
    box.appendChild(row);
  });
  box.querySelectorAll('input[type=radio]').forEach((r) => r.addEventListener('change', () => { S.selected = Number(r.value); draw(); }));
  box.querySelectorAll('input[type=number]').forEach((inp) => inp.addEventListener('change', () => {
    const v = Number(inp.value);
    if (!Number.isFinite(v)) return;
    S.targets[Number(inp.dataset.n)][Number(inp.dataset.i)] = v;
    draw();
    solve();
  }));
}

function syncTargetInputs() {
  S.targets.forEach((t, n) => ['x', 'y', 'z'].forEach((a, i) => {
    const inp = $(`t-${n + 1}-${a}`);
    if (inp && document.activeElement !== inp) inp.value = t[i].toFixed(2);
  }));
}

function setSliders(pressures) {
  pressures.forEach((p, n) => p.forEach((v, k) => {
    const max = S.desc.modules[n].max_pressure_kpa;
    const c = Math.min(Math.max(v, 0), max);
    S.pressures[n][k] = c;
    $(`p-${n + 1}-${k + 1}`).value = String(c);
    $(`pv-${n + 1}-${k + 1}`).textContent = fmt(c, 1);
  }));
}

function setMode(mode) {
  if (mode === 'inverse' && S.forward) S.targets = S.forward.tips_mm.map((t) => t.slice());
  if (mode === 'inverse' && S.targets.length === 0) return;
  if (S.mode === 'inverse' && mode !== 'inverse' && S.inverse) setSliders(S.inverse.pressures_kpa);
  S.mode = mode;
  document.querySelectorAll('#modes button').forEach((b) => b.classList.toggle('active', b.dataset.mode === mode));
  $('forward-panel').hidden = mode === 'inverse';
  $('inverse-panel').hidden = mode !== 'inverse';
  $('section-panel').hidden = mode !== 'section';
  $('view').hidden = mode === 'section';
  $('section-view').hidden = mode !== 'section';
  $('view-help').hidden = mode === 'section';
  syncTargetInputs();
  solve();
  if (mode === 'section') requestSection();
}

function bindControls() {
  $('robot-select').addEventListener('change', async (e) => {
    const key = e.target.value === '\u0000custom' ? S.custom : e.target.value;
    try { await loadRobot(key); } catch (err) { showError(err.message); }
  });
  document.querySelectorAll('#modes button').forEach((b) => b.addEventListener('click', () => setMode(b.dataset.mode)));
  $('gravity').addEventListener('change', (e) => { S.gravity = e.target.checked; S.workspace = null; solve(); requestWorkspace(); });
  $('inverse-bounded').addEventListener('change', (e) => {
    S.bounded = e.target.checked;
    $('inverse-hint-exact').hidden = S.bounded;
    $('inverse-hint-bounded').hidden = !S.bounded;
    solve();
  });
  $('workspace-overlay').addEventListener('change', (e) => {
    S.showWorkspace = e.target.checked;
    if (S.showWorkspace && !S.workspace) requestWorkspace();
    draw();
  });
  $('load-module').addEventListener('change', (e) => { S.load.module = Number(e.target.value); S.workspace = null; solve(); requestWorkspace(); });
  ['fx', 'fy', 'fz'].forEach((a, i) => $(`load-${a}`).addEventListener('input', (e) => {
    const v = Number(e.target.value);
    S.load.force[i] = Number.isFinite(v) ? v : 0;
    S.workspace = null;
    solve();
    requestWorkspace();
  }));
  $('zero-pressures').addEventListener('click', () => { setSliders(S.pressures.map(() => [0, 0, 0])); solve(); });
  $('reset-view').addEventListener('click', () => { resetView(); draw(); });
  $('export-csv').addEventListener('click', exportCsv);
  $('export-svg').addEventListener('click', exportSvg);
  $('export-png').addEventListener('click', exportPng);
  $('section-module').addEventListener('change', requestSection);
  $('section-quantity').addEventListener('change', requestSection);
  // The TOML dialog.
  $('toml-open').addEventListener('click', () => { $('toml-error').textContent = ''; $('toml-dialog').showModal(); });
  $('toml-file').addEventListener('change', async (e) => {
    const f = e.target.files[0];
    if (f) $('toml-text').value = await f.text();
  });
  $('toml-use').addEventListener('click', async () => {
    const text = $('toml-text').value;
    try {
      await post('/api/robot', { robot: text });
      S.custom = text;
      await loadRobot(text);
      fillRobotSelect('\u0000custom');
      $('toml-dialog').close();
    } catch (err) {
      $('toml-error').textContent = err.message;
    }
  });
  bindView();
}

// ---------------------------------------------------------------------------------------------
// Results.

function fmt(v, digits) {
  return Number.isFinite(v) ? v.toFixed(digits) : '—';
}

function showPose(tips, modules) {
  const body = $('pose').querySelector('tbody');
  body.innerHTML = '';
  modules.forEach((m, n) => {
    const tr = document.createElement('tr');
    const cells = [
      ['x', tips[n][0], 2], ['y', tips[n][1], 2], ['z', tips[n][2], 2],
      ['kappa', m.kappa_per_m, 2], ['phi', m.phi_deg, 1], ['length', m.length_mm, 2],
    ];
    tr.innerHTML = `<td style="color:${MODULE_COLOURS[n % 6]}">${n + 1}</td>` +
      cells.map(([k, v, d]) => `<td data-k="${k}" data-value="${v}">${fmt(v, d)}</td>`).join('');
    tr.id = `pose-${n + 1}`;
    body.appendChild(tr);
  });
}

function setStatus(kind, text) {
  const el = $('status');
  el.className = `status ${kind}`;
  el.textContent = text;
}

function showForward(data) {
  S.forward = data;
  if (data.shape) S.shown = data;
  showPose(data.tips_mm, data.modules);
  if (!data.converged) {
    setStatus('fail', `not converged after ${data.iterations} iterations: ${data.termination}`);
  } else if (!data.stable) {
    setStatus('warn', `converged in ${data.iterations} iterations, UNSTABLE (min eigenvalue ${fmt(data.min_eigenvalue, 3)} N/m)`);
  } else {
    setStatus('', `converged in ${data.iterations} iterations · stable (min eigenvalue ${fmt(data.min_eigenvalue, 2)} N/m)`);
  }
  if (data.shape_error) $('status').textContent += ` · not drawn: ${data.shape_error}`;
  draw();
  requestSection();
}

function showInverse(data, body) {
  S.inverse = data;
  if (data.shape) S.shown = data;
  showPose(body.tips_mm, data.modules);
  const table = $('inverse-pressures');
  const bounded = 'residual_mm' in data;
  const rows = data.pressures_kpa.map((p, n) => {
    const max = S.desc.modules[n].max_pressure_kpa;
    const last = bounded
      ? `<td data-k="residual" data-value="${data.residual_mm[n]}">${fmt(data.residual_mm[n], 2)}</td>`
      : `<td>${data.feasible[n] ? 'yes' : '<b style="color:var(--bad)">no</b>'}</td>`;
    return `<tr id="inv-${n + 1}"><td>${n + 1}</td>` + p.map((v, k) => {
      const bad = v < -1e-6 || v > max + 1e-6;
      const at = bounded && data.active_bounds[n].includes(`p${k + 1}=`) ? ' title="at a bound"' : '';
      return `<td data-k="p${k + 1}" data-value="${v}" class="${bad ? 'bad' : ''}"${at}>${fmt(v, 2)}</td>`;
    }).join('') + last + '</tr>';
  });
  table.innerHTML = `<thead><tr><th>module</th><th>p1</th><th>p2</th><th>p3</th><th>${bounded ? 'miss mm' : 'feasible'}</th></tr></thead><tbody>` + rows.join('') + '</tbody>';
  if (bounded) {
    const worst = Math.max(...data.residual_mm.map((r) => r ?? 0));
    const at = data.active_bounds.filter((a) => a).length;
    if (!data.converged) setStatus('warn', `bounded inverse: not converged (${data.status}); nearest point ${fmt(worst, 2)} mm away`);
    else if (worst < 1e-6) setStatus('', `bounded inverse: targets reached (${data.status})${at ? ', some pressures at a bound' : ''}`);
    else setStatus('warn', `bounded inverse: nearest reachable point ${fmt(worst, 2)} mm from the target (${data.status})`);
  } else if (data.all_feasible) setStatus('', 'inverse statics: every pressure within 0 … limit');
  else setStatus('warn', 'inverse statics: infeasible pressures (shown in red)');
  if (data.shape_error) $('status').textContent += ` · not drawn: ${data.shape_error}`;
  syncTargetInputs();
  draw();
}

function showError(message) {
  const el = $('error');
  el.hidden = !message;
  el.textContent = message || '';
}

// ---------------------------------------------------------------------------------------------
// The 3-D view: orthographic projection, painter's algorithm on line segments, SVG output.

function viewSize() {
  const r = $('view').getBoundingClientRect();
  return [Math.max(r.width, 200), Math.max(r.height, 200)];
}

function rotate(p) {
  const { yaw, pitch } = S.camera;
  const x1 = Math.cos(yaw) * p[0] + Math.sin(yaw) * p[2];
  const z1 = -Math.sin(yaw) * p[0] + Math.cos(yaw) * p[2];
  const y2 = Math.cos(pitch) * p[1] - Math.sin(pitch) * z1;
  const z2 = Math.sin(pitch) * p[1] + Math.cos(pitch) * z1;
  return [x1, y2, z2];
}

// World direction of a view-space vector (the inverse rotation).
function unrotate(v) {
  const { yaw, pitch } = S.camera;
  const y1 = Math.cos(pitch) * v[1] + Math.sin(pitch) * v[2];
  const z1 = -Math.sin(pitch) * v[1] + Math.cos(pitch) * v[2];
  return [Math.cos(yaw) * v[0] - Math.sin(yaw) * z1, y1, Math.sin(yaw) * v[0] + Math.cos(yaw) * z1];
}

function project(p) {
  const [w, h] = viewSize();
  const r = rotate(p);
  const s = S.camera.scale;
  return [w / 2 + s * (r[0] - S.camera.pan[0]), h / 2 - s * (r[1] - S.camera.pan[1]), r[2]];
}

function armReach() {
  if (!S.desc) return 50;
  return S.desc.modules.reduce((a, m) => a + m.length_mm, 0);
}

function resetView() {
  const [w, h] = viewSize();
  const reach = armReach();
  S.camera.yaw = -35 * DEG;
  S.camera.pitch = 18 * DEG;
  S.camera.scale = Math.min(w, h) / (2.2 * reach);
  S.camera.pan = [0, 0];
  S.camera.pan = [0, rotate([0, reach * 0.75, 0])[1]];
}

const add3 = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale3 = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
function esc(s) {
  return String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);
}

function draw() {
  const svg = $('view');
  const [w, h] = viewSize();
  svg.setAttribute('viewBox', `0 0 ${w} ${h}`);
  svg.setAttribute('width', w);
  svg.setAttribute('height', h);
  svg.setAttribute('font-family', SVG_FONT);
  const items = [];  // {d: depth, s: svg}
  const line = (a, b, stroke, width, extra = '') => {
    const pa = project(a), pb = project(b);
    items.push({ d: (pa[2] + pb[2]) / 2, s: `<line x1="${pa[0].toFixed(1)}" y1="${pa[1].toFixed(1)}" x2="${pb[0].toFixed(1)}" y2="${pb[1].toFixed(1)}" stroke="${stroke}" stroke-width="${width}" stroke-linecap="round" ${extra}/>` });
  };
  const out = [`<rect x="0" y="0" width="${w}" height="${h}" fill="#ffffff"/>`];

  // Ground grid (y = 0 plane) every 10 mm, drawn behind everything.
  const reach = armReach();
  const g = Math.ceil(reach * 0.9 / 10) * 10;
  for (let v = -g; v <= g + 1e-9; v += 10) {
    for (const [a, b] of [[[v, 0, -g], [v, 0, g]], [[-g, 0, v], [g, 0, v]]]) {
      const pa = project(a), pb = project(b);
      out.push(`<line x1="${pa[0].toFixed(1)}" y1="${pa[1].toFixed(1)}" x2="${pb[0].toFixed(1)}" y2="${pb[1].toFixed(1)}" stroke="${v === 0 ? '#c9ced8' : '#eceef2'}" stroke-width="1"/>`);
    }
  }

  // World axes with 10 mm ticks.
  const axisLen = Math.max(20, Math.round(reach * 0.35 / 10) * 10);
  const axes = [['x', [1, 0, 0], '#d62728'], ['y', [0, 1, 0], '#2ca02c'], ['z', [0, 0, 1], '#1f77b4']];
  const labels = [];
  for (const [name, dir, colour] of axes) {
    line([0, 0, 0], scale3(dir, axisLen), colour, 2, 'opacity="0.85"');
    const pe = project(scale3(dir, axisLen * 1.12));
    labels.push(`<text x="${pe[0].toFixed(1)}" y="${pe[1].toFixed(1)}" fill="${colour}" font-size="12" text-anchor="middle" dominant-baseline="middle">${name} ${axisLen} mm</text>`);
  }

  if (S.shown && S.desc) {
    S.shown.shape.forEach((shape, n) => {
      const m = S.desc.modules[n];
      const colour = MODULE_COLOURS[n % 6];
      const polyline = (pts, stroke, width, extra, closed = false) => {
        for (let i = 0; i + 1 < pts.length; i++) line(pts[i], pts[i + 1], stroke, width, extra);
        if (closed && pts.length > 2) line(pts[pts.length - 1], pts[0], stroke, width, extra);
      };
      // Deformed section rings (Rivlin's map) and faint generators joining them.
      const rings = shape.rings_mm;
      rings.forEach((ring, k) => polyline(ring, colour, k === 0 || k === rings.length - 1 ? 1.6 : 1, 'opacity="0.6"', true));
      for (let k = 0; k + 1 < rings.length; k++) {
        const step = Math.max(1, Math.floor(rings[k].length / 8));
        for (let j = 0; j < rings[k].length; j += step) line(rings[k][j], rings[k + 1][j], colour, 0.8, 'opacity="0.3"');
      }
      // Chamber axes, coloured by channel.
      shape.chamber_axes_mm.forEach((axis, j) => polyline(axis, CHANNEL_COLOURS[(shape.chamber_channels[j] - 1) % 3], 2.2, ''));
      // Backbone.
      polyline(shape.backbone_mm, '#1d2330', 3.2, '');
      // Tip bodies.
      shape.tip_bodies_mm.forEach((c, j) => {
        const b = m.tip_bodies[j];
        const p = project(c);
        const r = Math.max(3, 1.6 * Math.cbrt(b.mass_g) * Math.sqrt(S.camera.scale));
        items.push({ d: p[2] + 1e-3, s: `<circle cx="${p[0].toFixed(1)}" cy="${p[1].toFixed(1)}" r="${r.toFixed(1)}" fill="#4b5563" stroke="#1d2330" stroke-width="1" opacity="0.9"><title>tip body ${fmt(b.mass_g, 1)} g</title></circle>` });
      });
      // Tracked point (the tip unless the robot sets a marker).
      const tip = project(shape.tracked_point_mm);
      items.push({ d: tip[2] + 2e-3, s: `<circle cx="${tip[0].toFixed(1)}" cy="${tip[1].toFixed(1)}" r="4.5" fill="${colour}" stroke="#fff" stroke-width="1.5"/>` });
      labels.push(`<text x="${(tip[0] + 9).toFixed(1)}" y="${(tip[1] - 7).toFixed(1)}" fill="${colour}" font-size="12" font-weight="600">tip ${n + 1}</text>`);
    });
  }

  // The workspace overlay: one small dot per reachable tracked point, in the module's colour.
  if (S.showWorkspace && S.workspace && S.desc) {
    S.workspace.points_mm.forEach((pts, n) => {
      const colour = MODULE_COLOURS[n % 6];
      for (const x of pts) {
        const p = project(x);
        items.push({ d: p[2], s: `<circle class="workspace-dot" cx="${p[0].toFixed(1)}" cy="${p[1].toFixed(1)}" r="1.3" fill="${colour}" opacity="0.35"/>` });
      }
    });
  }

  // Targets (inverse mode): draggable; with the bounded inverse, a ring at the reachable point
  // found and a dashed line from the target to it.
  const targets = [];
  if (S.mode === 'inverse' && S.inverse && S.inverse.achieved_mm) {
    S.inverse.achieved_mm.forEach((a, n) => {
      const t = S.targets[n];
      if (!t) return;
      const pa = project(a), pt = project(t);
      const colour = MODULE_COLOURS[n % 6];
      targets.push(`<g class="achieved" id="achieved-${n + 1}"><line x1="${pt[0].toFixed(1)}" y1="${pt[1].toFixed(1)}" x2="${pa[0].toFixed(1)}" y2="${pa[1].toFixed(1)}" stroke="${colour}" stroke-width="1.2" stroke-dasharray="4 3"/>` +
        `<circle cx="${pa[0].toFixed(1)}" cy="${pa[1].toFixed(1)}" r="6" fill="none" stroke="${colour}" stroke-width="2"><title>reached ${fmt(S.inverse.residual_mm[n], 2)} mm from the target</title></circle></g>`);
    });
  }
  if (S.mode === 'inverse') {
    S.targets.forEach((t, n) => {
      const p = project(t);
      const sel = n === S.selected;
      const colour = MODULE_COLOURS[n % 6];
      targets.push(`<g class="target" id="target-${n + 1}" data-target="${n}" style="cursor:move">` +
        `<circle cx="${p[0].toFixed(1)}" cy="${p[1].toFixed(1)}" r="${sel ? 11 : 9}" fill="${colour}" fill-opacity="0.18" stroke="${colour}" stroke-width="${sel ? 2.5 : 1.5}"/>` +
        `<path d="M${(p[0] - 15).toFixed(1)} ${p[1].toFixed(1)}h30M${p[0].toFixed(1)} ${(p[1] - 15).toFixed(1)}v30" stroke="${colour}" stroke-width="1.2"/></g>`);
    });
  }

  items.sort((a, b) => a.d - b.d);
  // Scale bar: 10 mm.
  const bar = 10 * S.camera.scale;
  const sb = `<g><line x1="${w - 24 - bar}" y1="${h - 24}" x2="${w - 24}" y2="${h - 24}" stroke="#1d2330" stroke-width="2"/>` +
    `<text x="${w - 24 - bar / 2}" y="${h - 32}" font-size="11" text-anchor="middle" fill="#1d2330">10 mm</text></g>`;
  const title = S.desc ? `<text x="16" y="24" font-size="14" font-weight="600" fill="#1d2330">${esc(S.desc.name)} · ${S.mode === 'inverse' ? 'inverse statics' : 'forward statics'}</text>` : '';
  svg.innerHTML = out.join('') + items.map((i) => i.s).join('') + labels.join('') + targets.join('') + sb + title;
}

function bindView() {
  const svg = $('view');
  let drag = null;
  svg.addEventListener('pointerdown', (e) => {
    const t = e.target.closest('[data-target]');
    svg.setPointerCapture(e.pointerId);
    if (t) {
      S.selected = Number(t.dataset.target);
      const radio = document.querySelector(`input[name=selected][value="${S.selected}"]`);
      if (radio) radio.checked = true;
      drag = { kind: 'target', x: e.clientX, y: e.clientY };
    } else {
      drag = { kind: e.shiftKey || e.button === 1 || e.button === 2 ? 'pan' : 'orbit', x: e.clientX, y: e.clientY };
    }
    e.preventDefault();
  });
  svg.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    const s = S.camera.scale;
    if (drag.kind === 'orbit') {
      S.camera.yaw += dx * 0.01;
      S.camera.pitch = Math.max(-89 * DEG, Math.min(89 * DEG, S.camera.pitch + dy * 0.01));
    } else if (drag.kind === 'pan') {
      S.camera.pan[0] -= dx / s;
      S.camera.pan[1] += dy / s;
    } else {
      // Move the target in the plane of the screen through it.
      const d = unrotate([dx / s, -dy / s, 0]);
      S.targets[S.selected] = add3(S.targets[S.selected], d);
      syncTargetInputs();
      solve();
    }
    draw();
  });
  const end = () => { drag = null; };
  svg.addEventListener('pointerup', end);
  svg.addEventListener('pointercancel', end);
  svg.addEventListener('contextmenu', (e) => e.preventDefault());
  svg.addEventListener('dblclick', () => { resetView(); draw(); });
  svg.addEventListener('wheel', (e) => {
    e.preventDefault();
    S.camera.scale *= Math.exp(-e.deltaY * 0.0015);
    S.camera.scale = Math.min(Math.max(S.camera.scale, 0.2), 200);
    draw();
  }, { passive: false });
  window.addEventListener('resize', () => { draw(); drawSection(); });
}

// ---------------------------------------------------------------------------------------------
// The section view (POST /api/section when the server offers it).

function requestSection() {
  if (S.mode !== 'section' || !S.desc || !S.shown) return;
  const n = Number($('section-module').value || 0);
  const m = S.shown.modules[n];
  const body = { robot: S.robot, module: n + 1, kappa_per_m: m.kappa_per_m, phi_deg: m.phi_deg, length_mm: m.length_mm, grid: 64 };
  submit({
    path: '/api/section', body,
    done: (data) => { S.section = data; drawSection(); },
    failed: (e) => { S.section = null; drawSection(e.message); },
  }, sectioner);
}

// Viridis-like colour map: t in [0, 1] → rgb.
const STOPS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
function colourMap(t) {
  const x = Math.min(Math.max(t, 0), 1) * (STOPS.length - 1);
  const i = Math.min(Math.floor(x), STOPS.length - 2), f = x - i;
  const c = STOPS[i].map((v, k) => Math.round(v + f * (STOPS[i + 1][k] - v)));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

function drawSection(message) {
  const svg = $('section-view');
  if (svg.hidden) return;
  const rect = svg.getBoundingClientRect();
  const w = Math.max(rect.width, 300), h = Math.max(rect.height, 300);
  svg.setAttribute('viewBox', `0 0 ${w} ${h}`);
  svg.setAttribute('width', w);
  svg.setAttribute('height', h);
  svg.setAttribute('font-family', SVG_FONT);
  const out = [`<rect x="0" y="0" width="${w}" height="${h}" fill="#ffffff"/>`];
  const d = S.section;
  if (!d) {
    out.push(`<text x="20" y="30" font-size="14" fill="#d92d20">${esc(message || 'no section yet')}</text>`);
    svg.innerHTML = out.join('');
    return;
  }
  const m = S.desc.modules[d.module - 1];
  // Section plane (X, Z) [mm] → screen: X to the right, Z down (looking along −y from the tip).
  const r = m.outer_radius_mm * 1.25;
  const s = Math.min(w - 220, h - 90) / (2 * r);
  const cx = (w - 140) / 2, cy = h / 2 + 10;
  const P = (p) => `${(cx + s * p[0]).toFixed(1)},${(cy + s * p[1]).toFixed(1)}`;
  const poly = (pts, attrs) => `<polygon points="${pts.map(P).join(' ')}" ${attrs}/>`;
  const [lo, hi] = d.density_range_kpa || [0, 0];
  const span = hi - lo > 1e-12 ? hi - lo : 1;
  const g = d.grid, N = g.cells;
  for (let j = 0; j < N; j++) {
    for (let i = 0; i < N; i++) {
      const v = g.density_kpa[j * N + i];
      if (v === null) continue;
      const q = [g.nodes_mm[j * (N + 1) + i], g.nodes_mm[j * (N + 1) + i + 1], g.nodes_mm[(j + 1) * (N + 1) + i + 1], g.nodes_mm[(j + 1) * (N + 1) + i]];
      if (q.some((c) => c === null)) continue;
      const fill = colourMap((v - lo) / span);
      out.push(poly(q, `fill="${fill}" stroke="${fill}" stroke-width="0.6"`));
    }
  }
  const outlines = (o, attrs) => {
    out.push(poly(o.outer, attrs));
    if (o.passage) out.push(poly(o.passage, attrs));
    o.chamber_outer.forEach((c) => out.push(poly(c, attrs)));
    o.chamber_inner.forEach((c) => out.push(poly(c, attrs)));
  };
  outlines(d.initial, 'fill="none" stroke="#98a2b3" stroke-width="1" stroke-dasharray="4 3"');
  outlines(d.deformed, 'fill="none" stroke="#1d2330" stroke-width="1.4"');
  // Direction towards the centre of curvature.
  if (d.kappa_per_m > 1e-9) {
    const a = [d.direction[0] * m.outer_radius_mm * 1.15, d.direction[1] * m.outer_radius_mm * 1.15];
    out.push(`<line x1="${cx}" y1="${cy}" x2="${(cx + s * a[0]).toFixed(1)}" y2="${(cy + s * a[1]).toFixed(1)}" stroke="#d92d20" stroke-width="1.5" marker-end="url(#arrow)"/>`);
  }
  out.push('<defs><marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" orient="auto"><path d="M0 0L10 5L0 10z" fill="#d92d20"/></marker></defs>');
  // Axes labels and a 5 mm bar.
  out.push(`<text x="${cx + s * r}" y="${cy + 4}" font-size="12" fill="#667085">X</text><text x="${cx - 4}" y="${cy + s * r + 12}" font-size="12" fill="#667085">Z</text>`);
  out.push(`<line x1="${cx - s * r}" y1="${h - 24}" x2="${cx - s * r + 5 * s}" y2="${h - 24}" stroke="#1d2330" stroke-width="2"/><text x="${cx - s * r + 2.5 * s}" y="${h - 30}" font-size="11" text-anchor="middle">5 mm</text>`);
  // Colour bar.
  const bx = w - 150, by = 70, bh = h - 160;
  for (let k = 0; k < 50; k++) out.push(`<rect x="${bx}" y="${(by + bh * (1 - (k + 1) / 50)).toFixed(1)}" width="18" height="${(bh / 50 + 0.5).toFixed(1)}" fill="${colourMap(k / 49)}"/>`);
  out.push(`<text x="${bx + 24}" y="${by + 4}" font-size="12">${fmt(hi, 3)} kPa</text><text x="${bx + 24}" y="${by + bh}" font-size="12">${fmt(lo, 3)} kPa</text>`);
  out.push(`<text x="${bx + 60}" y="${by - 26}" font-size="12" fill="#667085" text-anchor="end">energy density</text><text x="${bx + 60}" y="${by - 12}" font-size="12" fill="#667085" text-anchor="end">(E/6)(I₁ − 3)</text>`);
  out.push(`<text x="16" y="24" font-size="14" font-weight="600" fill="#1d2330">${esc(S.desc.name)} · module ${d.module} cross-section (Rivlin flexure map)</text>`);
  out.push(`<text x="16" y="44" font-size="12" fill="#667085">κ = ${fmt(d.kappa_per_m, 2)} 1/m · λ₁ = ${fmt(d.lambda1, 4)} · body energy ${fmt(d.body_energy_j * 1e3, 3)} mJ · dashed: initial section, solid: deformed; arrow: towards the centre of curvature</text>`);
  svg.innerHTML = out.join('');
  $('section-note').textContent = `λ₁ = ${fmt(d.lambda1, 4)}, density ${fmt(lo, 3)} … ${fmt(hi, 3)} kPa (J/m³ ×10³ per initial volume)`;
}

// ---------------------------------------------------------------------------------------------
// Export.

function download(name, type, data) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(data instanceof Blob ? data : new Blob([data], { type }));
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
}

function exportCsv() {
  if (!S.shown) return;
  const inverse = S.mode === 'inverse' && S.inverse;
  const pressures = inverse ? S.inverse.pressures_kpa : S.pressures;
  const tips = inverse ? S.targets : S.forward.tips_mm;
  const modules = S.shown.modules;
  const bounded = inverse && 'residual_mm' in S.inverse;
  const last = bounded ? 'residual_mm' : (inverse ? 'feasible' : 'converged');
  const rows = ['module,p1_kpa,p2_kpa,p3_kpa,x_mm,y_mm,z_mm,kappa_per_m,phi_deg,length_mm,' + last];
  modules.forEach((m, n) => {
    const v = bounded ? S.inverse.residual_mm[n] : (inverse ? S.inverse.feasible[n] : S.forward.converged);
    rows.push([n + 1, ...pressures[n], ...tips[n], m.kappa_per_m, m.phi_deg, m.length_mm, v].join(','));
  });
  download(`softarm-${S.desc.name}-pose.csv`, 'text/csv', rows.join('\n') + '\n');
}

function svgText() {
  const svg = (S.mode === 'section' ? $('section-view') : $('view')).cloneNode(true);
  svg.setAttribute('xmlns', 'http://www.w3.org/2000/svg');
  svg.removeAttribute('hidden');
  return '<?xml version="1.0" encoding="UTF-8"?>\n' + svg.outerHTML;
}

function exportSvg() {
  download(`softarm-${S.desc.name}.svg`, 'image/svg+xml', svgText());
}

function exportPng() {
  const src = S.mode === 'section' ? $('section-view') : $('view');
  const w = Number(src.getAttribute('width')) || 800, h = Number(src.getAttribute('height')) || 600;
  const img = new Image();
  img.onload = () => {
    const canvas = document.createElement('canvas');
    canvas.width = 2 * w;
    canvas.height = 2 * h;
    const ctx = canvas.getContext('2d');
    ctx.scale(2, 2);
    ctx.drawImage(img, 0, 0, w, h);
    canvas.toBlob((blob) => download(`softarm-${S.desc.name}.png`, 'image/png', blob), 'image/png');
  };
  img.src = 'data:image/svg+xml;charset=utf-8,' + encodeURIComponent(svgText());
}

init().catch((e) => showError(`could not start: ${e.message}`));
