// The viewer in a real browser (Debian's chromium, headless, driven by
// playwright-core) against a real mocapnet-server: what a person sees when
// they open /viewer. Run by ctest (viewer_browser, scripts/viewer-test.sh).
// MOCAPNET_SCREENSHOT=FILE also writes the live view to FILE (the README's picture).
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { kRoot, post, startServer, walkFrames } from './server.mjs';

const kWait = { timeout: 20000 };  // every wait for the page is bounded
let server, browser, page;
const problems = [];  // console errors, page errors and requests to other hosts

before(async () => {
  server = await startServer();
  browser = await chromium.launch({
    executablePath: process.env.MOCAPNET_CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    // Root in CI needs --no-sandbox; WebGL runs on SwiftShader (no GPU).
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  const origin = new URL(server.url).origin;
  page.on('console', (m) => m.type() === 'error' && problems.push(`console: ${m.text()}`));
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('response', (r) => r.status() >= 400 && problems.push(`${r.status()} for ${r.url()}`));
  page.on('request', (r) => {
    const url = new URL(r.url());
    if (!['blob:', 'data:'].includes(url.protocol) && url.origin !== origin) problems.push(`request to ${r.url()}`);
  });
  await page.goto(`${server.url}/viewer`);
  await page.waitForFunction(() => window.mocapnetViewer !== undefined, null, kWait);
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

const state = () => page.evaluate(() => window.mocapnetViewer.state());
const joints = () => page.evaluate(() => window.mocapnetViewer.jointPositions());
// The joints at frame `index`: seeking and reading in one task of the page,
// so that playback (which goes on after a seek) cannot move to another frame
// between the two.
const jointsAt = (index) => page.evaluate((i) => {
  window.mocapnetViewer.seek(i);
  return window.mocapnetViewer.jointPositions();
}, index);

test('the page loads with no console errors and no request to another host', async () => {
  assert.equal(await page.title(), 'mocapnet viewer');
  assert.equal((await state()).mode, 'idle');
  assert.deepEqual(problems, []);
});

test("a session's skeleton moves as frames are appended", async () => {
  const frames = walkFrames();
  const opened = await post(`${server.url}/v1/sessions`, { width: 1920, height: 1080, fps: 30 });
  assert.equal(opened.status, 201);
  const id = opened.body.session;
  // The list shows the session; following it is a click, as for a person.
  await page.click('#refresh');
  await page.click(`button[data-session="${id}"]`, kWait);
  await page.waitForFunction(() => window.mocapnetViewer.state().status.includes('frames so far'), null, kWait);

  const first = await post(`${server.url}/v1/sessions/${id}/frames`, { frames: frames.slice(0, 5) });
  assert.equal(first.status, 200);
  await page.waitForFunction(() => window.mocapnetViewer.state().frame === 4, null, kWait);
  const before = await joints();
  // The root joint stands where the last row puts it (its offset is zero).
  assert.deepEqual(before[0][0].map((v) => Math.round(v * 1e3)), first.body.frames[4].row.slice(0, 3).map((v) => Math.round(v * 1e3)));

  const second = await post(`${server.url}/v1/sessions/${id}/frames`, { frames: frames.slice(40, 50) });
  assert.equal(second.status, 200);
  await page.waitForFunction(() => window.mocapnetViewer.state().frame === 14, null, kWait);
  const later = await joints();
  assert.equal(later[0].length, before[0].length);
  const moved = Math.max(...later[0].map((p, j) => Math.hypot(...p.map((v, k) => v - before[0][j][k]))));
  assert.ok(moved > 50, `the skeleton moved at most ${moved} mm between frames 4 and 14`);
  assert.equal((await state()).events, 15);
  if (process.env.MOCAPNET_SCREENSHOT) await page.screenshot({ path: process.env.MOCAPNET_SCREENSHOT });
  assert.deepEqual(problems, []);
});

test('a dropped folder of OpenPose files converts through /v1/bvh and plays', async () => {
  const frames = walkFrames().slice(0, 30);
  // A drop as the browser delivers it: files in a DataTransfer, named as OpenPose names them.
  await page.evaluate((docs) => {
    const transfer = new DataTransfer();
    docs.forEach((doc, i) => {
      const name = `walk_${String(i).padStart(12, '0')}_keypoints.json`;
      transfer.items.add(new File([JSON.stringify(doc)], name, { type: 'application/json' }));
    });
    document.dispatchEvent(new DragEvent('drop', { dataTransfer: transfer, bubbles: true, cancelable: true }));
  }, frames);
  await page.waitForFunction(() => window.mocapnetViewer.state().mode === 'file', null, kWait);
  // A T-pose, then one frame per keypoint file.
  assert.equal((await state()).frames, frames.length + 1);
  assert.match((await state()).status, /30 files: 31 frames/);
  assert.equal(await page.isVisible('#keypoints'), true);
  assert.match(await page.getAttribute('#download', 'href'), /^blob:/);
  // Playing: the frame shown advances by itself.
  const shown = (await state()).frame;
  await page.waitForFunction((f) => window.mocapnetViewer.state().frame !== f, shown, kWait);
  // Scrubbing to two frames shows two poses.
  const at5 = await jointsAt(5);
  const at25 = await jointsAt(25);
  assert.notDeepEqual(at5, at25);
  assert.deepEqual(problems, []);
});

// Drops one file of `text` named `name` on the page and waits for it to play.
async function dropOne(name, text) {
  await page.evaluate(([n, t]) => {
    const transfer = new DataTransfer();
    transfer.items.add(new File([t], n));
    document.dispatchEvent(new DragEvent('drop', { dataTransfer: transfer, bubbles: true, cancelable: true }));
  }, [name, text]);
  await page.waitForFunction((n) => window.mocapnetViewer.state().status.startsWith(`${n}:`), name, kWait);
  return state();
}

test("a dropped MocapNET CSV converts and plays; a dropped BVH plays as it is", async () => {
  const csv = readFileSync(join(kRoot, 'proto/examples/mocapnet1.csv'), 'utf8');
  const rows = csv.trim().split('\n').length - 1;
  const fromCsv = await dropOne('mocapnet1.csv', csv);
  assert.equal(fromCsv.mode, 'file', fromCsv.status);
  assert.equal(fromCsv.frames, rows + 1);
  // A BVH the server wrote: the page shows its frames as they are.
  const bvh = await (await fetch(`${server.url}/v1/bvh`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ width: 1920, height: 1080, frames: walkFrames().slice(0, 12) }),
  })).text();
  const fromBvh = await dropOne('walk.bvh', bvh);
  assert.equal(fromBvh.mode, 'file', fromBvh.status);
  assert.equal(fromBvh.frames, 13);
  // Frame 1's root stands where the file's first motion line puts it.
  const root = (await jointsAt(1))[0][0];
  const line = bvh.split('\n')[bvh.split('\n').findIndex((l) => l.startsWith('Frame Time')) + 2].trim().split(/\s+/).map(Number);
  assert.deepEqual(root.map((v) => v.toFixed(3)), line.slice(0, 3).map((v) => v.toFixed(3)));
  assert.deepEqual(problems, []);
});

test('the events of a missing session get the JSON error', async () => {
  const reply = await page.evaluate(async () => {
    const r = await fetch('/v1/sessions/0123456789abcdef0123456789abcdef/events');
    return { status: r.status, type: r.headers.get('content-type'), body: await r.json() };
  });
  assert.equal(reply.status, 404);
  assert.match(reply.type, /application\/json/);
  assert.equal(reply.body.error.code, 'unknown_session');
  // Followed by its id from the page, it says so (EventSource does not retry a 404).
  await page.fill('#follow-id', '0123456789abcdef0123456789abcdef');
  await page.click('#follow-form button');
  await page.waitForFunction(() => window.mocapnetViewer.state().status === 'the session is gone', null, kWait);
});
