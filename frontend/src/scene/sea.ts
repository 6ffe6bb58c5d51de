// The sea surface: a patch of Gerstner water that follows the camera, inside a flat sea that
// reaches the horizon. The patch is the backend's field point for point (waves.ts); only its
// rim is tapered to the flat sea so the seam does not show.
//
// Shading is done per vertex on the CPU into vertex colours and drawn unlit: the software
// WebGL of a headless browser pays per pixel, and the water covers most of the screen.

import * as THREE from "three";
import type { Waves } from "../protocol";
import { nedToThree, nedToThreeInto } from "../ned";
import { WavePatch, compileWaves } from "../waves";

export interface SeaOptions {
  /** vertices per side of the moving patch, minus one */
  segments: number;
  /** m between vertices */
  cell: number;
}

/** 36 × 4 m: a 144 m patch (fog is opaque under water by ~90 m) that resolves the sea's
 * shortest components (~15 m at the default Tp = 6 s) with ~4 vertices a wavelength. */
export const DEFAULT_SEA: SeaOptions = { segments: 36, cell: 4 };

const ABOVE = new THREE.Color(0x1b5f78);
const ABOVE_FAR = new THREE.Color();
const SPECULAR = new THREE.Color(0xdff4ff);
const BELOW = new THREE.Color(0x7fd0e2);
const BELOW_FAR = new THREE.Color(0x4aa3bd);

export class Sea {
  readonly group = new THREE.Group();
  private readonly patch: WavePatch | null;
  private readonly restNow: Float64Array;
  private readonly displacement: Float64Array;
  private centre: [number, number] | null = null;
  private readonly geometry: THREE.BufferGeometry;
  private readonly rest: Float32Array;
  private readonly taper: Float32Array;
  private readonly colors: Float32Array;
  private readonly material: THREE.MeshBasicMaterial;
  private readonly farMaterial: THREE.MeshBasicMaterial;
  private readonly farSea: THREE.Mesh;
  private readonly sun = new THREE.Vector3(...nedToThree([-0.35, 0.25, -1])).normalize();
  private readonly n = new THREE.Vector3();
  private readonly v = new THREE.Vector3();
  private readonly hv = new THREE.Vector3();

