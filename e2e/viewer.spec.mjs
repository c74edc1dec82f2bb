// End-to-end test of `softarm serve` in a real headless browser (Debian's Chromium driven by
// playwright-core): the page loads, a slider moves the arm and the displayed tip equals the API's
// answer, inverse mode follows a dragged target, a pasted bad TOML shows its error, the page makes
// no request outside its own server, and a screenshot is not blank.
//
// Usage: node viewer.spec.mjs [path/to/softarm]   (default: ../target/release/softarm)
// Writes the screenshots to e2e/out/. Prints "N passed, M failed"; exit status 1 on a failure.

import { execFileSync, spawn } from 'node:child_process';
import { mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const binary = path.resolve(process.argv[2] || path.join(here, '..', 'target', 'release', 'softarm'));
const outDir = path.join(here, 'out');
mkdirSync(outDir, { recursive: true });

let passed = 0;
let failed = 0;
function check(name, ok, detail = '') {
  if (ok) {
    passed += 1;
    console.log(`ok   ${name}`);
  } else {
    failed += 1;
    console.log(`FAIL ${name}${detail ? `: ${detail}` : ''}`);
  }
}

/** Starts `softarm serve --port 0` and resolves with [child, base URL] once it prints the URL. */
function startServer() {
  return new Promise((resolve, reject) => {
    const child = spawn(binary, ['serve', '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
    let text = '';
    const timer = setTimeout(() => reject(new Error(`no URL from softarm serve: ${text}`)), 20000);
    child.on('error', reject);
    child.on('exit', (code) => reject(new Error(`softarm serve exited (${code}): ${text}`)));
    child.stdout.on('data', (chunk) => {
      text += chunk;
      const m = text.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (m) {
        clearTimeout(timer);
        resolve([child, m[0].replace(/\/$/, '')]);
      }
    });
  });
}

async function api(base, endpoint, body) {
  const r = await fetch(`${base}${endpoint}`, { method: 'POST', body: JSON.stringify(body) });
  return [r.status, await r.json()];
}

/** Waits until the page has no request in flight or waiting, and at least `answered` answers. */
async function settle(page, answered) {
  await page.waitForFunction((n) => window.viewer && window.viewer.idle() && window.viewer.solver.answered >= n, answered, { timeout: 20000 });
}

const answeredCount = (page) => page.evaluate(() => window.viewer.solver.answered);

/** Displayed pose table: per module {x, y, z, kappa, phi, length} as {text, value}. */
function readPose(page) {
  return page.$$eval('#pose tbody tr', (rows) => rows.map((tr) => {
    const o = {};
    tr.querySelectorAll('td[data-k]').forEach((td) => { o[td.dataset.k] = { text: td.textContent, value: Number(td.dataset.value) }; });
    return o;
  }));
}

/** Fraction of non-white pixels and number of distinct colours of a PNG, decoded by the browser. */
function pixelStats(page, png) {
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width;
    c.height = img.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let ink = 0;
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] < 245 || d[i + 1] < 245 || d[i + 2] < 245) ink += 1;
      if (i % 40 === 0) colours.add((d[i] >> 3) * 1024 + (d[i + 1] >> 3) * 32 + (d[i + 2] >> 3));
    }
    return { ink: ink / (d.length / 4), colours: colours.size, width: c.width, height: c.height };
  }, png.toString('base64'));
}

