// GLB (glTF 2.0 binary) reader: the JSON and BIN chunks, accessors as
// tightly packed typed arrays, embedded images as Blobs, and skylit's
// city objects from EXT_structural_metadata. It reads what `skylit bake`
// writes and the common core of other GLBs: one buffer (the BIN chunk),
// triangle lists, indexed or not. Sparse accessors, external URIs and
// Draco are left out and reported.

const MAGIC = 0x46546c67; // "glTF"
const CHUNK_JSON = 0x4e4f534a;
const CHUNK_BIN = 0x004e4942;

/** Component types: typed array and bytes per component. */
const COMPONENTS = {
  5120: [Int8Array, 1],
  5121: [Uint8Array, 1],
  5122: [Int16Array, 2],
  5123: [Uint16Array, 2],
  5125: [Uint32Array, 4],
  5126: [Float32Array, 4],
};

/** Components per element of each accessor type. */
const SIZES = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4, MAT2: 4, MAT3: 9, MAT4: 16 };

/** Why a model could not be read. */
export class GlbError extends Error {}

/**
 * Splits a GLB into its JSON document and BIN chunk.
 * @param {ArrayBuffer} buffer
 * @returns {{json: object, bin: Uint8Array}}
 */
export function splitGlb(buffer) {
  const view = new DataView(buffer);
  if (buffer.byteLength < 20 || view.getUint32(0, true) !== MAGIC) {
    throw new GlbError('not a GLB file (no glTF magic)');
  }
  if (view.getUint32(4, true) !== 2) throw new GlbError('GLB version is not 2');
  const length = Math.min(view.getUint32(8, true), buffer.byteLength);
  let json = null;
  let bin = new Uint8Array(0);
  for (let at = 12; at + 8 <= length; ) {
    const size = view.getUint32(at, true);
    const type = view.getUint32(at + 4, true);
    const start = at + 8;
    if (start + size > length) throw new GlbError('a chunk runs past the end of the file');
    const bytes = new Uint8Array(buffer, start, size);
    if (type === CHUNK_JSON && json === null) {
      json = JSON.parse(new TextDecoder().decode(bytes));
    } else if (type === CHUNK_BIN && bin.byteLength === 0) {
      bin = bytes;
    }
    at = start + size + ((4 - (size % 4)) % 4);
  }
  if (json === null) throw new GlbError('GLB has no JSON chunk');
  return { json, bin };
}

/** The bytes of buffer view `index` (buffer 0 only: the BIN chunk). */
function viewBytes(doc, bin, index) {
  const bv = doc.bufferViews?.[index];
  if (!bv) throw new GlbError(`bufferView ${index} does not exist`);
  if ((bv.buffer ?? 0) !== 0) throw new GlbError('only buffer 0 (the BIN chunk) is supported');
  const offset = bv.byteOffset ?? 0;
  if (offset + bv.byteLength > bin.byteLength) {
    throw new GlbError(`bufferView ${index} runs past the BIN chunk`);
  }
  return { bytes: bin.subarray(offset, offset + bv.byteLength), stride: bv.byteStride ?? 0 };
}

/**
 * Accessor `index` as a tightly packed typed array of its component type
 * (copied out of strided views), with its element size and `normalized`.
 */
export function readAccessor(doc, bin, index) {
  const acc = doc.accessors?.[index];
  if (!acc) throw new GlbError(`accessor ${index} does not exist`);
  if (acc.sparse) throw new GlbError(`accessor ${index} is sparse (not supported)`);
  const [Type, bytesPer] = COMPONENTS[acc.componentType] ?? [];
  const size = SIZES[acc.type];
  if (!Type || !size) throw new GlbError(`accessor ${index}: unknown type ${acc.type}/${acc.componentType}`);
  const out = new Type(acc.count * size);
  if (acc.bufferView === undefined) return { array: out, size, normalized: !!acc.normalized };
  const { bytes, stride } = viewBytes(doc, bin, acc.bufferView);
  const offset = acc.byteOffset ?? 0;
  const element = size * bytesPer;
  const step = stride || element;
  if (acc.count > 0 && offset + step * (acc.count - 1) + element > bytes.byteLength) {
    throw new GlbError(`accessor ${index} runs past its bufferView`);
  }
  const base = bytes.byteOffset + offset;
  if (step === element && base % bytesPer === 0) {
    out.set(new Type(bytes.buffer, base, acc.count * size));
  } else {
    // strided or unaligned: copy element by element through a byte view
    const dst = new Uint8Array(out.buffer);
    for (let i = 0; i < acc.count; i++) {
      const from = base + i * step;
      dst.set(new Uint8Array(bytes.buffer, from, element), i * element);
    }
  }
  return { array: out, size, normalized: !!acc.normalized };
}

/** Strings of one property-table column (STRING with string offsets). */
function stringColumn(doc, bin, property, count) {
  const values = viewBytes(doc, bin, property.values).bytes;
  const offsetType = property.stringOffsetType ?? 'UINT32';
  const Type = { UINT8: Uint8Array, UINT16: Uint16Array, UINT32: Uint32Array }[offsetType];
  if (!Type) throw new GlbError(`string offsets of type ${offsetType} are not supported`);
  const raw = viewBytes(doc, bin, property.stringOffsets).bytes;
  const offsets = new Type(raw.slice().buffer, 0, count + 1);
  const decoder = new TextDecoder();
  const out = new Array(count);
  for (let i = 0; i < count; i++) {
    out[i] = decoder.decode(values.subarray(offsets[i], offsets[i + 1]));
  }
  return out;
}

