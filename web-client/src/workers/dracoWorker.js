// Web Worker of the Draco decode pool. Message protocol:
//   in  {type:'init', wasmBinary: ArrayBuffer}            -> out {type:'ready'}
//   in  {type:'decode', job, buffer, patches:[{offset,size}], attributes, label}
//   out {type:'decoded', job, result} (buffers transferred) | {type:'failed', job, message}
import DracoDecoderModule from 'draco3d/draco_decoder_nodejs.js';
import { decodeNodePatches, transferListOf } from './DracoPatchDecoder.js';

let draco = null;

self.onmessage = async (event) => {
  const message = event.data;
  if (message.type === 'init') {
    draco = await DracoDecoderModule({ wasmBinary: message.wasmBinary });
    self.postMessage({ type: 'ready' });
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
