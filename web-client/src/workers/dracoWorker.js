// Web Worker of the Draco decode pool. Message protocol:
//   in  {type:'init', wasmModule: WebAssembly.Module}     -> out {type:'ready'} | {type:'failed', message}
//       (compiled once by the pool; here only instantiated)
//   in  {type:'decode', job, buffer, patches:[{offset,size}], attributes, label}
//   out {type:'decoded', job, result} (buffers transferred) | {type:'failed', job, message}
//   in  {type:'headStart', job, modelUrl | null, indexUrl | null, headers}: the first frame's
//       data chain, run here so that no main-thread work (WebGL context, bundle evaluation,
//       shader compile) delays it — model record, index, each root's chunk (ChunkSource: from a
//       patina-model/2 pack with Range, else its node URL), each root decoded as
//       soon as the wasm is warm. Out, in this order, each {type:'headStart', job, part, ...}:
//       part 'model' {model} (when modelUrl), 'index' {json, url}, per root 'chunk' {id, buffer}
//       (a copy, transferred) and 'decoded' {id, result} (transferred); 'failed' {stage, id?,
//       message} ends the chain at that stage.
import DracoDecoderModule from 'draco3d/draco_decoder_nodejs.js';
import { ChunkSource } from '../core/ChunkSource.js';
import { PatchIndex } from '../core/PatchIndex.js';
import { apiErrorText } from '../ui/ApiClient.js';
import { decodeNodePatches, transferListOf } from './DracoPatchDecoder.js';

let draco = null;
let dracoReady = null;
let resolveDraco = null;
dracoReady = new Promise((resolve) => (resolveDraco = resolve));

async function getJson(url, headers) {
  const response = await fetch(url, { headers });
  if (!response.ok) throw new Error(`${new URL(url).pathname}: ${await apiErrorText(response)}`);
  return response.json();
}

// this worker's clock on the page's timeline (performance.now() of a worker counts from its own start)
const pageTime = () => performance.timeOrigin + performance.now();
const bootedAt = pageTime();

async function headStart({ job, modelUrl, indexUrl, headers }) {
  const post = (part, body, transfer = []) => self.postMessage({ type: 'headStart', job, part, at: pageTime(), bootedAt, ...body }, transfer);
  let stage = modelUrl ? 'model' : 'index';
  try {
    let url = indexUrl;
    if (modelUrl) {
      const model = await getJson(modelUrl, headers);
      post('model', { model });
      if (!model.index) return;
      url = new URL(model.index, modelUrl).href;
      stage = 'index';
    }
    const json = await getJson(url, headers);
    post('index', { json, url });
    const index = PatchIndex.parse(json, url, url);
    const source = new ChunkSource(index);
    stage = 'chunk';
    await Promise.all(index.roots.map(async (id) => {
      const node = index.node(id);
      try {
        const buffer = await source.fetch(node, { headers });
        const copy = buffer.slice(0);
        post('chunk', { id, buffer: copy }, [copy]);
        const decoder = await dracoReady;
        const patches = node.patches.map((p) => new Uint8Array(buffer, p.offset, p.size));
        const result = decodeNodePatches(decoder, patches, index.attributes, node.url);
        post('decoded', { id, result }, transferListOf(result));
      } catch (e) {
        post('failed', { stage: 'chunk', id, message: e.message });
      }
    }));
  } catch (e) {
    post('failed', { stage, message: e.message });
  }
}

self.onmessage = async (event) => {
  const message = event.data;
  if (message.type === 'init') {
    try {
      draco = await DracoDecoderModule({
        instantiateWasm: (imports, done) => {
          WebAssembly.instantiate(message.wasmModule, imports).then(done, (e) => self.postMessage({ type: 'failed', message: e.message }));
          return {};
        },
      });
      resolveDraco(draco);
      self.postMessage({ type: 'ready' });
    } catch (e) {
      self.postMessage({ type: 'failed', message: e.message });
    }
    return;
  }
  if (message.type === 'headStart') {
    headStart(message);
    return;
  }
  if (message.type === 'decode') {
    try {
      const patches = message.patches.map((p) => new Uint8Array(message.buffer, p.offset, p.size));
      const result = decodeNodePatches(draco, patches, message.attributes, message.label);
      self.postMessage({ type: 'decoded', job: message.job, result }, transferListOf(result));
    } catch (e) {
      self.postMessage({ type: 'failed', job: message.job, message: e.message });
    }
  }
};
