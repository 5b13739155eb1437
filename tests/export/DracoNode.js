// three.js's DRACOLoader decodes in Web Workers it builds from a Blob URL of its own worker code
// and the Draco decoder it fetches. Node has Blob URLs but no Web Worker and no fetch of local
// files, so this runs that same worker code in a vm context on the main thread (installWorker)
// and answers the loader's fetches of the decoder from three's own copy (installDecoderFetch).
// Nothing of the decoding is replaced: it is DRACOLoader's DRACOWorker and Google's decoder.
import fs from 'node:fs';
import path from 'node:path';
import vm from 'node:vm';
import { resolveObjectURL } from 'node:buffer';
import { fileURLToPath } from 'node:url';

export const decoderDir = path.join(path.dirname(fileURLToPath(import.meta.url)), 'node_modules/three/examples/jsm/libs/draco/');
const decoderUrl = 'http://draco.local/';

export function installDecoderFetch() {
  // three's FileLoader reports progress with the DOM's ProgressEvent.
  globalThis.ProgressEvent ??= class ProgressEvent extends Event {
    constructor(type, init = {}) {
      super(type);
      Object.assign(this, { lengthComputable: false, loaded: 0, total: 0, ...init });
    }
  };
  const original = globalThis.fetch;
  globalThis.fetch = async (input, init) => {
    const url = typeof input === 'string' ? input : input.url;
    if (url.startsWith(decoderUrl)) {
      const file = path.join(decoderDir, path.basename(new URL(url).pathname));
      return new Response(fs.readFileSync(file));
    }
    return original(input, init);
  };
  return decoderUrl;
}

class VmWorker {
  constructor(url) {
    this.onmessage = null;
    this.context = null;
    this.ready = resolveObjectURL(String(url)).text().then((source) => {
      const sandbox = {
        console, WebAssembly, Promise, Error, TextDecoder, setTimeout,
        Int8Array, Uint8Array, Int16Array, Uint16Array, Int32Array, Uint32Array, Float32Array, Float64Array,
      };
      sandbox.self = sandbox;
      sandbox.postMessage = (data) => setImmediate(() => this.onmessage?.({ data }));
      this.context = vm.createContext(sandbox);
      vm.runInContext(source, this.context);
    });
  }

  postMessage(data) {
    this.ready.then(() => this.context.onmessage({ data }));
  }

  terminate() {}
}

export function installWorker() {
  globalThis.Worker = VmWorker;
}
