// The seabed from hello.seabed: a height field coloured by depth, lit once.
//
// It is cut into tiles so that three.js's frustum culling drops the ones out of view; under
// water the camera's far plane sits where the fog is opaque, so only the few tiles around
// the vehicle are drawn. The software renderer of a headless browser pays for every
// triangle it is given, seen or not.

import * as THREE from "three";
import type { Seabed } from "../protocol";
import { nedToThree, nedToThreeInto } from "../ned";

/** nodes per tile side (cells + 1) */
export const TILE_NODES = 17;
/** a seabed larger than this many nodes a side is decimated first */
export const MAX_SEABED_NODES = 257;

const SHALLOW = new THREE.Color(0xb9a77f);
const DEEP = new THREE.Color(0x3d4a3c);

interface Grid {
  cell: number;
  rows: number[];
  cols: number[];
  depth(i: number, j: number): number;
}

function grid(seabed: Seabed): Grid {
  const rows = seabed.depth.length;
  const cols = rows ? seabed.depth[0].length : 0;
  const step = Math.max(1, Math.ceil(Math.max(rows, cols) / MAX_SEABED_NODES));
  const r: number[] = [];
  const c: number[] = [];
  for (let k = 0; k < rows; k += step) r.push(k);
  for (let k = 0; k < cols; k += step) c.push(k);
  // keep the far edges so the seabed covers what the server sent
  if (r[r.length - 1] !== rows - 1) r.push(rows - 1);
  if (c[c.length - 1] !== cols - 1) c.push(cols - 1);
  return { cell: seabed.cell_size, rows: r, cols: c, depth: (i, j) => seabed.depth[r[i]][c[j]] };
}

/** Upward unit normal (three.js axes) at node (i, j): for depth d(n, e) it is along
 * (∂d/∂n, ∂d/∂e, −1) in NED, by central differences. */
function normalAt(g: Grid, i: number, j: number, out: THREE.Vector3): THREE.Vector3 {
  const i0 = Math.max(0, i - 1);
  const i1 = Math.min(g.rows.length - 1, i + 1);
  const j0 = Math.max(0, j - 1);
  const j1 = Math.min(g.cols.length - 1, j + 1);
  const dn = (g.depth(i1, j) - g.depth(i0, j)) / Math.max(1e-9, (g.rows[i1] - g.rows[i0]) * g.cell);
  const de = (g.depth(i, j1) - g.depth(i, j0)) / Math.max(1e-9, (g.cols[j1] - g.cols[j0]) * g.cell);
  return out.set(...nedToThree([dn, de, -1])).normalize();
}

export function buildSeabed(seabed: Seabed): THREE.Group {
  const g = grid(seabed);
  const nr = g.rows.length;
  const nc = g.cols.length;
  let dmin = Infinity;
  let dmax = -Infinity;
  for (let i = 0; i < nr; i++) {
    for (let j = 0; j < nc; j++) {
      const d = g.depth(i, j);
      if (d < dmin) dmin = d;
      if (d > dmax) dmax = d;
    }
  }
  const span = Math.max(dmax - dmin, 1e-6);
  const sun = new THREE.Vector3(...nedToThree([-0.2, 0.3, -1])).normalize();
  const material = new THREE.MeshBasicMaterial({ vertexColors: true });
  const group = new THREE.Group();
  group.name = "seabed";
  const color = new THREE.Color();
  const n = new THREE.Vector3();
  const step = TILE_NODES - 1;
  for (let i0 = 0; i0 < nr - 1; i0 += step) {
    for (let j0 = 0; j0 < nc - 1; j0 += step) {
      const ti = Math.min(TILE_NODES, nr - i0);
      const tj = Math.min(TILE_NODES, nc - j0);
      const positions = new Float32Array(ti * tj * 3);
      const colors = new Float32Array(ti * tj * 3);
      for (let a = 0; a < ti; a++) {
        for (let b = 0; b < tj; b++) {
          const k = a * tj + b;
          const d = g.depth(i0 + a, j0 + b);
          nedToThreeInto(
            seabed.north0 + g.rows[i0 + a] * seabed.cell_size,
            seabed.east0 + g.cols[j0 + b] * seabed.cell_size,
            d,
            positions,
            3 * k,
          );
          // the seabed does not move: its lighting is baked into the colours, from the
          // normal of the whole grid (so tiles meet without a seam), and it is drawn unlit
          const shade = 0.35 + 0.65 * Math.max(0, normalAt(g, i0 + a, j0 + b, n).dot(sun));
          color.copy(SHALLOW).lerp(DEEP, (d - dmin) / span).multiplyScalar(shade);
          colors.set([color.r, color.g, color.b], 3 * k);
        }
      }
      const index: number[] = [];
      for (let a = 0; a < ti - 1; a++) {
        for (let b = 0; b < tj - 1; b++) {
          const k = a * tj + b;
          index.push(k, k + 1, k + tj, k + 1, k + tj + 1, k + tj);
        }
      }
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
      geometry.setAttribute("color", new THREE.BufferAttribute(colors, 3));
      geometry.setIndex(index);
      geometry.computeBoundingSphere();
      group.add(new THREE.Mesh(geometry, material));
    }
  }
  return group;
}
