// The viewer's head start: the page entry (appMain.js) begins everything the first frame needs
// before the viewer's own bundle (three.js, ~570 kB) has downloaded and parsed. The data chain —
// the model record, then the index, then the roots' chunks over HTTP (immutable URLs, so the
// browser cache serves them next time), each root decoded as soon as the wasm is warm — runs in
// the first Draco worker (dracoWorker.js "headStart"), so no main-thread work (creating the
// WebGL context, evaluating three.js, compiling the shader) holds it up. The Viewer takes the
// promises over. No three.js here.
//
// Time to first frame, marks on the performance timeline (`patina:` + name, milliseconds from
// navigation start, at the main thread's receipt; docs/benchmarks.md "Web client"): headStart,
// context, model, index, rootChunk, workerReady, rootDecoded; the Viewer adds viewerLoaded,
// renderer, shaderCompiled, firstFrame.
import { PatchIndex } from '../core/PatchIndex.js';
import { DracoDecoderPool } from '../render/DracoDecoderPool.js';
import { ApiClient } from './ApiClient.js';

/** Marks `patina:<name>` on the performance timeline; returns the time. */
export function markTime(name) {
  return performance.mark(`patina:${name}`).startTime;
}

/** The index path of version `version` of model `modelId` (what /view/{id}?version=V opens). */
export function versionIndexPath(modelId, version) {
  return `/api/models/${encodeURIComponent(modelId)}/versions/${encodeURIComponent(version)}/index.json`;
}

// a rejected promise that nobody awaited yet must not count as an unhandled rejection
function quiet(promise) {
  promise.catch(() => {});
  return promise;
}

function deferred() {
  const d = { settled: false };
  d.promise = quiet(new Promise((resolve, reject) => {
    d.resolve = (v) => {
      d.settled = true;
      resolve(v);
    };
    d.reject = (e) => {
      d.settled = true;
      reject(e);
    };
  }));
  return d;
}

export class ViewerHeadStart {
  /**
   * Starts loading for the page at `url` (a URL; /view/{id} or ?index=URL). `pool`: a
   * DracoDecoderPool to share (the compare page's two viewers); by default one of its own, which
   * adopts the worker the page's inline script started.
   */
  constructor(url = new URL(location.href), api = new ApiClient(), { pool = null } = {}) {
    markTime('headStart');
    this.api = api;
    this.params = url.searchParams;
    const path = url.pathname.match(/\/view\/([^/]+)/);
    this.modelId = path ? decodeURIComponent(path[1]) : this.params.get('model');
    // the page's inline script may have started the worker and this very chain (vite.config.js)
    const early = pool ? null : globalThis.patinaEarly ?? null;
    this.pool = pool ?? new DracoDecoderPool(undefined, { adopt: early });
    quiet(this.pool.firstReady.then(() => markTime('workerReady')));
    const model = deferred();
    const index = deferred();
    this.model = model.promise;
    this.index = index.promise;
    /** node id -> {chunk, decoded} (deferreds, each handed over once) for the roots */
    this.roots = new Map();
    const root = (id) => {
      if (!this.roots.has(id)) this.roots.set(id, { chunk: deferred(), decoded: deferred(), chunkTaken: false, decodedTaken: false });
      return this.roots.get(id);
    };
    const once = new Set();
    const markOnce = (name) => {
      if (once.has(name)) return;
      once.add(name);
      markTime(name);
    };
    let modelUrl = null;
    let indexUrl = null;
    if (this.params.get('index')) {
      indexUrl = new URL(this.params.get('index'), url.href).href;
      model.resolve(null);
    } else if (this.modelId && this.params.get('version')) {
      // /view/{id}?version=V: that published version (its immutable index), whichever the model
      // serves now; the record (name) comes alongside
      this.version = this.params.get('version');
      indexUrl = new URL(versionIndexPath(this.modelId, this.version), url.href).href;
      api.json(`/api/models/${encodeURIComponent(this.modelId)}`).then((record) => model.resolve(record), (e) => {
        model.reject(e);
        index.reject(e);
      });
    } else if (this.modelId) {
      modelUrl = new URL(`/api/models/${encodeURIComponent(this.modelId)}`, url.href).href;
    } else {
      const e = new Error('no model: open /view/{id}');
      model.reject(e);
      index.reject(e);
      return;
    }
    const adopted = Boolean(early && early.modelUrl === modelUrl && early.indexUrl === indexUrl);
    this.pool.headStart({ modelUrl, indexUrl, headers: api.headers() }, {
      model: (record) => {
        markTime('model');
        if (record.index) {
          model.resolve(record);
          return;
        }
        const e = new Error(`model ${this.modelId} has no published version yet (state: ${record.state})`);
        model.reject(e);
        index.reject(e);
      },
      index: (json, where) => {
        this.indexUrl = where;
        try {
          const parsed = PatchIndex.parse(json, where, where);
          for (const id of parsed.roots) root(id);
          markTime('index');
          index.resolve(parsed);
        } catch (e) {
          index.reject(e);
        }
      },
      chunk: (id, buffer) => {
        markOnce('rootChunk');
        root(id).chunk.resolve(buffer);
      },
      decoded: (id, result) => {
        markOnce('rootDecoded');
        root(id).decoded.resolve(result);
      },
      failed: (stage, id, message) => {
        const e = new Error(message);
        if (stage === 'model') {
          model.reject(e);
          index.reject(e);
        } else if (stage === 'index') {
          index.reject(e);
        } else if (id !== undefined) {
          const r = root(id);
          if (!r.chunk.settled) {
            // the fetch failed: the viewer's own request retries it, and decodes what it gets
            r.chunk.reject(e);
            r.decodedTaken = true;
          }
          r.decoded.reject(e);
        }
      },
    }, { adopted });
  }

  /** The root's chunk promise, handed over once (later requests for it go the normal way). */
  takeChunk(id) {
    const root = this.roots.get(id);
    if (!root || root.chunkTaken) return null;
    root.chunkTaken = true;
    return root.chunk.promise;
  }

  /** The root's decoded result promise, handed over once. */
  takeDecoded(id) {
    const root = this.roots.get(id);
    if (!root || root.decodedTaken) return null;
    root.decodedTaken = true;
    return root.decoded.promise;
  }

  /**
   * Creates the main canvas's WebGL2 context now, with the attributes three.js would ask for
   * (WebGLRenderer's defaults, antialias off, preserveDrawingBuffer on): context creation is
   * synchronous and slow on a CPU renderer, and the main thread is otherwise idle while the
   * viewer's chunk downloads and compiles. The Viewer hands `gl` to THREE.WebGLRenderer.
   */
  createContext(canvas) {
    this.gl = canvas.getContext('webgl2', {
      alpha: true, depth: true, stencil: false, antialias: false, premultipliedAlpha: true,
      preserveDrawingBuffer: true, powerPreference: 'default', failIfMajorPerformanceCaveat: false,
    });
    markTime('context');
    return this.gl;
  }
}