async function main() {
  const [server, base] = await startServer();
  const profile = mkdtempSync(path.join(tmpdir(), 'softarm-e2e-profile-'));
  let context;
  try {
    // A persistent context is Playwright's way of passing a fresh --user-data-dir.
    context = await chromium.launchPersistentContext(profile, {
      executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
      headless: true,
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
        '--disable-background-networking', '--disable-component-update', '--disable-sync'],
      viewport: { width: 1400, height: 860 },
      acceptDownloads: true,
    });
    const page = context.pages()[0] || (await context.newPage());
    const foreign = [];
    const consoleErrors = [];
    page.on('request', (req) => { if (!req.url().startsWith(base) && !req.url().startsWith('data:') && !req.url().startsWith('blob:')) foreign.push(req.url()); });
    page.on('console', (msg) => { if (msg.type() === 'error' && !/Failed to load resource/.test(msg.text())) consoleErrors.push(msg.text()); });
    page.on('pageerror', (e) => consoleErrors.push(String(e)));

    // 1. The page loads and shows the rest pose.
    await page.goto(`${base}/`);
    await page.waitForSelector('#pose tbody tr');
    await settle(page, 1);
    const rest = await readPose(page);
    const modules = rest.length;
    check('page shows one pose row per module', modules >= 1, `${modules} rows`);
    const [, restApi] = await api(base, '/api/forward', { pressures_kpa: Array.from({ length: modules }, () => [0, 0, 0]) });
    check('rest tip equals the API', Math.abs(rest[modules - 1].y.value - restApi.tips_mm[modules - 1][1]) < 1e-9);

    // 2. Move a slider (mouse drag on the last module's channel 1) and compare with the API.
    const slider = page.locator(`#p-${modules}-1`);
    const box = await slider.boundingBox();
    const before = await answeredCount(page);
    await page.mouse.move(box.x + 4, box.y + box.height / 2);
    await page.mouse.down();
    for (let i = 1; i <= 10; i++) await page.mouse.move(box.x + 4 + (i / 10) * box.width * 0.45, box.y + box.height / 2);
    await page.mouse.up();
    await settle(page, before + 1);
    const pressures = await page.evaluate(() => window.viewer.state.pressures);
    const moved = pressures[modules - 1][0];
    check('slider drag sets a pressure', moved > 10, `p = ${moved} kPa`);
    const shown = await readPose(page);
    const [status, fwd] = await api(base, '/api/forward', { robot: await page.evaluate(() => window.viewer.state.robot), pressures_kpa: pressures });
    check('API answers the same forward request', status === 200 && fwd.converged, JSON.stringify(fwd).slice(0, 200));
    const tip = fwd.tips_mm[modules - 1];
    const row = shown[modules - 1];
    check('displayed tip changed', Math.hypot(row.x.value - rest[modules - 1].x.value, row.y.value - rest[modules - 1].y.value, row.z.value - rest[modules - 1].z.value) > 1, JSON.stringify(row));
    check('displayed tip values equal the API (bit for bit)', row.x.value === tip[0] && row.y.value === tip[1] && row.z.value === tip[2], `${JSON.stringify(row)} vs ${tip}`);
    check('displayed tip text is the API value to 0.01 mm', row.x.text === tip[0].toFixed(2) && row.y.text === tip[1].toFixed(2) && row.z.text === tip[2].toFixed(2));
    check('displayed κ equals the API', row.kappa.value === fwd.modules[modules - 1].kappa_per_m);
    const statusText = await page.textContent('#status');
    check('status says converged', /converged/.test(statusText), statusText);
    await page.screenshot({ path: path.join(outDir, 'forward.png') });

    // A burst of 60 slider events (a fast drag): superseded requests are dropped, so only a few
    // are sent, and the display ends at the last position's equilibrium.
    const sentBefore = await page.evaluate(() => window.viewer.solver.sent);
    await page.evaluate((n) => {
      const input = document.getElementById(`p-${n}-2`);
      for (let k = 1; k <= 60; k++) {
        input.value = String(k * 0.5);
        input.dispatchEvent(new Event('input'));
      }
    }, modules);
    await settle(page, 0);
    const sentBurst = (await page.evaluate(() => window.viewer.solver.sent)) - sentBefore;
    check('a burst of 60 slider events sends at most 2 requests', sentBurst >= 1 && sentBurst <= 2, `${sentBurst} sent`);
    const burstP = await page.evaluate(() => window.viewer.state.pressures);
    const [, burstApi] = await api(base, '/api/forward', { pressures_kpa: burstP });
    const burstRow = (await readPose(page))[modules - 1];
    check('after the burst the display shows the last position', burstP[modules - 1][1] === 30 && burstRow.x.value === burstApi.tips_mm[modules - 1][0], JSON.stringify(burstP));

    // 3. Inverse mode: drag the last module's target; the page shows the API's pressures.
    const n0 = await answeredCount(page);
    await page.click('#mode-inverse');
    await settle(page, n0 + 1);
    const target = page.locator(`#target-${modules}`);
    check('inverse mode shows a target per module', (await page.locator('g.target').count()) === modules);
    const tb = await target.boundingBox();
    const [cx, cy] = [tb.x + tb.width / 2, tb.y + tb.height / 2];
    const startTarget = await page.evaluate((n) => window.viewer.state.targets[n - 1].slice(), modules);
    const n1 = await answeredCount(page);
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    for (let i = 1; i <= 12; i++) await page.mouse.move(cx - 2.5 * i, cy - 1.5 * i);
    await page.mouse.up();
    await settle(page, n1 + 1);
    const targets = await page.evaluate(() => window.viewer.state.targets);
    const movedBy = Math.hypot(...targets[modules - 1].map((v, i) => v - startTarget[i]));
    check('dragging moves the target', movedBy > 1, `${movedBy.toFixed(3)} mm`);
    const robotKey = await page.evaluate(() => window.viewer.state.robot);
    const [istatus, inv] = await api(base, '/api/inverse_bounded', { robot: robotKey, tips_mm: targets });
    check('API answers the same bounded inverse request', istatus === 200, JSON.stringify(inv).slice(0, 300));
    const readInverse = () => page.$$eval('#inverse-pressures tbody tr', (rows) => rows.map((tr) => [...tr.querySelectorAll('td[data-k]')].map((td) => ({ k: td.dataset.k, value: Number(td.dataset.value), bad: td.classList.contains('bad') }))));
    const shownP = await readInverse();
    check('inverse mode uses the bounded inverse by default: displayed pressures and misses equal the API', istatus === 200 && shownP.length === modules && shownP.every((r, n) => r.slice(0, 3).every((c, k) => c.value === inv.pressures_kpa[n][k]) && r[3].k === 'residual' && r[3].value === inv.residual_mm[n]), JSON.stringify(shownP));
    check('bounded pressures are never marked infeasible', shownP.every((r) => r.every((c) => !c.bad)));
    check('the reachable point found is drawn for every module', (await page.locator('g.achieved').count()) === modules);
    // The exact inverse on request: infeasible pressures are marked exactly when the API says so.
    const nx = await answeredCount(page);
    await page.click('#inverse-bounded');
    await settle(page, nx + 1);
    const [estatus, exact] = await api(base, '/api/inverse', { robot: robotKey, tips_mm: targets });
    const shownE = await readInverse();
    check('unbounded: displayed pressures equal /api/inverse', estatus === 200 && shownE.every((r, n) => r.every((c, k) => c.value === exact.pressures_kpa[n][k])), JSON.stringify(shownE));
    check('infeasible pressures are marked exactly when the API says so', estatus === 200 && shownE.every((r, n) => r.some((c) => c.bad) === !exact.feasible[n]));
    const ny = await answeredCount(page);
    await page.click('#inverse-bounded');
    await settle(page, ny + 1);
    // The workspace overlay: one dot per point of the API's cloud.
    await page.click('#workspace-overlay');
    await page.waitForFunction(() => window.viewer.state.workspace !== null && window.viewer.idle(), null, { timeout: 30000 });
    const wsBody = await page.evaluate(() => window.viewer.state.workspaceBody);
    const [wstatus, ws] = await api(base, '/api/workspace', wsBody);
    const dots = await page.locator('circle.workspace-dot').count();
    check('workspace overlay: a dot per reachable point of /api/workspace', wstatus === 200 && dots === ws.points_mm.flat().length && dots > 0, `${dots} dots`);
    await page.click('#workspace-overlay');
    check('workspace overlay can be hidden', (await page.locator('circle.workspace-dot').count()) === 0);
    const targetInput = Number(await page.inputValue(`#t-${modules}-x`));
    check('target coordinates shown in the inputs', Math.abs(targetInput - targets[modules - 1][0]) < 0.006);
    const shot = await page.screenshot({ path: path.join(outDir, 'viewer.png') });
    const stats = await pixelStats(page, shot);
    check('screenshot is not blank', stats.ink > 0.05 && stats.colours > 20, JSON.stringify(stats));
    const view = await page.locator('#view').screenshot({ path: path.join(outDir, 'view.png') });
    const vstats = await pixelStats(page, view);
    check('3-D view is drawn (lines of several colours)', vstats.ink > 0.01 && vstats.colours > 10, JSON.stringify(vstats));

    // Exports: CSV of the pose and pressures, SVG and PNG of the view.
    const saved = async (button) => {
      const [download] = await Promise.all([page.waitForEvent('download'), page.click(button)]);
      const file = path.join(outDir, download.suggestedFilename());
      await download.saveAs(file);
      return readFileSync(file);
    };
    const csv = (await saved('#export-csv')).toString().trim().split('\n');
    const header = csv[0].split(',');
    const last = csv[modules].split(',');
    check('CSV export: header and one row per module', csv.length === modules + 1 && header[1] === 'p1_kpa' && header[4] === 'x_mm', csv[0]);
    check('CSV export holds the bounded pressures, targets and misses', Number(last[1]) === inv.pressures_kpa[modules - 1][0] && Number(last[4]) === targets[modules - 1][0] && header[10] === 'residual_mm' && Number(last[10]) === inv.residual_mm[modules - 1], csv[modules]);
    const svg = (await saved('#export-svg')).toString();
    check('SVG export is an SVG document of the view', svg.startsWith('<?xml') && svg.includes('<svg') && (svg.match(/<line /g) || []).length > 100, svg.slice(0, 80));
    const png = await saved('#export-png');
    check('PNG export is a PNG image', png.subarray(1, 4).toString() === 'PNG' && png.length > 10000, `${png.length} bytes`);

    // 4. Section view: Rivlin's map of the chosen module at the current pose, as the API draws it.
    const n2 = await page.evaluate(() => window.viewer.sectioner.answered);
    await page.click('#mode-section');
    await page.selectOption('#section-module', { value: String(modules - 1) });
    await page.waitForFunction((n) => window.viewer.idle() && window.viewer.sectioner.answered > n && window.viewer.state.section, n2, { timeout: 20000 });
    await settle(page, 0);
    const sec = await page.evaluate(() => ({ module: window.viewer.state.section.module, lambda1: window.viewer.state.section.lambda1, pose: window.viewer.state.shown.modules }));
    const mSec = sec.pose[modules - 1];
    const [sstatus, secApi] = await api(base, '/api/section', { robot: await page.evaluate(() => window.viewer.state.robot), module: modules, kappa_per_m: mSec.kappa_per_m, phi_deg: mSec.phi_deg, length_mm: mSec.length_mm, grid: 64 });
    check('section view shows the chosen module', sec.module === modules && sstatus === 200 && secApi.lambda1 === sec.lambda1, JSON.stringify([sec.module, sec.lambda1, secApi.lambda1]));
    const cells = await page.locator('#section-view polygon').count();
    check('section view draws the energy-density cells', cells > 500, `${cells} polygons`);
    const sshot = await page.locator('#section-view').screenshot({ path: path.join(outDir, 'section.png') });
    const sstats = await pixelStats(page, sshot);
    check('section screenshot is not blank', sstats.ink > 0.1 && sstats.colours > 20, JSON.stringify(sstats));

    // 5. A bad pasted robot shows its error in the dialog.
    await page.click('#toml-open');
    await page.fill('#toml-text', 'name = "broken"\n[[module]]\nlength_mm = -3\n');
    await page.click('#toml-use');
    await page.waitForFunction(() => document.getElementById('toml-error').textContent.length > 0, null, { timeout: 10000 });
    const tomlError = await page.textContent('#toml-error');
    check('a bad robot TOML shows an error', tomlError.length > 10, tomlError);
    // A good pasted robot (the one-module built-in, as `softarm robot show` prints it) replaces
    // the arm: one pose row, one slider block, and the robot picker names it.
    const toml = execFileSync(binary, ['robot', 'show', 'stiff-flop-module']).toString();
    await page.fill('#toml-text', toml);
    await page.click('#toml-use');
    await page.waitForFunction(() => document.querySelectorAll('#pose tbody tr').length === 1 && window.viewer.idle(), null, { timeout: 20000 });
    const picked = await page.$eval('#robot-select', (s) => s.options[s.selectedIndex].text);
    check('a pasted robot TOML is used', (await page.locator('.module-block').count()) === 1 && /pasted/.test(picked), picked);
    const [, oneApi] = await api(base, '/api/forward', { robot: toml, pressures_kpa: [[0, 0, 0]] });
    const oneRow = (await readPose(page))[0];
    check('the pasted robot\'s pose equals the API', oneRow.y.value === oneApi.tips_mm[0][1], `${oneRow.y.value} vs ${oneApi.tips_mm[0][1]}`);

    check('no request outside the page\'s own server', foreign.length === 0, foreign.join(' '));
    check('no script errors in the console', consoleErrors.length === 0, consoleErrors.join(' | '));
  } finally {
    if (context) await context.close();
    server.kill();
    rmSync(profile, { recursive: true, force: true });
  }
}

main()
  .catch((e) => { failed += 1; console.log(`FAIL the test could not run: ${e.stack || e}`); })
  .finally(() => {
    console.log(`${passed} passed, ${failed} failed`);
    writeFileSync(path.join(outDir, 'result.txt'), `${passed} passed, ${failed} failed\n`);
    process.exit(failed === 0 ? 0 : 1);
  });
