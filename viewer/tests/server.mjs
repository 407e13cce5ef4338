// A real mocapnet-server for the browser tests: the built binary on a free
// 127.0.0.1 port with the shipped models, stopped with SIGTERM.
import { spawn } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

export const kRoot = join(dirname(fileURLToPath(import.meta.url)), '../..');
export const kBin = process.env.MOCAPNET_BIN ?? join(kRoot, 'build/bin');

// Starts the server; resolves to { url, stop() } once its "listening" log line names the port.
export function startServer(extraArgs = []) {
  const server = spawn(join(kBin, 'mocapnet-server'),
    ['--http', '127.0.0.1:0', '--zmq', 'off', '--models', join(kRoot, 'models'), '--log-json', ...extraArgs],
    { stdio: ['ignore', 'ignore', 'pipe'] });
  return new Promise((resolve, reject) => {
    let log = '';
    const timer = setTimeout(() => fail(new Error(`no "listening" line within 30 s; log:\n${log}`)), 30000);
    const fail = (e) => {
      clearTimeout(timer);
      server.kill('SIGKILL');
      reject(e);
    };
    server.on('exit', (code) => fail(new Error(`mocapnet-server exited (${code}); log:\n${log}`)));
    server.stderr.on('data', (chunk) => {
      log += chunk;
      for (const line of log.split('\n')) {
        const record = line.startsWith('{') ? JSON.parse(line) : null;
        if (record?.event !== 'listening') continue;
        clearTimeout(timer);
        server.removeAllListeners('exit');
        const url = `http://${record.http}`;
        resolve({
          url,
          stop: () => new Promise((done) => {
            server.on('exit', done);
            server.kill('SIGTERM');
          }),
        });
        return;
      }
    });
  });
}

// The bundled walk (proto/examples/walk-request.json): OpenPose documents, one per frame, 1920 x 1080.
export function walkFrames() {
  return JSON.parse(readFileSync(join(kRoot, 'proto/examples/walk-request.json'), 'utf8')).frames;
}

export async function post(url, body) {
  const reply = await fetch(url, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
  return { status: reply.status, body: await reply.json() };
}
