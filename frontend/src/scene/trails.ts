// Trails of the true and estimated path, and the planned path, as line strips in
// preallocated buffers (no reallocation while a run goes on).

import * as THREE from "three";
import { nedToThreeInto } from "../ned";

export class Trail {
  readonly line: THREE.Line;
  private readonly positions: Float32Array;
  private count = 0;
  private last: [number, number, number] | null = null;

  /** capacity points; a new point is kept only after moving spacing m */
  constructor(
    color: number,
    private readonly capacity = 20_000,
    private readonly spacing = 0.5,
    opacity = 1,
  ) {
    this.positions = new Float32Array(capacity * 3);
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(this.positions, 3).setUsage(THREE.DynamicDrawUsage));
    g.setDrawRange(0, 0);
    this.line = new THREE.Line(g, new THREE.LineBasicMaterial({ color, transparent: opacity < 1, opacity }));
    this.line.frustumCulled = false;
  }

  /** Append a NED point. */
  push(ned: readonly [number, number, number]): void {
    if (this.last) {
      const dx = ned[0] - this.last[0];
      const dy = ned[1] - this.last[1];
      const dz = ned[2] - this.last[2];
      if (dx * dx + dy * dy + dz * dz < this.spacing * this.spacing) return;
    }
    if (this.count >= this.capacity) {
      // full: keep every other point, so the whole run stays drawn at half the detail
      for (let i = 0; i < this.capacity / 2; i++) this.positions.copyWithin(3 * i, 6 * i, 6 * i + 3);
      this.count = this.capacity / 2;
    }
    nedToThreeInto(ned[0], ned[1], ned[2], this.positions, 3 * this.count);
    this.count++;
    this.last = [ned[0], ned[1], ned[2]];
    const g = this.line.geometry;
    g.setDrawRange(0, this.count);
    const attr = g.getAttribute("position") as THREE.BufferAttribute;
    attr.needsUpdate = true;
  }

  clear(): void {
    this.count = 0;
    this.last = null;
    this.line.geometry.setDrawRange(0, 0);
  }

  get length(): number {
    return this.count;
  }
}

export function pathLine(path: Array<[number, number, number]>, color: number): THREE.Line {
  const positions = new Float32Array(path.length * 3);
  path.forEach((p, i) => nedToThreeInto(p[0], p[1], p[2], positions, 3 * i));
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.BufferAttribute(positions, 3));
  const line = new THREE.Line(g, new THREE.LineDashedMaterial({ color, dashSize: 4, gapSize: 3, transparent: true, opacity: 0.7 }));
  line.computeLineDistances();
  return line;
}
