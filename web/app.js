// medmesh viewer: uploads a mesh or mask as a job (POST /v1/jobs), polls it, then shows the surface
// the cascade starts from (a second job with pipeline=cascade, stages=0: the cleaned upload, for
// masks their Marching Cubes surface) beside the optimised result, both decoded
// from Draco by three's DRACOLoader. Every request goes to medmeshd's API (same origin, or ?api=).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { OBJLoader } from 'three/addons/loaders/OBJLoader.js';
import { PLYLoader } from 'three/addons/loaders/PLYLoader.js';
import { STLLoader } from 'three/addons/loaders/STLLoader.js';
import { PLYExporter } from 'three/addons/exporters/PLYExporter.js';
import { STLExporter } from 'three/addons/exporters/STLExporter.js';
import { mergeVertices } from 'three/addons/utils/BufferGeometryUtils.js';

// The loader's promise never settles when the CSP refuses its wasm or worker (docs/viewer.md: the CSP).
const DECODE_TIMEOUT_MS = 20000;
const POLL_MS = 250;
const BACKGROUND = 0xffffff;
const INPUT_COLOUR = 0xb8bfc9;
const RESULT_COLOUR = 0xe0a96d;

// Upload media types by file name (proto/openapi.yaml); anything else is sniffed by the server.
const INPUT_TYPES = [
  ['.nii.gz', 'application/gzip', 'mask'],
  ['.nii', 'application/x-nifti', 'mask'],
  ['.nrrd', 'application/x-nrrd', 'mask'],
  ['.dcm', 'application/dicom', 'mask'],
  ['.drc', 'application/x-draco', 'mesh'],
  ['.ply', 'application/x-ply', 'mesh'],
  ['.obj', 'model/obj', 'mesh'],
  ['.stl', 'model/stl', 'mesh'],
];

const $ = (id) => document.getElementById(id);
const api = apiBase();
const draco = new DRACOLoader();
const view = createView($('canvas'));
let current = null; // {input, result, resultBytes, stats}

function apiBase() {
  const given = new URLSearchParams(location.search).get('api');
  return given ? new URL(given).origin : '';
}

function inputType(file) {
  const name = file.name.toLowerCase();
  const match = INPUT_TYPES.find(([ext]) => name.endsWith(ext));
  return match ? { type: match[1], kind: match[2] } : { type: 'application/octet-stream', kind: 'unknown' };
}

function headers(extra = {}) {
  const token = $('token').value.trim();
  return token ? { ...extra, Authorization: `Bearer ${token}` } : extra;
}

async function problemText(response) {
  try {
    const p = await response.json();
    return `${p.title ?? response.status}: ${p.detail ?? ''}`;
  } catch {
    return `HTTP ${response.status}`;
  }
}

async function apiJson(path, init = {}) {
  const response = await fetch(api + path, { ...init, headers: headers(init.headers) });
  if (!response.ok) throw new Error(await problemText(response));
  return response.json();
}

function setStatus(text, error = false) {
  $('status').textContent = text;
  $('status').classList.toggle('error', error);
}

// ---------------------------------------------------------------------------------------------
// Jobs

async function submitJob(file, query) {
  const { type } = inputType(file);
  return apiJson(`/v1/jobs?${query}`, { method: 'POST', body: file, headers: { 'Content-Type': type } });
}

async function waitForJob(job, onProgress) {
  for (;;) {
    if (job.state === 'succeeded') return job;
    if (job.state === 'failed' || job.state === 'cancelled') {
      const e = job.error;
      throw new Error(e ? `${e.title}: ${e.detail}` : `the job was ${job.state}`);
    }
    onProgress(job);
    await new Promise((resolve) => setTimeout(resolve, POLL_MS));
    job = await apiJson(job.links.self);
  }
}

async function fetchResult(job) {
  const response = await fetch(api + job.links.result, { headers: headers() });
  if (!response.ok) throw new Error(await problemText(response));
  return response.arrayBuffer();
}

function decodeDraco(bytes) {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(
      () => reject(new Error(`the Draco decoder did not answer within ${DECODE_TIMEOUT_MS / 1000} s ` +
        '(see the browser console: a Content-Security-Policy or worker error?)')),
      DECODE_TIMEOUT_MS);
    // parse() hands the buffer to a worker; keep our copy for the download link.
    draco.parse(bytes.slice(0), (geometry) => { clearTimeout(timer); resolve(geometry); },
      (error) => { clearTimeout(timer); reject(error); });
  });
}

