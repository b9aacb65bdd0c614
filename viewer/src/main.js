// SPDX-License-Identifier: BSD-3-Clause
// The page `ndtkit view` writes: an NDT / EA-NDT map as ellipsoids (one InstancedMesh per chunk
// of the ground and level of detail, coloured by class or by height), trajectories coloured by
// their error, the tiles, a map update's removed and added cells, and a scan at its pose. The
// data is the JSON in <script id="ndtkit-data">; when the scene is built, <body> says what it
// holds (data-ready, data-cells, data-trajectories, ...), which the browser test reads.
import * as THREE from 'three';
import { MapControls } from 'three/examples/jsm/controls/MapControls.js';

const t0 = performance.now();
const data = JSON.parse(document.getElementById('ndtkit-data').textContent);

function floats(b64) {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
  return new Float32Array(bytes.buffer);
}
function bytes(b64) {
  const bin = atob(b64);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
  return out;
}

// SemanticKITTI's colours (semantic-kitti.yaml, as RGB), grey for the others.
const CLASS_RGB = {
  0: [160, 160, 160], 40: [255, 0, 255], 44: [255, 150, 255], 48: [75, 0, 75], 49: [175, 0, 75],
  50: [255, 200, 0], 51: [255, 120, 50], 52: [255, 150, 0], 60: [150, 255, 170], 70: [0, 175, 0],
  71: [135, 60, 0], 72: [150, 240, 80], 80: [255, 240, 150], 81: [255, 0, 0], 10: [100, 150, 245],
};
function classColor(c) {
  const rgb = CLASS_RGB[c] || [200, 200, 200];
  return new THREE.Color(rgb[0] / 255, rgb[1] / 255, rgb[2] / 255);
}
// Blue (low) to red (high): a hue ramp.
function rampColor(t) {
  return new THREE.Color().setHSL((1 - Math.min(Math.max(t, 0), 1)) * 0.66, 1.0, 0.5);
}

const canvas = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x15181d);
scene.add(new THREE.HemisphereLight(0xffffff, 0x303030, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(0.3, -0.5, 1);
scene.add(sun);
const camera = new THREE.PerspectiveCamera(55, window.innerWidth / window.innerHeight, 0.5, 20000);
camera.up.set(0, 0, 1);

const stats = { cells: 0, chunks: 0, trajectories: 0, tiles: 0, changes: 0, scan_points: 0 };
const centre = new THREE.Vector3(...(data.centre || [0, 0, 0]));

// Cells in chunks of the ground, each a THREE.LOD: fine ellipsoids near, coarse ones farther,
// the means alone far away, so that a map of 100 000 cells and more stays smooth.
function addCells(cells) {
  const n = cells.count;
  if (!n) return;
  const m = floats(cells.data);  // per cell: x y z, then the 3x3 axes (row-major)
  const cls = cells.classes ? bytes(cells.classes) : null;
  const zs = [];
  for (let i = 0; i < n; ++i) zs.push(m[12 * i + 2]);
  zs.sort((a, b) => a - b);
  const zlo = zs[Math.floor(0.02 * n)], zhi = zs[Math.floor(0.98 * n)] + 1e-6;
  const colour = (i) => (data.color_by === 'class' && cls ? classColor(cls[i])
                                                          : rampColor((m[12 * i + 2] - zlo) / (zhi - zlo)));
  const chunk = data.chunk_m || 64;
  const groups = new Map();
  for (let i = 0; i < n; ++i) {
    const key = `${Math.floor(m[12 * i] / chunk)},${Math.floor(m[12 * i + 1] / chunk)}`;
    if (!groups.has(key)) groups.set(key, []);
    groups.get(key).push(i);
  }
  const fine = new THREE.IcosahedronGeometry(1, 1), coarse = new THREE.OctahedronGeometry(1, 0);
  const material = new THREE.MeshLambertMaterial({ color: 0xffffff });
  const M = new THREE.Matrix4();
  for (const ids of groups.values()) {
    const lod = new THREE.LOD();
    const c = new THREE.Vector3();
    for (const i of ids) c.add(new THREE.Vector3(m[12 * i], m[12 * i + 1], m[12 * i + 2]));
    c.divideScalar(ids.length);
    lod.position.copy(c);
    const levels = [[fine, 0], [coarse, data.lod_coarse_m || 120]];
    for (const [geometry, distance] of levels) {
      const mesh = new THREE.InstancedMesh(geometry, material, ids.length);
      ids.forEach((i, k) => {
        const o = 12 * i;
        M.set(m[o + 3], m[o + 4], m[o + 5], m[o] - c.x, m[o + 6], m[o + 7], m[o + 8],
              m[o + 1] - c.y, m[o + 9], m[o + 10], m[o + 11], m[o + 2] - c.z, 0, 0, 0, 1);
        mesh.setMatrixAt(k, M);
        mesh.setColorAt(k, colour(i));
      });
      mesh.computeBoundingSphere();
      lod.addLevel(mesh, distance);
    }
    const pts = new Float32Array(3 * ids.length), col = new Float32Array(3 * ids.length);
    ids.forEach((i, k) => {
      pts.set([m[12 * i] - c.x, m[12 * i + 1] - c.y, m[12 * i + 2] - c.z], 3 * k);
      const cc = colour(i);
      col.set([cc.r, cc.g, cc.b], 3 * k);
    });
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pts, 3));
    g.setAttribute('color', new THREE.BufferAttribute(col, 3));
    lod.addLevel(new THREE.Points(g, new THREE.PointsMaterial({ size: 2, sizeAttenuation: false,
                                                                 vertexColors: true })),
                 data.lod_points_m || 400);
    scene.add(lod);
    stats.chunks += 1;
  }
  stats.cells = n;
}

