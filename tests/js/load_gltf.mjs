// Load glTF files with three.js' GLTFLoader and its MeshoptDecoder in plain Node: a
// real web client in the test suite (tests/test_threejs.py).
//
//   node tests/js/load_gltf.mjs FILE.glb [FILE.gltf ...]
//
// Prints one JSON line per file, in order:
//   {"file", "ok", "error", "extensionsRequired", "extensionsUsed", "meshopt_views",
//    "nodes": [names of every Object3D in the loaded scene, depth first],
//    "lod_objects": [{"name", "levels"}] (THREE.LOD objects; GLTFLoader makes none
//                   unless an MSFT_lod plugin is registered, three has no such plugin),
//    "meshes": [{"name", "node" (glTF node index), "role" (extras.role), "parent", "instanced", "instances", "triangles", "vertices",
//                "box": [[minx, miny, minz], [maxx, maxy, maxz]] (world space,
//                instances included), "attributes": {semantic: [array type,
//                itemSize, normalized]}}],
//    "all_meshes": [{"index", "name", "triangles"}] (every glTF mesh, also those of
//                   nodes outside the scene such as MSFT_lod alternates)}
//
// No DOM: GLB and .gltf are parsed from bytes read here (external buffers handed to the
// loader as data: URIs, which Node's fetch reads). Images are not decoded: a stub
// texture loader hands back an empty Texture, so a textured file still loads (its
// geometry is what is compared); "images" counts how many were stubbed.
import { readFileSync } from 'node:fs';
import { dirname, resolve } from 'node:path';

import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { MeshoptDecoder } from 'three/examples/jsm/libs/meshopt_decoder.module.js';

globalThis.self ??= globalThis; // GLTFLoader reads self.URL for images in buffer views

function stubTextures(counter) {
  // A loader that "loads" every image as an empty Texture (no DOM to decode into).
  return (parser) => {
    parser.textureLoader = {
      load(url, onLoad) {
        counter.images += 1;
        onLoad(new THREE.Texture());
      },
      setCrossOrigin() { return this; },
      setWithCredentials() { return this; },
      setRequestHeader() { return this; },
      setPriority() { return this; },
      setCache() { return this; },
    };
    return { name: 'planetbake_stub_images' };
  };
}

function countingDecoder(counter) {
  // The real MeshoptDecoder; counts the buffer views it decodes.
  return {
    supported: MeshoptDecoder.supported,
    ready: MeshoptDecoder.ready,
    decodeGltfBuffer: (...args) => {
      counter.views += 1;
      return MeshoptDecoder.decodeGltfBuffer(...args);
    },
    decodeGltfBufferAsync: (...args) => {
      counter.views += 1;
      return MeshoptDecoder.decodeGltfBufferAsync(...args);
    },
  };
}

function triangles(geometry) {
  const n = geometry.index ? geometry.index.count : geometry.attributes.position.count;
  return Math.floor(n / 3);
}

function nodeOf(object, associations) {
  // The glTF node index an object stands for (a primitive of a multi-primitive mesh
  // stands for its node's Group), or null.
  for (let o = object; o; o = o.parent) {
    const a = associations.get(o);
    if (a && a.nodes !== undefined) return a.nodes;
  }
  return null;
}

function describe(object, associations) {
  const geometry = object.geometry;
  const attributes = {};
  for (const [name, attr] of Object.entries(geometry.attributes)) {
    attributes[name] = [attr.array.constructor.name, attr.itemSize, attr.normalized];
  }
  const box = new THREE.Box3().setFromObject(object, true);
  return {
    name: object.name,
    node: nodeOf(object, associations),
    role: object.userData.role ?? object.parent?.userData.role ?? null,
    parent: object.parent ? object.parent.name : null,
    instanced: object.isInstancedMesh === true,
    instances: object.isInstancedMesh ? object.count : null,
    triangles: triangles(geometry),
    vertices: geometry.attributes.position.count,
    box: [box.min.toArray(), box.max.toArray()],
    attributes,
  };
}

async function load(file) {
  const counter = { views: 0, images: 0 };
  const manager = new THREE.LoadingManager();
  const folder = dirname(resolve(file));
  manager.setURLModifier((url) => {
    if (url.startsWith('data:')) return url;
    const bytes = readFileSync(resolve(folder, decodeURIComponent(url)));
    return `data:application/octet-stream;base64,${bytes.toString('base64')}`;
  });
  const loader = new GLTFLoader(manager);
  loader.setMeshoptDecoder(countingDecoder(counter));
  loader.register(stubTextures(counter));
  const bytes = readFileSync(file);
  const data = file.endsWith('.gltf') ? bytes.toString('utf8') : bytes.buffer.slice(
    bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  await MeshoptDecoder.ready;
  const gltf = await loader.parseAsync(data, '');
  const json = gltf.parser.json;
  const scene = gltf.scene;
  scene.updateMatrixWorld(true);
  const nodes = [];
  const meshes = [];
  const lods = [];
  scene.traverse((object) => {
    if (object !== scene) nodes.push(object.name);
    if (object.isMesh) meshes.push(describe(object, gltf.parser.associations));
    if (object.isLOD) lods.push({ name: object.name, levels: object.levels.length });
  });
  const all = [];
  for (let i = 0; i < (json.meshes || []).length; i += 1) {
    const mesh = await gltf.parser.getDependency('mesh', i);
    let count = 0;
    mesh.traverse((o) => { if (o.isMesh) count += triangles(o.geometry); });
    all.push({ index: i, name: json.meshes[i].name ?? null, triangles: count });
  }
  return {
    file,
    ok: true,
    error: null,
    extensionsRequired: json.extensionsRequired || [],
    extensionsUsed: json.extensionsUsed || [],
    meshopt_views: counter.views,
    images: counter.images,
    nodes,
    lod_objects: lods,
    meshes,
    all_meshes: all,
  };
}

// GLTFLoader warns through console.warn (unknown extensions): keep stdout JSON only.
const warnings = [];
console.warn = (...args) => warnings.push(args.join(' '));
for (const file of process.argv.slice(2)) {
  warnings.length = 0;
  let report;
  try {
    report = await load(file);
  } catch (error) {
    report = { file, ok: false, error: String(error && error.stack || error) };
  }
  report.warnings = [...warnings];
  process.stdout.write(`${JSON.stringify(report)}\n`);
}
