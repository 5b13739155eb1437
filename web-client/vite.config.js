// Seven pages (DESIGN.md "HTTP API v1": GET /, /view/{id}, /upload, /compare?left=ID[@v]&right=ID[@v];
// /staff.html?model=ID, the staff page of one model: versions, layout, hot spots; /signin.html,
// sign-in with a token for the session cookie; /tokens.html, the admins' token page), one
// bundle each, sharing chunks. Absolute asset URLs (base '/') so /view/{id} resolves them. The Draco worker is an
// ES-module worker; its wasm is emitted as an asset and fetched once by the pool.
import { defineConfig } from 'vite';
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';

// Time to first frame: the pages the server answers /view/{id} and /compare with (index.html,
// view.html, compare.html) name
// the viewer's chunk (three.js) and the Draco wasm as preloads, so both download (and the chunk
// compiles off the main thread) while appMain.js starts the model, index and root requests,
// instead of after appMain.js has run; on a viewer URL an inline script starts the first Draco
// worker at once. The upload page preloads nothing.
function earlyWorkerScript(workerUrl) {
  return `(function () {
  var q = new URLSearchParams(location.search), m = /^\\/view\\/([^/]+)/.exec(location.pathname), index = q.get('index');
  if (!m && !index) return;
  // ?version=V opens that version's index directly (ViewerHeadStart.js versionIndexPath)
  var id = m ? encodeURIComponent(decodeURIComponent(m[1])) : null, version = m && !index ? q.get('version') : null;
  if (version) index = '/api/models/' + id + '/versions/' + encodeURIComponent(version) + '/index.json';
  // No token here: the worker's same-origin fetches carry the sign-in session cookie.
  var worker = new Worker('${workerUrl}', { type: 'module' });
  var early = window.patinaEarly = { worker: worker, messages: [],
    modelUrl: m && !index ? new URL('/api/models/' + id, location.href).href : null,
    indexUrl: index ? new URL(index, location.href).href : null };
  performance.mark('patina:earlyWorker');
  worker.onmessage = function (e) { early.messages.push(e.data); };
  worker.postMessage({ type: 'headStart', job: 0, modelUrl: early.modelUrl, indexUrl: early.indexUrl,
    headers: {} });
})();`;
}

function viewerPreloads() {
  return {
    name: 'patina-viewer-preloads',
    transformIndexHtml: {
      order: 'post',
      handler(html, ctx) {
        if (!ctx.bundle || !/(^|\/)(index|view|compare)\.html$/.test(ctx.filename)) return html;
        const files = Object.values(ctx.bundle);
        const viewer = files.find((f) => f.type === 'chunk' && f.name === 'Viewer');
        const wasm = files.find((f) => f.type === 'asset' && /draco_decoder.*\.wasm$/.test(f.fileName));
        const worker = files.find((f) => /(^|\/)dracoWorker-[^/]*\.js$/.test(f.fileName));
        const tags = [];
        // On a viewer URL the first Draco worker starts here, at parse time, and is sent the first
        // frame's data chain (model, index, roots: dracoWorker.js "headStart", job 0) at once;
        // its replies wait in window.patinaEarly until ViewerHeadStart.js adopts the worker.
        if (worker) {
          tags.push({ tag: 'script', injectTo: 'head-prepend', children: earlyWorkerScript(`/${worker.fileName}`) });
        }
        if (viewer) tags.push({ tag: 'link', attrs: { rel: 'modulepreload', crossorigin: true, href: `/${viewer.fileName}` }, injectTo: 'head' });
        if (wasm) tags.push({ tag: 'link', attrs: { rel: 'preload', as: 'fetch', type: 'application/wasm', crossorigin: true, href: `/${wasm.fileName}` }, injectTo: 'head' });
        return { html, tags };
      },
    },
  };
}

// The pages other than index.html are the same HTML (appMain.js routes by path): one file on disk,
// index.html, and an entry per page name whose source it is, so Vite emits view.html, upload.html,
// staff.html, compare.html, signin.html and tokens.html beside it (each with its own preloads:
// viewerPreloads above).
const kPages = ['view', 'upload', 'staff', 'compare', 'signin', 'tokens'];
function pageEntries() {
  const page = (id) => kPages.find((name) => id === resolve(import.meta.dirname, `${name}.html`));
  return {
    name: 'patina-page-entries',
    enforce: 'pre',
    resolveId(id) {
      return page(id) ? id : null;
    },
    load(id) {
      return page(id) ? readFileSync(resolve(import.meta.dirname, 'index.html'), 'utf8') : null;
    },
  };
}

export default defineConfig({
  base: '/',
  plugins: [pageEntries(), viewerPreloads()],
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    target: 'es2022',
    chunkSizeWarningLimit: 1200,
    rollupOptions: {
      input: {
        index: resolve(import.meta.dirname, 'index.html'),
        ...Object.fromEntries(kPages.map((name) => [name, resolve(import.meta.dirname, `${name}.html`)])),
      },
    },
  },
  worker: { format: 'es' },
  server: { proxy: { '/api': { target: 'http://127.0.0.1:8080', ws: true } } },
});
