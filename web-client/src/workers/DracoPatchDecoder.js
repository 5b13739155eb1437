// Decodes one node chunk (its per-patch standalone Draco bitstreams) into flat typed arrays
// ready for the GPU: the patches' vertices concatenated, their triangles re-indexed into one
// index buffer, and each patch's index range. Shared by the Web Worker and the Node tests, so
// the tests exercise the same code the browser runs. Safe for untrusted input: a bad bitstream
// throws an Error naming the node and patch.
//
// `draco` is an instantiated draco3d decoder module. `attributes` is the index's attribute list;
// position and normal are read as float32 (Draco dequantizes its grid / octahedral encodings),
// every other attribute losslessly in its declared type.

const kTypedArrays = {
  int8: Int8Array, uint8: Uint8Array, int16: Int16Array, uint16: Uint16Array,
  int32: Int32Array, uint32: Uint32Array, float32: Float32Array,
};

function dracoDataType(draco, type) {
  return {
    int8: draco.DT_INT8, uint8: draco.DT_UINT8, int16: draco.DT_INT16, uint16: draco.DT_UINT16,
    int32: draco.DT_INT32, uint32: draco.DT_UINT32, float32: draco.DT_FLOAT32,
  }[type];
}

/** The typed array class of an index attribute type name ("uint8", ...). */
export function typedArrayFor(type) {
  return kTypedArrays[type];
}

/**
 * patches: array of Uint8Array (one Draco bitstream each). label: for error messages
 * (`<label>: patch <k>: <reason>`). Returns
 * { vertexCount, indices: Uint16Array|Uint32Array, patchRanges: [{start, count}],
 *   arrays: { position: Float32Array, normal?: Float32Array, <name>: TypedArray } }.
 */
export function decodeNodePatches(draco, patches, attributes, label = 'chunk') {
  const decoder = new draco.Decoder();
  const decoded = [];
  let vertexCount = 0;
  let indexCount = 0;
  try {
    patches.forEach((bytes, k) => {
      const mesh = new draco.Mesh();
      try {
        const status = decoder.DecodeArrayToMesh(bytes, bytes.byteLength, mesh);
        if (!status.ok() || mesh.ptr === 0) throw new Error(`${label}: patch ${k}: ${status.error_msg() || 'not a Draco mesh'}`);
        const points = mesh.num_points();
        const faces = mesh.num_faces();
        const indexBytes = faces * 3 * 4;
        const ptr = draco._malloc(indexBytes);
        decoder.GetTrianglesUInt32Array(mesh, indexBytes, ptr);
        const triangles = new Uint32Array(draco.HEAPU32.buffer, ptr, faces * 3).slice();
        draco._free(ptr);
        const arrays = {};
        for (const a of attributes) {
          const attribute = decoder.GetAttributeByUniqueId(mesh, a.dracoId);
          if (!attribute || attribute.ptr === 0) throw new Error(`${label}: patch ${k}: attribute "${a.name}" (draco id ${a.dracoId}) missing`);
          const components = attribute.num_components();
          const type = a.name === 'position' || a.name === 'normal' ? 'float32' : a.type;
          const Typed = kTypedArrays[type];
          const byteLength = points * components * Typed.BYTES_PER_ELEMENT;
          const dataPtr = draco._malloc(byteLength);
          const ok = decoder.GetAttributeDataArrayForAllPoints(mesh, attribute, dracoDataType(draco, type), byteLength, dataPtr);
          if (!ok) {
            draco._free(dataPtr);
            throw new Error(`${label}: patch ${k}: attribute "${a.name}" cannot be read as ${type}`);
          }
          arrays[a.name] = { data: new Typed(draco.HEAPU8.buffer, dataPtr, points * components).slice(), components };
          draco._free(dataPtr);
        }
        decoded.push({ points, triangles, arrays });
        vertexCount += points;
        indexCount += triangles.length;
      } finally {
        draco.destroy(mesh);
      }
    });
  } finally {
    draco.destroy(decoder);
  }
  const Index = vertexCount > 65535 ? Uint32Array : Uint16Array;
  const indices = new Index(indexCount);
  const patchRanges = [];
  const arrays = {};
  for (const a of attributes) {
    const components = decoded.length ? decoded[0].arrays[a.name].components : a.components;
    const Typed = kTypedArrays[a.name === 'position' || a.name === 'normal' ? 'float32' : a.type];
    arrays[a.name] = { data: new Typed(vertexCount * components), components };
  }
  let vertexBase = 0;
  let indexBase = 0;
  for (const d of decoded) {
    for (let i = 0; i < d.triangles.length; ++i) indices[indexBase + i] = d.triangles[i] + vertexBase;
    patchRanges.push({ start: indexBase, count: d.triangles.length });
    for (const a of attributes) {
      const { data, components } = d.arrays[a.name];
      if (components !== arrays[a.name].components) throw new Error(`${label}: attribute "${a.name}" has ${components} components in one patch, ${arrays[a.name].components} in another`);
      arrays[a.name].data.set(data, vertexBase * components);
    }
    vertexBase += d.points;
    indexBase += d.triangles.length;
  }
  return { vertexCount, indices, patchRanges, arrays };
}

/** The buffers of a decoded node, for a zero-copy postMessage transfer. */
export function transferListOf(result) {
  return [result.indices.buffer, ...Object.values(result.arrays).map((a) => a.data.buffer)];
}

/** GPU bytes of a decoded node. */
export function gpuBytesOf(result) {
  return result.indices.byteLength + Object.values(result.arrays).reduce((s, a) => s + a.data.byteLength, 0);
}
