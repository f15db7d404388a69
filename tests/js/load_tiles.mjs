// Load tiles.glb files with loaders.gl's glTF loader in plain Node: a real client of
// EXT_mesh_features and EXT_structural_metadata in the test suite (tests/test_tiles.py).
//
//   node tests/js/load_tiles.mjs FILE.glb [FILE.glb ...]
//
// Prints one JSON line per file, in order:
//   {"file", "ok", "error",
//    "primitives": [{"mesh", "primitive", "featureIds": [{"featureCount", "propertyTable",
//                    "attribute", "length" (ids decoded), "distinct", "ids" (every
//                    per-vertex id as decoded, in vertex order)}]}],
//    "propertyTables": [{"name", "class", "count",
//                        "properties": {name: {"length", "values"}}}]}
//
// loaders.gl decodes both extensions in place (json.meshes[m].primitives[p].extensions.
// EXT_mesh_features.featureIds[k].data, json.extensions.EXT_structural_metadata.
// propertyTables[t].properties[name].data); it checks neither featureCount nor the table's
// count, which the test compares with tiles.json itself. Enum values come back as names.
import { readFileSync } from 'node:fs';

import { parse } from '@loaders.gl/core';
import { GLTFLoader } from '@loaders.gl/gltf';

async function load(file) {
  // A fresh ArrayBuffer: a Node Buffer's .buffer is its pool, which the loader misreads.
  const bytes = new Uint8Array(readFileSync(file)).buffer;
  const gltf = await parse(bytes, GLTFLoader, {
    worker: false,
    gltf: { loadBuffers: true, loadImages: false, postProcess: false },
  });
  const json = gltf.json;
  const primitives = [];
  (json.meshes || []).forEach((mesh, m) => {
    (mesh.primitives || []).forEach((prim, p) => {
      const ext = (prim.extensions || {}).EXT_mesh_features;
      if (!ext) return;
      primitives.push({
        mesh: m,
        primitive: p,
        featureIds: ext.featureIds.map((f) => {
          const data = Array.from(f.data || []);
          return {
            featureCount: f.featureCount,
            propertyTable: f.propertyTable,
            attribute: f.attribute,
            length: data.length,
            distinct: new Set(data).size,
            ids: data,
          };
        }),
      });
    });
  });
  const meta = (json.extensions || {}).EXT_structural_metadata || {};
  const propertyTables = (meta.propertyTables || []).map((t) => {
    const properties = {};
    for (const [name, prop] of Object.entries(t.properties || {})) {
      const values = Array.from(prop.data || []);
      properties[name] = { length: values.length, values };
    }
    return { name: t.name, class: t.class, count: t.count, properties };
  });
  return { ok: true, primitives, propertyTables };
}

for (const file of process.argv.slice(2)) {
  let report;
  try {
    report = { file, ...(await load(file)) };
  } catch (error) {
    report = { file, ok: false, error: String(error && error.stack ? error.stack : error) };
  }
  process.stdout.write(JSON.stringify(report) + '\n');
}
