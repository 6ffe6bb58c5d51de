// The docking station: entry funnel, capture tube, a frame around them and the green guide
// light on the axis. Built in the dock's own FRD-like frame (x along the axis, into the
// dock) and placed at the swaying pose that every frame carries.

import * as THREE from "three";
import type { DockGeometry, Pose } from "../protocol";
import { attitudeToThree, nedToThree, type Vec3 } from "../ned";
import { mergeGeometries } from "three/examples/jsm/utils/BufferGeometryUtils.js";
import { hullGeometry } from "./vehicle";

const TUBE_RADIUS = 0.16;
const FUNNEL_LENGTH = 0.8;
const TUBE_LENGTH = 1.9;

/** A round bar from one dock-frame point to another, as geometry placed in the dock frame
 * (all bars are merged into one mesh: one draw call instead of twenty). */
function bar(from: Vec3, to: Vec3, radius: number): THREE.BufferGeometry {
  const a = new THREE.Vector3(...nedToThree(from));
  const b = new THREE.Vector3(...nedToThree(to));
  const g = new THREE.CylinderGeometry(radius, radius, a.distanceTo(b), 6, 1, true);
  // CylinderGeometry stands along its local +Y: turn that onto the bar, then move it there
  const q = new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 1, 0), b.clone().sub(a).normalize());
  g.applyQuaternion(q);
  const mid = a.add(b).multiplyScalar(0.5);
  g.translate(mid.x, mid.y, mid.z);
  return g;
}

/** A radial glow drawn once into a small canvas: no image file, nothing fetched. */
function glowTexture(): THREE.Texture {
  const size = 64;
  const canvas = document.createElement("canvas");
  canvas.width = canvas.height = size;
  const ctx = canvas.getContext("2d");
  if (ctx) {
    const g = ctx.createRadialGradient(size / 2, size / 2, 0, size / 2, size / 2, size / 2);
    g.addColorStop(0, "rgba(220,255,220,1)");
    g.addColorStop(0.25, "rgba(90,255,120,0.8)");
    g.addColorStop(1, "rgba(0,255,60,0)");
    ctx.fillStyle = g;
    ctx.fillRect(0, 0, size, size);
  }
  const tex = new THREE.CanvasTexture(canvas);
  tex.colorSpace = THREE.SRGBColorSpace;
  return tex;
}

export class DockModel {
  readonly group = new THREE.Group();
  private readonly glow: THREE.Sprite;
  private readonly beam: THREE.Mesh;
  private readonly lamp: THREE.MeshBasicMaterial;
  /** three.js world position of the light, for distances and the dock camera */
  readonly lightWorld = new THREE.Vector3();

  constructor(readonly geometry: DockGeometry) {
    const metal = new THREE.MeshPhongMaterial({ color: 0x9aa4ad, shininess: 50, side: THREE.DoubleSide });
    const frameMat = new THREE.MeshPhongMaterial({ color: 0xd8541e, shininess: 20 });
    const R = geometry.funnel_radius;

    // funnel and tube share the lathe the hull uses: a profile (x, r) about the axis
    const funnel = new THREE.Mesh(
      hullGeometry(
        [
          [0, R],
          [FUNNEL_LENGTH * 0.5, R * 0.45 + TUBE_RADIUS * 0.55],
          [FUNNEL_LENGTH, TUBE_RADIUS],
          [FUNNEL_LENGTH + TUBE_LENGTH, TUBE_RADIUS],
        ],
        24,
      ),
      metal,
    );
    this.group.add(funnel);

    // the frame: a cage around funnel and tube, with skids below
    const h = R + 0.15;
    const x0 = -0.05;
    const x1 = FUNNEL_LENGTH + TUBE_LENGTH + 0.1;
    const corners: Array<[number, number]> = [
      [-h, -h],
      [h, -h],
      [h, h],
      [-h, h],
    ];
    const bars: THREE.BufferGeometry[] = [];
    for (const [y, z] of corners) bars.push(bar([x0, y, z], [x1, y, z], 0.025));
    for (const x of [x0, x1]) {
      for (let k = 0; k < 4; k++) {
        const [y1, z1] = corners[k];
        const [y2, z2] = corners[(k + 1) % 4];
        bars.push(bar([x, y1, z1], [x, y2, z2], 0.025));
      }
    }
    for (const y of [-h, h]) {
      for (const x of [x0, x1]) bars.push(bar([x, y, h], [x, y, h + 0.6], 0.03));
      bars.push(bar([x0 - 0.3, y, h + 0.6], [x1 + 0.3, y, h + 0.6], 0.04));
    }
    this.group.add(new THREE.Mesh(mergeGeometries(bars), frameMat));

    // the green light on the axis, its lamp, glow and beam out of the mouth
    const at = nedToThree([geometry.light_offset, 0, 0]);
    this.lamp = new THREE.MeshBasicMaterial({ color: 0x66ff88 });
    const lampMesh = new THREE.Mesh(new THREE.SphereGeometry(0.06, 10, 8), this.lamp);
    lampMesh.position.set(...at);
    this.group.add(lampMesh);
    this.glow = new THREE.Sprite(
      new THREE.SpriteMaterial({ map: glowTexture(), color: 0x88ff99, transparent: true, depthWrite: false, blending: THREE.AdditiveBlending }),
    );
    this.glow.position.set(...at);
    this.group.add(this.glow);
    const beamLength = 30;
    // the cone is built along the dock's axis, apex at the lamp, opening out of the mouth
    const cone = hullGeometry(
      [
        [geometry.light_offset, 0.02],
        [geometry.light_offset - beamLength, beamLength * Math.tan(0.26)],
      ],
      16,
    );
    this.beam = new THREE.Mesh(
      cone,
      // one side only: from inside the cone the beam is not drawn, which spares the
      // software renderer a screen of additive blending in the dock camera
      new THREE.MeshBasicMaterial({ color: 0x33ff66, transparent: true, opacity: 0.06, depthWrite: false, side: THREE.FrontSide, blending: THREE.AdditiveBlending }),
    );
    this.group.add(this.beam);
    this.group.name = "dock";
    this.setPose(geometry.pose);
  }

  setPose(pose: Pose): void {
    this.group.position.set(...nedToThree(pose.position));
    this.group.quaternion.set(...attitudeToThree(pose.attitude));
    this.group.updateMatrixWorld();
    this.glow.getWorldPosition(this.lightWorld);
  }

  /** Brighter as the vehicle nears: distance in m from the vehicle to the light. */
  setProximity(distance: number): void {
    const d = Math.max(distance, 1);
    const closeness = Math.min(1, 30 / d);
    this.glow.scale.setScalar(0.8 + 2.5 * closeness);
    (this.glow.material as THREE.SpriteMaterial).opacity = 0.35 + 0.65 * closeness;
    (this.beam.material as THREE.MeshBasicMaterial).opacity = 0.03 + 0.09 * closeness;
    this.lamp.color.setRGB(0.4 + 0.6 * closeness, 1, 0.5 + 0.4 * closeness);
  }
}