  constructor(waves: Waves | null, private readonly opts: SeaOptions = DEFAULT_SEA) {
    this.group.name = "sea";
    const n = opts.segments + 1;
    this.patch = waves ? new WavePatch(compileWaves(waves), n * n) : null;
    this.restNow = new Float64Array(n * n * 2);
    this.displacement = new Float64Array(n * n * 3);
    const half = (opts.segments * opts.cell) / 2;
    this.rest = new Float32Array(n * n * 2);
    this.taper = new Float32Array(n * n);
    this.colors = new Float32Array(n * n * 3);
    const positions = new Float32Array(n * n * 3);
    const index: number[] = [];
    for (let r = 0; r < n; r++) {
      for (let c = 0; c < n; c++) {
        const k = r * n + c;
        const north = -half + r * opts.cell;
        const east = -half + c * opts.cell;
        this.rest[2 * k] = north;
        this.rest[2 * k + 1] = east;
        // 1 inside, falling smoothly to 0 over the outer fifth: the flat sea starts there
        const edge = Math.max(Math.abs(north), Math.abs(east)) / half;
        const f = Math.min(1, Math.max(0, (1 - edge) / 0.2));
        this.taper[k] = f * f * (3 - 2 * f);
        if (r < n - 1 && c < n - 1) index.push(k, k + 1, k + n, k + 1, k + n + 1, k + n);
      }
    }
    this.geometry = new THREE.BufferGeometry();
    this.geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3).setUsage(THREE.DynamicDrawUsage));
    this.geometry.setAttribute("color", new THREE.BufferAttribute(this.colors, 3).setUsage(THREE.DynamicDrawUsage));
    this.geometry.setIndex(index);
    this.material = new THREE.MeshBasicMaterial({
      vertexColors: true,
      transparent: true,
      opacity: 0.85,
      side: THREE.DoubleSide,
      depthWrite: false,
    });
    const patch = new THREE.Mesh(this.geometry, this.material);
    patch.frustumCulled = false;
    patch.renderOrder = 2;
    this.group.add(patch);

    // The flat sea around the patch: a big square with a square hole the patch fills.
    const outer = 6000;
    const shape = new THREE.Shape();
    shape.moveTo(-outer, -outer).lineTo(outer, -outer).lineTo(outer, outer).lineTo(-outer, outer).lineTo(-outer, -outer);
    const hole = new THREE.Path();
    hole.moveTo(-half, -half).lineTo(-half, half).lineTo(half, half).lineTo(half, -half).lineTo(-half, -half);
    shape.holes.push(hole);
    const flat = new THREE.ShapeGeometry(shape);
    // ShapeGeometry lies in its own x-y plane; stand it on the mean surface (three y = 0)
    flat.rotateX(-Math.PI / 2);
    // the flat sea has the colour the patch's shading gives a level surface, so no seam shows
    ABOVE_FAR.copy(ABOVE).multiplyScalar(0.55 + 0.45 * Math.max(0, this.sun.y));
    this.farMaterial = new THREE.MeshBasicMaterial({ color: ABOVE_FAR, side: THREE.DoubleSide });
    this.farSea = new THREE.Mesh(flat, this.farMaterial);
    this.farSea.renderOrder = 2;
    this.group.add(this.farSea);
    this.update(0, 0, 0, new THREE.Vector3(0, 10, 0));
  }

  /** Under water the flat sea beyond the patch lies past the fog's reach (the patch is
   * 144 m across, fog is opaque by ~90–130 m): skip drawing it, it would cost the whole upper
   * half of the screen for nothing. */
  setUnderwater(under: boolean): void {
    this.farSea.visible = !under;
    // seen from above the water is opaque (the seabed is not drawn then): no blending
    this.material.transparent = under;
    this.material.depthWrite = !under;
  }

  /** Move the patch under (north, east), snapped to whole cells so the water does not slide,
   * set it to time t (s) and shade it for a camera at the three.js position eye. */
  update(t: number, north: number, east: number, eye: THREE.Vector3): void {
    const cell = this.opts.cell;
    const cn = Math.round(north / cell) * cell;
    const ce = Math.round(east / cell) * cell;
    const pos = this.geometry.getAttribute("position") as THREE.BufferAttribute;
    const arr = pos.array as Float32Array;
    const count = this.taper.length;
    if (!this.centre || this.centre[0] !== cn || this.centre[1] !== ce) {
      this.centre = [cn, ce];
      for (let k = 0; k < count; k++) {
        this.restNow[2 * k] = cn + this.rest[2 * k];
        this.restNow[2 * k + 1] = ce + this.rest[2 * k + 1];
      }
      this.patch?.setRest(this.restNow);
    }
    const d = this.displacement;
    if (this.patch) this.patch.displace(t, d);
    for (let k = 0; k < count; k++) {
      // the rim is tapered to the flat sea; inside it the point is surface_point's
      const f = this.taper[k];
      nedToThreeInto(this.restNow[2 * k] + d[3 * k] * f, this.restNow[2 * k + 1] + d[3 * k + 1] * f, d[3 * k + 2] * f, arr, 3 * k);
    }
    pos.needsUpdate = true;
    this.geometry.computeVertexNormals();
    this.shade(arr, eye);
    const c = nedToThree([cn, ce, 0]);
    this.farSea.position.set(c[0], 0, c[2]);
  }

  private shade(arr: Float32Array, eye: THREE.Vector3): void {
    const normals = this.geometry.getAttribute("normal") as THREE.BufferAttribute;
    const under = eye.y < 0;
    const colors = this.colors;
    const n = this.n;
    const v = this.v;
    const hv = this.hv;
    for (let k = 0; k < this.taper.length; k++) {
      n.fromBufferAttribute(normals, k);
      if (n.y < 0) n.negate();
      v.set(eye.x - arr[3 * k], eye.y - arr[3 * k + 1], eye.z - arr[3 * k + 2]).normalize();
      let r: number;
      let g: number;
      let b: number;
      if (under) {
        // from below: bright where the surface faces the eye (Snell's window), dim at grazing
        const facing = Math.max(0, -v.dot(n));
        const w = Math.min(1, facing * 1.4);
        r = BELOW_FAR.r + (BELOW.r - BELOW_FAR.r) * w;
        g = BELOW_FAR.g + (BELOW.g - BELOW_FAR.g) * w;
        b = BELOW_FAR.b + (BELOW.b - BELOW_FAR.b) * w;
      } else {
        const diffuse = 0.55 + 0.45 * Math.max(0, n.dot(this.sun));
        hv.copy(v).add(this.sun).normalize();
        const spec = Math.pow(Math.max(0, n.dot(hv)), 60) * 0.8;
        r = ABOVE.r * diffuse + SPECULAR.r * spec;
        g = ABOVE.g * diffuse + SPECULAR.g * spec;
        b = ABOVE.b * diffuse + SPECULAR.b * spec;
      }
      colors[3 * k] = r;
      colors[3 * k + 1] = g;
      colors[3 * k + 2] = b;
    }
    (this.geometry.getAttribute("color") as THREE.BufferAttribute).needsUpdate = true;
    this.farMaterial.color.copy(under ? BELOW_FAR : ABOVE_FAR);
  }
}