/** Numbers of one FLOAT32 property-table column. */
function floatColumn(doc, bin, property, count) {
  const raw = viewBytes(doc, bin, property.values).bytes;
  if (raw.byteLength < 4 * count) throw new GlbError('a FLOAT32 column is shorter than its table');
  return Array.from(new Float32Array(raw.slice(0, 4 * count).buffer));
}

/**
 * The city objects of EXT_structural_metadata's first property table:
 * `{ids, types, skyViews}` (the object's mean sky light, null where the
 * table has none or its no-data value), indexed by feature id; empty when
 * the model has none.
 */
function readFeatures(doc, bin) {
  const ext = doc.extensions?.EXT_structural_metadata;
  const table = ext?.propertyTables?.[0];
  if (!table) return { ids: [], types: [], skyViews: [] };
  const column = (name) =>
    table.properties?.[name] ? stringColumn(doc, bin, table.properties[name], table.count) : [];
  const skyView = table.properties?.sky_view;
  const schema = ext.schema?.classes?.[table.class]?.properties?.sky_view;
  let skyViews = [];
  if (skyView && schema?.type === 'SCALAR' && schema.componentType === 'FLOAT32') {
    skyViews = floatColumn(doc, bin, skyView, table.count).map((v) => (v === schema.noData ? null : v));
  }
  return { ids: column('gml_id'), types: column('type'), skyViews };
}

/**
 * Reads a GLB into what the renderer draws.
 * @param {ArrayBuffer} buffer
 * @returns {{primitives: object[], materials: object[], textures: object[],
 *   images: Blob[], features: {ids: string[], types: string[], skyViews: (number|null)[]},
 *   bounds: {min: number[], max: number[]}, extras: object, triangles: number}}
 */
export function readGlb(buffer) {
  const { json: doc, bin } = splitGlb(buffer);
  if (doc.extensionsRequired?.length) {
    const known = new Set(['EXT_mesh_features', 'EXT_structural_metadata']);
    const unknown = doc.extensionsRequired.filter((e) => !known.has(e));
    if (unknown.length) throw new GlbError(`required extensions not supported: ${unknown.join(', ')}`);
  }

  // images: embedded bytes as Blobs, decoded later by the browser
  const images = (doc.images ?? []).map((img, i) => {
    if (img.bufferView === undefined) throw new GlbError(`image ${i} is not embedded`);
    const { bytes } = viewBytes(doc, bin, img.bufferView);
    return new Blob([bytes], { type: img.mimeType ?? 'image/png' });
  });

  // primitives of the meshes the scene's nodes refer to (no transforms:
  // skylit writes none; others are drawn untransformed)
  const primitives = [];
  const min = [Infinity, Infinity, Infinity];
  const max = [-Infinity, -Infinity, -Infinity];
  let triangles = 0;
  for (const mesh of doc.meshes ?? []) {
    for (const p of mesh.primitives ?? []) {
      if ((p.mode ?? 4) !== 4) continue; // triangles only
      const a = p.attributes ?? {};
      if (a.POSITION === undefined) continue;
      const attr = (name) => (a[name] === undefined ? null : readAccessor(doc, bin, a[name]));
      const positions = attr('POSITION');
      const indices = p.indices === undefined ? null : readAccessor(doc, bin, p.indices).array;
      const acc = doc.accessors[a.POSITION];
      grow(min, max, acc, positions.array);
      const vertices = positions.array.length / 3;
      triangles += (indices ? indices.length : vertices) / 3;
      const featureExt = p.extensions?.EXT_mesh_features?.featureIds?.[0];
      const featureAttr =
        featureExt && featureExt.attribute !== undefined ? `_FEATURE_ID_${featureExt.attribute}` : null;
      primitives.push({
        positions,
        normals: attr('NORMAL'),
        uv0: attr('TEXCOORD_0'),
        uv1: attr('TEXCOORD_1'),
        colors: attr('COLOR_0'),
        featureIds: featureAttr ? toUint32(attr(featureAttr)) : null,
        indices,
        vertices,
        material: p.material ?? -1,
      });
    }
  }
  if (primitives.length === 0) throw new GlbError('the model has no triangles');
  return {
    primitives,
    materials: doc.materials ?? [],
    textures: doc.textures ?? [],
    samplers: doc.samplers ?? [],
    images,
    features: readFeatures(doc, bin),
    bounds: { min, max },
    extras: doc.asset?.extras ?? {},
    name: doc.meshes?.[0]?.name ?? doc.scenes?.[0]?.name ?? 'model',
    triangles,
  };
}

/** Feature ids as u32 (they come as u8, u16 or exact float). */
function toUint32(accessor) {
  if (!accessor) return null;
  const out = new Uint32Array(accessor.array.length);
  for (let i = 0; i < out.length; i++) out[i] = Math.round(accessor.array[i]);
  return out;
}

/** Widens the bounds by the accessor's min/max, or by its values. */
function grow(min, max, accessor, values) {
  for (let k = 0; k < 3; k++) {
    if (accessor.min && accessor.max) {
      min[k] = Math.min(min[k], accessor.min[k]);
      max[k] = Math.max(max[k], accessor.max[k]);
    } else {
      for (let i = k; i < values.length; i += 3) {
        min[k] = Math.min(min[k], values[i]);
        max[k] = Math.max(max[k], values[i]);
      }
    }
  }
}