function queries() {
  const common = new URLSearchParams({ model: $('model').value });
  const { kind } = inputType($('file').files[0]);
  if (kind === 'mask') {
    const labels = document.querySelector('input[name=labels]:checked').value;
    if (labels === 'one') common.set('label', $('label').value);
    if (labels === 'all') common.set('labels', 'all');
  }
  const result = new URLSearchParams(common);
  result.set('pipeline', $('pipeline').value);  // meshes: slice-aware when their MC grid comes back
  if ($('stages').value !== '') result.set('stages', $('stages').value);
  if ($('decimate').value !== '') result.set('decimate', $('decimate').value);
  // The starting surface: the same decode, cleaning and Marching Cubes, no cascade stage.
  const start = new URLSearchParams(common);
  start.set('pipeline', 'cascade');
  start.set('stages', '0');
  return { result, start };
}

async function run(event) {
  event.preventDefault();
  const file = $('file').files[0];
  if (!file) return;
  $('submit').disabled = true;
  document.body.dataset.result = 'pending';
  $('progress').value = 0;
  try {
    const { result, start } = queries();
    setStatus('uploading…');
    const startJob = await submitJob(file, start);
    const resultJob = await submitJob(file, result);
    document.body.dataset.jobId = resultJob.id;
    const done = await waitForJob(resultJob, (job) => {
      $('progress').value = job.progress.fraction;
      setStatus(`${job.state}: ${job.progress.stage} ${(100 * job.progress.fraction).toFixed(0)} %`);
    });
    $('progress').value = 1;
    const startDone = await waitForJob(startJob, () => setStatus('waiting for the starting surface…'));
    setStatus('decoding…');
    const [resultBytes, startBytes] = await Promise.all([fetchResult(done), fetchResult(startDone)]);
    const [resultGeometry, startGeometry] = await Promise.all([decodeDraco(resultBytes), decodeDraco(startBytes)]);
    current = { input: startGeometry, result: resultGeometry, resultBytes, stats: done.stats, name: file.name };
    view.show(startGeometry, resultGeometry, displacement(startGeometry, resultGeometry));
    showStats(done.stats);
    showDownloads();
    setStatus(`done: job ${done.id}`);
    document.body.dataset.result = 'drawn';
  } catch (error) {
    setStatus(error.message, true);
    document.body.dataset.result = 'failed';
  } finally {
    $('submit').disabled = false;
  }
}

// ---------------------------------------------------------------------------------------------
// Stats and downloads

function showStats(stats) {
  const change = stats.volume_before ? (100 * (stats.volume_after - stats.volume_before)) / stats.volume_before : 0;
  const stages = Object.entries(stats.stage_seconds ?? {}).map(([k, v]) => `${k} ${v.toFixed(2)}`).join(', ');
  const rows = [
    ['faces', 'faces', String(stats.faces)],
    ['vertices', 'vertices', String(stats.vertices)],
    ['volume before (mm³)', 'volume_before', stats.volume_before.toFixed(1)],
    ['volume after (mm³)', 'volume_after', stats.volume_after.toFixed(1)],
    ['volume change', 'volume_change', `${change.toFixed(2)} %`],
    ['time (s)', 'seconds', stats.seconds.toFixed(2)],
    ['stage times (s)', 'stage_seconds', stages],
    ['model', 'model', `${stats.model} (${stats.stages} stages)`],
    ['frame', 'frame', stats.frame],
  ];
  if (stats.decimation) rows.push(['decimated', 'decimation', `${stats.decimation.faces_before} → ${stats.decimation.faces_after}`]);
  const list = $('stats');
  list.replaceChildren();
  for (const [title, key, value] of rows) {
    const dt = document.createElement('dt');
    dt.textContent = title;
    const dd = document.createElement('dd');
    dd.textContent = value;
    dd.dataset.stat = key;
    list.append(dt, dd);
  }
}

