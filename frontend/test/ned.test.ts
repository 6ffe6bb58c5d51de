import { describe, expect, it } from "vitest";
import * as THREE from "three";
import { attitudeToThree, frdAxisAngleToThree, headingPitchToThree, nedToThree, rotate, threeToNed } from "../src/ned";

const deg = Math.PI / 180;
/** Nose (FRD +x) of a model in its three.js local axes. */
const NOSE = nedToThree([1, 0, 0]);
const STARBOARD = nedToThree([0, 1, 0]);
const KEEL = nedToThree([0, 0, 1]);

function close(a: readonly number[], b: readonly number[], eps = 1e-12) {
  a.forEach((v, i) => expect(v).toBeCloseTo(b[i], -Math.log10(eps)));
}

describe("NED -> three.js", () => {
  it("maps north to -z, east to +x, down to -y", () => {
    expect(nedToThree([1, 0, 0])).toEqual([0, -0, -1]);
    expect(nedToThree([0, 1, 0])).toEqual([1, -0, -0]);
    expect(nedToThree([0, 0, 1])).toEqual([0, -1, -0]);
    expect(nedToThree([1000, 1000, 25])).toEqual([1000, -25, -1000]);
  });

  it("is a proper rotation (right-handed to right-handed) and invertible", () => {
    const x = new THREE.Vector3(...nedToThree([1, 0, 0]));
    const y = new THREE.Vector3(...nedToThree([0, 1, 0]));
    const z = new THREE.Vector3(...nedToThree([0, 0, 1]));
    // north × east = down in NED; the image must keep the cross product
    close(x.clone().cross(y).toArray(), z.toArray());
    for (const v of [[1, 2, 3], [-4.5, 0.25, 1e3]] as Array<[number, number, number]>) close(threeToNed(nedToThree(v)), v);
  });

  it("level, heading north: the nose points to -z (north), the keel down", () => {
    const q = attitudeToThree([0, 0, 0]);
    close(rotate(q, NOSE), [0, 0, -1]);
    close(rotate(q, KEEL), [0, -1, 0]);
  });

  it("heading 90° (east): the nose points to +x", () => {
    close(rotate(attitudeToThree([0, 0, 90 * deg]), NOSE), [1, 0, 0]);
  });

  it("heading 45°: the nose points north-east, the dock's axis in the docking preset", () => {
    const s = Math.SQRT1_2;
    close(rotate(attitudeToThree([0, 0, 45 * deg]), NOSE), [s, 0, -s]);
  });

  it("pitch +30° (nose up) at heading 0 lifts the nose: three y = sin 30°", () => {
    close(rotate(attitudeToThree([0, 30 * deg, 0]), NOSE), [0, 0.5, -Math.cos(30 * deg)]);
  });

  it("roll +20° (starboard down) drops the starboard side: three y = -sin 20°", () => {
    close(rotate(attitudeToThree([20 * deg, 0, 0]), STARBOARD), [Math.cos(20 * deg), -Math.sin(20 * deg), 0]);
  });

  it("Euler ZYX order: heading 90° then pitch 30° points east and up", () => {
    close(rotate(attitudeToThree([0, 30 * deg, 90 * deg]), NOSE), [Math.cos(30 * deg), 0.5, 0]);
  });

  it("agrees with three.js's own quaternion maths and the heading/pitch helper", () => {
    const att: [number, number, number] = [0.3, -0.2, 2.5];
    const q = new THREE.Quaternion(...attitudeToThree(att));
    expect(q.length()).toBeCloseTo(1, 12);
    const nose = new THREE.Vector3(...NOSE).applyQuaternion(q);
    close(nose.toArray(), rotate(attitudeToThree(att), NOSE));
    close(nose.toArray(), headingPitchToThree(att[2], att[1]));
  });

  it("a fin turned about body y by +δ puts its trailing edge (aft) down", () => {
    const q = frdAxisAngleToThree([0, 1, 0], 10 * deg);
    const trailing = rotate(q, nedToThree([-0.04, 0, 0]));
    const [, , down] = threeToNed(trailing);
    expect(down).toBeCloseTo(0.04 * Math.sin(10 * deg), 12);
  });

  it("the rudder turned about body z by +δ puts its trailing edge to port", () => {
    const trailing = rotate(frdAxisAngleToThree([0, 0, 1], 10 * deg), nedToThree([-0.04, 0, 0]));
    const [, starboard] = threeToNed(trailing);
    expect(starboard).toBeCloseTo(-0.04 * Math.sin(10 * deg), 12);
  });
});