function addTrajectory(t) {
  const p = t.points;
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(p.flat()), 3));
  const col = new Float32Array(3 * p.length);
  const max = t.error ? Math.max(...t.error, 1e-6) : 1;
  for (let i = 0; i < p.length; ++i) {
    const c = t.error ? rampColor(t.error[i] / max) : new THREE.Color(t.color || '#ffffff');
    col.set([c.r, c.g, c.b], 3 * i);
  }
  g.setAttribute('color', new THREE.BufferAttribute(col, 3));
  scene.add(new THREE.Line(g, new THREE.LineBasicMaterial({ vertexColors: true })));
  stats.trajectories += 1;
}

function addTiles(tiles) {
  const v = [];
  for (const t of tiles) {
    const [x, y, s] = [t.x0, t.y0, t.size], z = centre.z;
    v.push(x, y, z, x + s, y, z, x + s, y, z, x + s, y + s, z, x + s, y + s, z, x, y + s, z, x,
           y + s, z, x, y, z);
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(v), 3));
  scene.add(new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0x5a6a80 })));
  stats.tiles = tiles.length;
}

function addPoints(b64, colour, size, key) {
  const p = floats(b64);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(p, 3));
  scene.add(new THREE.Points(g, new THREE.PointsMaterial({ color: colour, size,
                                                           sizeAttenuation: false })));
  stats[key] += p.length / 3;
}

addCells(data.cells || { count: 0 });
for (const t of data.trajectories || []) addTrajectory(t);
if (data.tiles) addTiles(data.tiles);
if (data.changes) {
  if (data.changes.removed) addPoints(data.changes.removed, 0xff3030, 5, 'changes');
  if (data.changes.added) addPoints(data.changes.added, 0x30ff60, 5, 'changes');
}
if (data.scan) addPoints(data.scan, 0x40e0ff, 1.5, 'scan_points');

// The view: the whole map, or "#target=x,y,z&distance=d" (a link to a place).
const view = new URLSearchParams(window.location.hash.slice(1));
if (view.has('target')) centre.set(...view.get('target').split(',').map(Number));
const radius = view.has('distance') ? Number(view.get('distance')) : data.radius || 100;
camera.position.set(centre.x - 0.6 * radius, centre.y - 0.9 * radius, centre.z + 0.7 * radius);
const controls = new MapControls(camera, renderer.domElement);
controls.target.copy(centre);
controls.screenSpacePanning = false;
controls.update();

const info = document.getElementById('info');
info.textContent = `${data.name}: ${stats.cells} cells (${data.color_by}), ` +
                   `${stats.trajectories} trajectories, ${stats.tiles} tiles; frame ${data.frame}`;
function frame() {
  renderer.render(scene, camera);
}
frame();
Object.assign(document.body.dataset, {
  ready: '1', cells: stats.cells, chunks: stats.chunks, trajectories: stats.trajectories,
  tiles: stats.tiles, changes: stats.changes, scanPoints: stats.scan_points,
  triangles: renderer.info.render.triangles, drawCalls: renderer.info.render.calls,
  buildMs: Math.round(performance.now() - t0),
});
controls.addEventListener('change', frame);
window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
  frame();
});
