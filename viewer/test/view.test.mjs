// The 3-D replay page in a real browser: headless Chromium (Debian's
// `chromium`, /usr/bin/chromium or $CHROMIUM) driven by playwright-core opens
// the page of paper-fig3 and checks what it draws against the CSV.
//
//   spherebot simulate --scenario paper-fig3 --out f.csv
//   spherebot view f.csv --out f.html
//
// Run: `node --test viewer/test/` (scripts/test.sh does, after
// scripts/build-viewer.sh and the release build). $SPHEREBOT_BIN names the
// binary (default target/release/spherebot).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, statSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';
import { decodePng } from '../lib/png.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const repo = resolve(here, '../..');
const bin = process.env.SPHEREBOT_BIN || join(repo, 'target/release/spherebot');
const W = 1280;
const H = 720;

let dir;
let csv; // { names, col(name) -> Float64Array }
let pageBytes;
let browser;
let page;
const consoleErrors = [];
const requests = [];

function readCsv(path) {
  const lines = readFileSync(path, 'utf8').split('\n').filter((s) => s && !s.startsWith('#'));
  const names = lines[0].split(',');
  const rows = lines.slice(1).map((s) => s.split(',').map(Number));
  return {
    names,
    rows,
    col(name) {
      const k = names.indexOf(name);
      assert.ok(k >= 0, `CSV has no column ${name}`);
      return Float64Array.from(rows, (r) => r[k]);
    },
  };
}

// The world point p projected with the page's camera to CSS pixels (origin top left).
function project(cam, p) {
  const v = [p[0], p[1], p[2], 1];
  const mul = (m, a) => [0, 1, 2, 3].map((r) => m[r] * a[0] + m[4 + r] * a[1] + m[8 + r] * a[2] + m[12 + r] * a[3]);
  const clip = mul(cam.projection, mul(cam.view, v));
  assert.ok(clip[3] > 0, 'point behind the camera');
  return [((clip[0] / clip[3] + 1) / 2) * cam.width, ((1 - clip[1] / clip[3]) / 2) * cam.height];
}

async function cameraNow() {
  return page.evaluate(() => {
    const c = window.spherebotView.camera;
    c.updateMatrixWorld();
    return {
      projection: Array.from(c.projectionMatrix.elements),
      view: Array.from(c.matrixWorldInverse.elements),
      width: window.innerWidth,
      height: window.innerHeight,
    };
  });
}

async function shot() {
  // Two animation frames so the compositor shows the frame just rendered.
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  return decodePng(await page.screenshot({ type: 'png' }));
}

function changed(a, b, x, y, thr = 24) {
  const i = (y * a.width + x) * 4;
  const d = Math.abs(a.rgba[i] - b.rgba[i]) + Math.abs(a.rgba[i + 1] - b.rgba[i + 1]) + Math.abs(a.rgba[i + 2] - b.rgba[i + 2]);
  return d > thr;
}

// Bounding box centre of the pixels that differ between two screenshots.
function diffCentre(a, b, thr) {
  let [x0, x1, y0, y1, count] = [Infinity, -Infinity, Infinity, -Infinity, 0];
  for (let y = 0; y < a.height; y++) {
    for (let x = 0; x < a.width; x++) {
      if (changed(a, b, x, y, thr)) {
        x0 = Math.min(x0, x);
        x1 = Math.max(x1, x);
        y0 = Math.min(y0, y);
        y1 = Math.max(y1, y);
        count++;
      }
    }
  }
  return { centre: [(x0 + x1 + 1) / 2, (y0 + y1 + 1) / 2], count, size: [x1 - x0 + 1, y1 - y0 + 1] };
}

// Fraction of pixels within radius r of centre c that differ.
function changedFraction(a, b, c, r) {
  let [n, k] = [0, 0];
  for (let y = Math.max(0, Math.floor(c[1] - r)); y <= Math.min(a.height - 1, Math.ceil(c[1] + r)); y++) {
    for (let x = Math.max(0, Math.floor(c[0] - r)); x <= Math.min(a.width - 1, Math.ceil(c[0] + r)); x++) {
      if ((x - c[0]) ** 2 + (y - c[1]) ** 2 <= r * r) {
        n++;
        if (changed(a, b, x, y)) k++;
      }
    }
  }
  return k / n;
}

function rowAt(t) {
  const T = csv.col('t');
  let best = 0;
  for (let i = 0; i < T.length; i++) if (Math.abs(T[i] - t) < Math.abs(T[best] - t)) best = i;
  return best;
}

