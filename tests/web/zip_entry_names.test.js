// The upload page reads a ZIP scan's directory to see whether it holds a texture (issue 16):
// zipEntryNames over a stored (uncompressed) archive built here byte by byte.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { zipEntryNames } from '../../web-client/src/ui/UploadPage.js';

function storedZip(entries, comment = '') {
  const enc = new TextEncoder();
  const locals = [];
  const centrals = [];
  let offset = 0;
  for (const [name, text] of entries) {
    const n = enc.encode(name);
    const data = enc.encode(text);
    const local = new DataView(new ArrayBuffer(30));
    local.setUint32(0, 0x04034b50, true);
    local.setUint32(18, data.length, true);
    local.setUint32(22, data.length, true);
    local.setUint16(26, n.length, true);
    locals.push(new Uint8Array(local.buffer), n, data);
    const central = new DataView(new ArrayBuffer(46));
    central.setUint32(0, 0x02014b50, true);
    central.setUint32(20, data.length, true);
    central.setUint32(24, data.length, true);
    central.setUint16(28, n.length, true);
    central.setUint32(42, offset, true);
    centrals.push(new Uint8Array(central.buffer), n);
    offset += 30 + n.length + data.length;
  }
  const dirSize = centrals.reduce((s, a) => s + a.length, 0);
  const c = enc.encode(comment);
  const eocd = new DataView(new ArrayBuffer(22));
  eocd.setUint32(0, 0x06054b50, true);
  eocd.setUint16(8, entries.length, true);
  eocd.setUint16(10, entries.length, true);
  eocd.setUint32(12, dirSize, true);
  eocd.setUint32(16, offset, true);
  eocd.setUint16(20, c.length, true);
  return new Blob([...locals, ...centrals, new Uint8Array(eocd.buffer), c]);
}

test('zipEntryNamesListsTheArchiveDirectory', async () => {
  const zip = storedZip([['spot/spot.obj', 'v 0 0 0\n'], ['spot/spot_texture.png', 'png'], ['notes.txt', 'hi']], 'a comment');
  assert.deepEqual(await zipEntryNames(zip), ['spot/spot.obj', 'spot/spot_texture.png', 'notes.txt']);
});

test('zipEntryNamesOfSomethingElseIsEmpty', async () => {
  assert.deepEqual(await zipEntryNames(new Blob(['ply\nformat ascii 1.0\n'])), []);
  assert.deepEqual(await zipEntryNames(new Blob([])), []);
});
