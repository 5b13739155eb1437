// A node chunk is the concatenation of standalone Draco bitstreams, one per patch, at the
// offset/size the index records (DESIGN.md "Chunks"). Safe for untrusted input.
import { IndexError } from './PatchIndex.js';

const kDracoMagic = [0x44, 0x52, 0x41, 0x43, 0x4f]; // "DRACO"

/**
 * Splits `buffer` (ArrayBuffer) of `node` into per-patch Uint8Array views (no copy).
 * Throws IndexError `<url>: patch <k>: <reason>` or `<url>: chunk 0: <reason>`.
 */
export function splitChunk(node, buffer) {
  if (buffer.byteLength !== node.bytes) {
    throw new IndexError(`${node.url}: chunk 0: ${buffer.byteLength} bytes, the index says ${node.bytes}`);
  }
  return node.patches.map((patch, k) => {
    const view = new Uint8Array(buffer, patch.offset, patch.size);
    if (view.length < kDracoMagic.length || !kDracoMagic.every((b, i) => view[i] === b)) {
      throw new IndexError(`${node.url}: patch ${k}: not a Draco bitstream`);
    }
    return view;
  });
}