before(async () => {
  dir = mkdtempSync(join(tmpdir(), 'spherebot-view-'));
  const f = join(dir, 'f.csv');
  const html = join(dir, 'f.html');
  execFileSync(bin, ['simulate', '--scenario', 'paper-fig3', '--out', f, '--quiet'], { stdio: 'inherit', timeout: 120000 });
  execFileSync(bin, ['view', f, '--out', html], { stdio: 'inherit', timeout: 60000 });
  csv = readCsv(f);
  pageBytes = statSync(html).size;
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    timeout: 60000,
    // playwright-core starts it with a fresh temporary profile (user-data-dir).
    args: [
      '--no-sandbox',
      '--headless',
      '--disable-gpu',
      '--enable-unsafe-swiftshader',
      '--use-angle=swiftshader',
      '--disable-quic',
      '--no-first-run',
      '--disable-background-networking',
      '--disable-component-update',
      '--disable-sync',
    ],
  });
  page = await browser.newPage({ viewport: { width: W, height: H }, deviceScaleFactor: 1 });
  page.on('console', (m) => {
    if (m.type() === 'error') consoleErrors.push(m.text());
  });
  page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
  page.on('request', (r) => requests.push(r.url()));
  await page.goto(pathToFileURL(html).href, { waitUntil: 'load', timeout: 60000 });
  await page.waitForFunction(() => window.spherebotView && window.spherebotView.ready, null, { timeout: 60000 });
  await page.evaluate(() => window.spherebotView.pause());
});

