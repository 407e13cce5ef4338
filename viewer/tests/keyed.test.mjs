// The viewer on a server that requires API keys: the browser answers the
// server's Basic challenge with the key as the password (a person types it
// into the browser's login prompt; here the browser context holds it), and
// the page, its API calls and its event stream all go through with it.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';
import { startServer, walkFrames } from './server.mjs';

const kKey = 'viewer-test-key-0123456789';
const kWait = { timeout: 20000 };
let server, browser;

before(async () => {
  server = await startServer(['--api-keys', kKey]);
  browser = await chromium.launch({
    executablePath: process.env.MOCAPNET_CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

// A capture machine's request, with the key as Bearer.
async function post(path, body) {
  const reply = await fetch(`${server.url}${path}`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${kKey}` },
    body: JSON.stringify(body),
  });
  return { status: reply.status, body: await reply.json() };
}

test('without the key the page is refused with a Basic challenge', async () => {
  const reply = await fetch(`${server.url}/viewer`);
  assert.equal(reply.status, 401);
  assert.match(reply.headers.get('www-authenticate'), /Basic realm="mocapnet"/);
  // A headless browser has no login prompt to show: it gives up on the
  // challenge it understood (a person's browser asks for the key here).
  const context = await browser.newContext();
  const page = await context.newPage();
  await assert.rejects(page.goto(`${server.url}/viewer`), /ERR_INVALID_AUTH_CREDENTIALS/);
  await context.close();
});

test("with the key as the password the page lists and follows the key's sessions", async () => {
  const context = await browser.newContext({ httpCredentials: { username: 'viewer', password: kKey } });
  const page = await context.newPage();
  const problems = [];
  page.on('console', (m) => m.type() === 'error' && problems.push(`console: ${m.text()}`));
  page.on('response', (r) => r.status() >= 400 && r.status() !== 401 && problems.push(`${r.status()} for ${r.url()}`));
  assert.equal((await page.goto(`${server.url}/viewer`)).status(), 200);
  await page.waitForFunction(() => window.mocapnetViewer !== undefined, null, kWait);

  // Opened elsewhere with the same key: the same owner, so the page lists it.
  const opened = await post('/v1/sessions', { width: 1920, height: 1080, fps: 30 });
  assert.equal(opened.status, 201);
  const id = opened.body.session;
  await page.click('#refresh');
  await page.click(`button[data-session="${id}"]`, kWait);
  await page.waitForFunction(() => window.mocapnetViewer.state().status.includes('frames so far'), null, kWait);
  assert.equal((await post(`/v1/sessions/${id}/frames`, { frames: walkFrames().slice(0, 5) })).status, 200);
  await page.waitForFunction(() => window.mocapnetViewer.state().frame === 4, null, kWait);
  assert.deepEqual(problems, []);
  await context.close();
});
