// Issue 13 item 4: the viewer renders a model served through nginx (deploy/nginx/patina.conf in
// front of a real patina-server and its worker), in Debian Chromium (headless, SwiftShader):
// once over the WebSocket (upgraded through nginx) and once over plain HTTP, where every
// request of the viewer goes through nginx. Uses the e2e harness (tests/e2e/PatinaStack.js).
import { spawn } from 'node:child_process';
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { PatinaServer, artifact, canvasStatistics, launchChromium, openPage, paths, requireFiles, waitIdle } from '../e2e/PatinaStack.js';

let server;
let nginx;
let browser;
let igea;

function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

/** deploy/nginx/patina.conf filled (comments kept as they are), started as a plain process. */
class Nginx {
  constructor(upstreamPort, blobRoot) {
    this.upstreamPort = upstreamPort;
    this.blobRoot = blobRoot;
    this.prefix = fs.mkdtempSync(path.join(os.tmpdir(), 'patina-nginx-'));
  }

  async start() {
    this.port = await freePort();
    fs.mkdirSync(path.join(this.prefix, 'tmp'));
    const values = {
      PATINA_NGINX_PREFIX: this.prefix,
      PATINA_NGINX_USER: process.getuid() === 0 ? 'root' : os.userInfo().username,
      PATINA_LISTEN: `127.0.0.1:${this.port}`,
      PATINA_UPSTREAMS: `server 127.0.0.1:${this.upstreamPort} max_fails=1 fail_timeout=10s;`,
      PATINA_BLOB_ROOT: this.blobRoot,
      PATINA_MAX_UPLOAD: '1g',
    };
    const template = fs.readFileSync(path.join(paths.root, 'deploy/nginx/patina.conf'), 'utf8');
    const conf = template.split('\n').map((line) => (line.trimStart().startsWith('#') ? line
      : line.replace(/\$\{([A-Z0-9_]+)\}/g, (_, name) => {
        if (!(name in values)) throw new Error(`deploy/nginx/patina.conf: unknown placeholder ${name}`);
        return values[name];
      }))).join('\n');
    fs.writeFileSync(path.join(this.prefix, 'nginx.conf'), conf);
    this.process = spawn('/usr/sbin/nginx', ['-p', this.prefix, '-c', path.join(this.prefix, 'nginx.conf'), '-g', 'daemon off; master_process off;'],
      { stdio: ['ignore', 'inherit', 'inherit'] });
    for (let i = 0; i < 100; ++i) {
      try {
        if ((await fetch(`${this.url}/nginx-health`)).ok) return this;
      } catch {
        // not listening yet
      }
      await new Promise((r) => setTimeout(r, 50));
    }
    throw new Error(`nginx did not start: ${fs.readFileSync(path.join(this.prefix, 'error.log'), 'utf8')}`);
  }

  get url() {
    return `http://127.0.0.1:${this.port}`;
  }

  async stop() {
    if (this.process && this.process.exitCode === null) {
      const exited = new Promise((r) => this.process.once('exit', r));
      this.process.kill('SIGTERM');
      await exited;
    }
    fs.rmSync(this.prefix, { recursive: true, force: true });
  }
}

before(async () => {
  requireFiles();
  if (!fs.existsSync('/usr/sbin/nginx')) throw new Error('missing /usr/sbin/nginx: Debian nginx (deploy/install-deps.sh)');
  server = await new PatinaServer({ workers: 1 }).start();
  nginx = await new Nginx(server.port, server.dataDir).start();
  browser = await launchChromium();
  igea = await server.bake('igea', path.join(paths.shared, 'igea.ply'), { version: 1, kind: 'object', effects: {} });
});

after(async () => {
  await browser?.close();
  await nginx?.stop();
  await server?.stop();
});

for (const transport of ['websocket', 'http']) {
  test(`viewerRendersIgeaThroughNginxOver${transport === 'http' ? 'Http' : 'TheWebSocket'}`, async () => {
    const page = await openPage(browser);
    const responses = [];
    page.on('response', (r) => responses.push(new URL(r.url())));
    await page.goto(`${nginx.url}/view/${igea.model.id}${transport === 'http' ? '?transport=http' : ''}`);
    await page.waitForFunction(() => window.patinaStats?.firstFrameMs, null, { timeout: 60000 });
    const stats = await waitIdle(page, 60000);
    await page.screenshot({ path: artifact(`multinode-viewer-${transport}.png`) });
    const pixels = await canvasStatistics(page);
    assert.equal(stats.transport, transport);
    assert.ok(pixels.coverage > 0.08 && pixels.coverage < 0.95, `object covers ${(pixels.coverage * 100).toFixed(1)}% of the frame`);
    // (the default look of docs/look.md, ACES with a weak head-light, gives ~7 on this bake; paper is 0)
    assert.ok(pixels.luminanceStd > 4, `image is flat: luminance std ${pixels.luminanceStd.toFixed(2)}`);
    assert.ok(stats.errorReached <= stats.errorTarget, `reached ${stats.errorReached} px > target ${stats.errorTarget}`);
    assert.ok(responses.length > 0 && responses.every((u) => u.port === String(nginx.port)),
      `every request went to nginx: ${responses.filter((u) => u.port !== String(nginx.port)).map(String).join(', ')}`);
    if (transport === 'http') {
      assert.ok(responses.some((u) => u.pathname.startsWith(`/api/models/${igea.model.id}/versions/`) && !u.pathname.endsWith('index.json')),
        'the chunks came over HTTP');
    }
    assert.deepEqual(page.errors, []);
    await page.context().close();
  });
}