// .drc is the server's own bytes; .stl and .ply are written here from the decoded (16-bit
// quantised) positions; for full precision submit the job with format=ply or format=stl.
function showDownloads() {
  const base = current.name.replace(/(\.nii)?\.[^.]+$/i, '') || 'result';
  const plain = new THREE.BufferGeometry();
  plain.setAttribute('position', current.result.getAttribute('position'));
  plain.setIndex(current.result.getIndex());
  const mesh = new THREE.Mesh(plain);
  const files = [
    ['drc', new Blob([current.resultBytes], { type: 'application/octet-stream' })],
    ['stl', new Blob([new STLExporter().parse(mesh, { binary: true })], { type: 'model/stl' })],
  ];
  new PLYExporter().parse(mesh, (ply) => {
    files.push(['ply', new Blob([ply], { type: 'application/x-ply' })]);
    const links = $('downloads');
    for (const a of links.querySelectorAll('a')) URL.revokeObjectURL(a.href);
    links.replaceChildren(...files.map(([ext, blob]) => {
      const a = document.createElement('a');
      a.href = URL.createObjectURL(blob);
      a.download = `${base}-medmesh.${ext}`;
      a.textContent = `.${ext}`;
      return a;
    }));
  }, { binary: true, littleEndian: true });
}

// ---------------------------------------------------------------------------------------------
// Distance moved per result vertex: exact when the two meshes share connectivity and vertex order
// (no decimation: the cascade only moves vertices, and Draco orders equal connectivity alike),
// otherwise the distance to the nearest point of the starting surface.

function displacement(start, result) {
  const a = start.getAttribute('position');
  const b = result.getAttribute('position');
  if (a.count === b.count && sameIndex(start.getIndex(), result.getIndex())) {
    const d = new Float32Array(b.count);
    for (let i = 0; i < b.count; ++i)
      d[i] = Math.hypot(b.getX(i) - a.getX(i), b.getY(i) - a.getY(i), b.getZ(i) - a.getZ(i));
    return { values: d, exact: true };
  }
  return { values: surfaceDistances(start, b), exact: false };
}

function sameIndex(x, y) {
  if (!x || !y || x.count !== y.count) return false;
  for (let i = 0; i < x.count; ++i) if (x.getX(i) !== y.getX(i)) return false;
  return true;
}