after(async () => {
  if (browser) await browser.close();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test('the page is one file under 1 MB that loads nothing else and draws with WebGL', async () => {
  assert.ok(pageBytes < 1_000_000, `page is ${pageBytes} bytes`);
  const others = requests.filter((u) => !u.startsWith('file:') && !u.startsWith('data:') && !u.startsWith('blob:'));
  assert.deepEqual(others, [], 'network requests');
  assert.equal(requests.filter((u) => u.startsWith('file:')).length, 1, `requests: ${requests.join(' ')}`);
  const info = await page.evaluate(() => {
    const v = window.spherebotView;
    const gl = document.querySelector('canvas').getContext('webgl2');
    return { duration: v.duration, rows: v.rows, radius: v.radius, length: v.length, gl: !!gl };
  });
  assert.ok(info.gl, 'no WebGL 2 context');
  const T = csv.col('t');
  assert.equal(info.rows, T.length);
  assert.ok(Math.abs(info.duration - T[T.length - 1]) < 1e-5);
  // R and l fitted from the pendulum columns: docs/model.md's defaults for paper-fig3.
  assert.ok(Math.abs(info.radius - 0.3) < 1e-6, `R = ${info.radius}`);
  assert.ok(Math.abs(info.length - 0.15) < 1e-6, `l = ${info.length}`);
});

test('the readouts show the CSV row at the time sought', async () => {
  for (const t of [0, 3.7, 10]) {
    const i = rowAt(t);
    const T = csv.col('t')[i];
    await page.evaluate((tt) => window.spherebotView.seek(tt), T);
    const text = await page.evaluate(() =>
      ['t', 'x', 'y', 'lean', 'tau_drive', 'fz'].map((k) => document.getElementById(`sb-${k}`).textContent),
    );
    const [x, y, lean, td, fz] = ['x', 'y', 'lean', 'tau_drive', 'contact_fz'].map((n) => csv.col(n)[i]);
    assert.deepEqual(text, [T.toFixed(2), x.toFixed(3), y.toFixed(3), lean.toFixed(3), td.toFixed(3), fz.toFixed(1)]);
  }
});

test('screenshots at t = 0 and t = 10 s differ where the robot moved, and not far from it', async (tc) => {
  await page.evaluate(() => window.spherebotView.overview());
  const R = 0.3;
  const x = csv.col('x');
  const y = csv.col('y');
  const n = x.length;
  await page.evaluate(() => window.spherebotView.seek(0));
  const a = await shot();
  await page.evaluate(() => window.spherebotView.seek(10));
  const b = await shot();
  const cam = await cameraNow();
  const c0 = project(cam, [x[0], y[0], R]);
  const c1 = project(cam, [x[n - 1], y[n - 1], R]);
  const rpx = Math.hypot(...[0, 1].map((k) => project(cam, [x[0], y[0], 2 * R])[k] - c0[k]));
  assert.ok(rpx > 10, `the shell is only ${rpx} px on screen`);
  assert.ok(Math.hypot(c1[0] - c0[0], c1[1] - c0[1]) > 4 * rpx, 'the robot hardly moved on screen');
  const f0 = changedFraction(a, b, c0, 0.7 * rpx);
  const f1 = changedFraction(a, b, c1, 0.7 * rpx);
  assert.ok(f0 > 0.3, `only ${f0} of the pixels changed where the robot was at t = 0`);
  assert.ok(f1 > 0.3, `only ${f1} of the pixels changed where the robot is at t = 10`);
  // A patch of ground far from the whole path (and clear of the panels) is unchanged.
  const path = [];
  for (let i = 0; i < n; i += 10) path.push(project(cam, [x[i], y[i], 0]));
  let far = null;
  let farDist = 0;
  for (let sy = 260; sy <= H - 120; sy += 20) {
    for (let sx = 120; sx <= W - 120; sx += 20) {
      const d = Math.min(...path.map((p) => Math.hypot(p[0] - sx, p[1] - sy)));
      if (d > farDist) [far, farDist] = [[sx, sy], d];
    }
  }
  assert.ok(farDist > 3 * rpx, `no ground far from the path on screen (${farDist} px)`);
  const ff = changedFraction(a, b, far, 20);
  tc.diagnostic(`changed near the robot: ${f0.toFixed(2)} at t = 0, ${f1.toFixed(2)} at t = 10; far from the path ${ff}`);
  assert.ok(ff < 0.01, `${ff} of the pixels changed at ${far}, ${farDist} px from the path`);
});

test("the sphere's on-screen centre is within 10 px of the CSV's (x, y, R) at three times", async (tc) => {
  await page.evaluate(() => window.spherebotView.overview());
  const R = 0.3;
  for (const t of [0, 5, 10]) {
    const i = rowAt(t);
    await page.evaluate((tt) => window.spherebotView.seek(tt), csv.col('t')[i]);
    await page.evaluate(() => window.spherebotView.setVisible('shell', true));
    const on = await shot();
    await page.evaluate(() => window.spherebotView.setVisible('shell', false));
    const off = await shot();
    await page.evaluate(() => window.spherebotView.setVisible('shell', true));
    const cam = await cameraNow();
    const want = project(cam, [csv.col('x')[i], csv.col('y')[i], R]);
    const got = diffCentre(on, off, 12);
    assert.ok(got.count > 200, `the shell covers only ${got.count} pixels at t = ${t}`);
    const err = Math.hypot(got.centre[0] - want[0], got.centre[1] - want[1]);
    tc.diagnostic(`t = ${t}: shell centre ${err.toFixed(2)} px from the CSV's`);
    assert.ok(err <= 10, `t = ${t}: shell drawn at ${got.centre}, CSV projects to ${want} (${err.toFixed(1)} px)`);
  }
});

test("the pendulum bob is drawn where the CSV's pendulum_x/y/z is (pose from q, drive_angle, tilt)", async (tc) => {
  // Close up, so that a wrong pose (l = 0.15 m off) would be far off on screen.
  for (const t of [1.3, 4.2, 8.8]) {
    const i = rowAt(t);
    const [x, y] = [csv.col('x')[i], csv.col('y')[i]];
    await page.evaluate(
      ([tt, cx, cy]) => {
        const v = window.spherebotView;
        v.seek(tt);
        v.setCamera([cx - 0.5, cy - 1.2, 0.9], [cx, cy, 0.3]);
        v.setVisible('shell', false);
        v.setVisible('gimbal', false);
        v.setVisible('bob', true);
      },
      [csv.col('t')[i], x, y],
    );
    const on = await shot();
    await page.evaluate(() => window.spherebotView.setVisible('bob', false));
    const off = await shot();
    await page.evaluate(() => {
      const v = window.spherebotView;
      ['shell', 'gimbal', 'bob'].forEach((p) => v.setVisible(p, true));
    });
    const cam = await cameraNow();
    const p = ['pendulum_x', 'pendulum_y', 'pendulum_z'].map((n) => csv.col(n)[i]);
    const want = project(cam, p);
    const lpx = Math.hypot(...[0, 1].map((k) => project(cam, [x, y, 0.3])[k] - want[k]));
    const got = diffCentre(on, off, 12);
    assert.ok(got.count > 50, `the bob covers only ${got.count} pixels at t = ${t}`);
    const err = Math.hypot(got.centre[0] - want[0], got.centre[1] - want[1]);
    tc.diagnostic(`t = ${t}: bob centre ${err.toFixed(2)} px from the CSV's pendulum (l = ${lpx.toFixed(0)} px)`);
    assert.ok(err <= 5, `t = ${t}: bob drawn at ${got.centre}, CSV's pendulum at ${want} (${err.toFixed(1)} px; l is ${lpx.toFixed(0)} px)`);
  }
  await page.evaluate(() => window.spherebotView.overview());
});

test('play advances time, and the console shows no errors', async () => {
  await page.evaluate(() => {
    const v = window.spherebotView;
    v.seek(0);
    v.setSpeed(4);
    v.play();
  });
  await page.waitForFunction(() => window.spherebotView.time() > 0.5, null, { timeout: 30000 });
  await page.evaluate(() => window.spherebotView.pause());
  assert.deepEqual(consoleErrors, []);
});