function surfaceDistances(surface, points) {
  const pos = surface.getAttribute('position');
  const index = surface.getIndex();
  const tri = (t, k) => (index ? index.getX(3 * t + k) : 3 * t + k);
  const triangles = index ? index.count / 3 : pos.count / 3;
  surface.computeBoundingBox();
  const box = surface.boundingBox;
  const size = box.getSize(new THREE.Vector3());
  const cell = Math.max(size.x, size.y, size.z, 1e-9) / Math.max(1, Math.cbrt(triangles));
  const dims = [size.x, size.y, size.z].map((s) => Math.max(1, Math.ceil(s / cell)));
  const cellOf = (v, axis) => Math.min(dims[axis] - 1, Math.max(0, Math.floor((v - box.min.getComponent(axis)) / cell)));
  const grid = new Map();
  const key = (i, j, k) => (i * dims[1] + j) * dims[2] + k;
  const A = new THREE.Vector3(), B = new THREE.Vector3(), C = new THREE.Vector3();
  for (let t = 0; t < triangles; ++t) {
    A.fromBufferAttribute(pos, tri(t, 0));
    B.fromBufferAttribute(pos, tri(t, 1));
    C.fromBufferAttribute(pos, tri(t, 2));
    const lo = [0, 1, 2].map((ax) => cellOf(Math.min(A.getComponent(ax), B.getComponent(ax), C.getComponent(ax)), ax));
    const hi = [0, 1, 2].map((ax) => cellOf(Math.max(A.getComponent(ax), B.getComponent(ax), C.getComponent(ax)), ax));
    for (let i = lo[0]; i <= hi[0]; ++i)
      for (let j = lo[1]; j <= hi[1]; ++j)
        for (let k = lo[2]; k <= hi[2]; ++k) {
          const kk = key(i, j, k);
          if (!grid.has(kk)) grid.set(kk, []);
          grid.get(kk).push(t);
        }
  }
  const triangle = new THREE.Triangle();
  const p = new THREE.Vector3(), q = new THREE.Vector3();
  const out = new Float32Array(points.count);
  const maxRing = Math.max(...dims);
  for (let v = 0; v < points.count; ++v) {
    p.fromBufferAttribute(points, v);
    const c = [0, 1, 2].map((ax) => cellOf(p.getComponent(ax), ax));
    // Unvisited cells lie beyond ring r: at least r cells from p's (clamped) cell, and outside the
    // box at least as far as the box (projection onto the box never lengthens a distance).
    const outside = box.distanceToPoint(p);
    let best = Infinity;
    for (let r = 0; r <= maxRing; ++r) {
      for (let i = c[0] - r; i <= c[0] + r; ++i)
        for (let j = c[1] - r; j <= c[1] + r; ++j)
          for (let k = c[2] - r; k <= c[2] + r; ++k) {
            if (Math.max(Math.abs(i - c[0]), Math.abs(j - c[1]), Math.abs(k - c[2])) !== r) continue;
            if (i < 0 || j < 0 || k < 0 || i >= dims[0] || j >= dims[1] || k >= dims[2]) continue;
            for (const t of grid.get(key(i, j, k)) ?? []) {
              triangle.a.fromBufferAttribute(pos, tri(t, 0));
              triangle.b.fromBufferAttribute(pos, tri(t, 1));
              triangle.c.fromBufferAttribute(pos, tri(t, 2));
              triangle.closestPointToPoint(p, q);
              best = Math.min(best, p.distanceTo(q));
            }
          }
      if (best <= Math.max(outside, r * cell)) break;
    }
    out[v] = best;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Rendering: one renderer, two scenes drawn side by side (scissor) or one of them, one camera.

function createView(canvas) {
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio);
  renderer.setClearColor(BACKGROUND);
  const camera = new THREE.PerspectiveCamera(35, 1, 0.1, 1e5);
  camera.position.set(0, 0, 100);
  const controls = new OrbitControls(camera, canvas);
  const scenes = [makeScene(), makeScene()];
  const materials = [
    new THREE.MeshStandardMaterial({ color: INPUT_COLOUR, roughness: 0.7, side: THREE.DoubleSide }),
    new THREE.MeshStandardMaterial({ color: RESULT_COLOUR, roughness: 0.7, side: THREE.DoubleSide }),
  ];
  const meshes = [null, null];
  let distances = null;

  function makeScene() {
    const scene = new THREE.Scene();
    scene.add(new THREE.HemisphereLight(0xffffff, 0x444455, 1.6));
    const light = new THREE.DirectionalLight(0xffffff, 1.4);
    scene.add(light);
    scene.userData.light = light;
    return scene;
  }

  function render() {
    const width = canvas.clientWidth, height = canvas.clientHeight;
    if (canvas.width !== Math.floor(width * renderer.getPixelRatio()) ||
        canvas.height !== Math.floor(height * renderer.getPixelRatio()))
      renderer.setSize(width, height, false);
    const mode = $('view').value;
    $('viewer').classList.toggle('single', mode !== 'side');
    const panes = mode === 'side' ? [[0, 0, width / 2], [1, width / 2, width / 2]]
      : [[mode === 'input' ? 0 : 1, 0, width]];
    renderer.setScissorTest(true);
    renderer.setScissor(0, 0, width, height);
    renderer.clear();
    for (const [which, x, w] of panes) {
      camera.aspect = w / Math.max(1, height);
      camera.updateProjectionMatrix();
      scenes[which].userData.light.position.copy(camera.position);
      renderer.setViewport(x, 0, w, height);
      renderer.setScissor(x, 0, w, height);
      renderer.render(scenes[which], camera);
    }
  }

  function applyStyle() {
    const colourBy = $('distance').checked && distances && meshes[1];
    materials.forEach((m, i) => {
      m.flatShading = !$('smooth').checked;
      m.wireframe = $('wireframe').checked;
      m.vertexColors = i === 1 && Boolean(colourBy);
      m.color.set(m.vertexColors ? 0xffffff : i === 0 ? INPUT_COLOUR : RESULT_COLOUR);
      m.needsUpdate = true;
    });
    $('legend').textContent = colourBy
      ? `blue 0 → red ${distances.max.toFixed(3)} mm (${distances.exact ? 'per-vertex displacement' : 'distance to the starting surface'})`
      : '';
    render();
  }

  function clear(which) {
    if (!meshes[which]) return;
    scenes[which].remove(meshes[which]);
    meshes[which].geometry.dispose();
    meshes[which] = null;
  }

  function setMesh(which, geometry) {
    clear(which);
    if (!geometry.getIndex()) geometry = mergeVertices(geometry);
    geometry.computeVertexNormals();
    meshes[which] = new THREE.Mesh(geometry, materials[which]);
    scenes[which].add(meshes[which]);
    return geometry;
  }

  function frame(geometry) {
    geometry.computeBoundingSphere();
    const { center, radius } = geometry.boundingSphere;
    controls.target.copy(center);
    // Far enough that the sphere fits the narrower field of view of one pane.
    const width = canvas.clientWidth / ($('view').value === 'side' ? 2 : 1);
    const vertical = THREE.MathUtils.degToRad(camera.fov);
    const horizontal = 2 * Math.atan(Math.tan(vertical / 2) * (width / Math.max(1, canvas.clientHeight)));
    const distance = (1.1 * radius) / Math.sin(Math.min(vertical, horizontal) / 2);
    camera.position.copy(center).add(new THREE.Vector3(0.6, -1.2, 0.8).normalize().multiplyScalar(distance));
    camera.up.set(0, 0, 1);
    camera.near = radius / 100;
    camera.far = radius * 100;
    controls.update();
  }

  function colour(geometry, values) {
    const sorted = Float32Array.from(values).sort();
    const max = Math.max(sorted[Math.floor(0.99 * (sorted.length - 1))] ?? 0, 1e-6);
    const colours = new Float32Array(values.length * 3);
    const c = new THREE.Color();
    for (let i = 0; i < values.length; ++i) {
      c.setHSL((2 / 3) * (1 - Math.min(1, values[i] / max)), 0.9, 0.5);
      colours.set([c.r, c.g, c.b], 3 * i);
    }
    geometry.setAttribute('color', new THREE.BufferAttribute(colours, 3));
    return max;
  }

  controls.addEventListener('change', render);
  window.addEventListener('resize', render);
  for (const id of ['view', 'smooth', 'wireframe', 'distance']) $(id).addEventListener('change', applyStyle);

  return {
    preview(geometry) {
      setMesh(0, geometry);
      clear(1);
      distances = null;
      frame(meshes[0].geometry);
      applyStyle();
    },
    show(input, result, moved) {
      setMesh(0, input);
      const g = setMesh(1, result);
      distances = { max: colour(g, moved.values), exact: moved.exact };
      frame(g);
      applyStyle();
    },
    render,
  };
}

// ---------------------------------------------------------------------------------------------
// A picked mesh file is drawn at once with three's own loader; masks need the server.

async function previewFile() {
  const file = $('file').files[0];
  if (!file) return;
  const { kind } = inputType(file);
  $('mask-options').disabled = kind === 'mesh';
  if (kind !== 'mesh') return setStatus('mask volume: press Optimise');
  try {
    const bytes = await file.arrayBuffer();
    const name = file.name.toLowerCase();
    let geometry;
    if (name.endsWith('.drc')) geometry = await decodeDraco(bytes);
    else if (name.endsWith('.ply')) geometry = new PLYLoader().parse(bytes);
    else if (name.endsWith('.stl')) geometry = new STLLoader().parse(bytes);
    else {
      const object = new OBJLoader().parse(new TextDecoder().decode(bytes));
      geometry = object.children.find((c) => c.isMesh)?.geometry;
    }
    if (!geometry) throw new Error('no triangles in this file');
    geometry.deleteAttribute('normal');
    geometry.deleteAttribute('uv');
    view.preview(geometry);
    setStatus(`${file.name}: ${geometry.getAttribute('position').count} vertices; press Optimise`);
  } catch (error) {
    setStatus(`cannot preview ${file.name}: ${error.message}; the server may still read it`, true);
  }
}

async function loadModels() {
  const info = await apiJson('/v1/models');
  const select = $('model');
  select.replaceChildren(...info.models.map((m) => {
    const option = document.createElement('option');
    option.value = m.name;
    option.textContent = `${m.name} (${m.stages} stages)`;
    option.selected = m.name === info.default;
    return option;
  }));
  const chosen = () => info.models.find((m) => m.name === select.value);
  const limitStages = () => { $('stages').max = chosen()?.stages ?? ''; };
  select.addEventListener('change', limitStages);
  limitStages();
  $('service').textContent = `${api || location.origin} · ${info.models.length} model(s)`;
}

function start() {
  loadModels().then(() => {
    setStatus('');
    document.body.dataset.ready = 'true';
  }, (error) => setStatus(`cannot list models: ${error.message} (a token needed?)`, true));
}

$('job-form').addEventListener('submit', run);
$('file').addEventListener('change', previewFile);
$('token').addEventListener('change', start);
view.render();
start();
