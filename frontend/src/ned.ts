// The one place where the twin's NED/FRD frames meet three.js's Y-up frame.
//
// World: three.x = east, three.y = up = -down, three.z = south = -north.
// Body:  the same permutation maps FRD onto the model's local axes, so a model is built with
//        its nose along local -Z (three.js's "forward"), starboard along +X and up along +Y.
//
// The permutation P (rows: three x, y, z of NED n, e, d) is
//     [ 0  1  0 ]
//     [ 0  0 -1 ]
//     [-1  0  0 ]
// with det P = +1, a proper rotation: an attitude R (body FRD -> world NED) becomes
// P R P^T, i.e. the same rotation angle about the axis P·a. A quaternion therefore keeps its
// scalar part and has its vector part permuted like any vector.

export type Vec3 = [number, number, number];
/** three.js quaternion order: x, y, z, w. */
export type Quat = [number, number, number, number];

/** NED (or FRD) vector -> three.js world (or model-local) vector. */
export function nedToThree(v: readonly [number, number, number]): Vec3 {
  return [v[1], -v[2], -v[0]];
}

/** three.js vector -> NED; the inverse of {@link nedToThree}. */
export function threeToNed(v: readonly [number, number, number]): Vec3 {
  return [-v[2], v[0], -v[1]];
}

/** NED quaternion (w, x, y, z: body FRD -> world NED) of the ZYX Euler angles
 * (roll phi, pitch theta, heading psi), as Fossen defines them. */
export function eulerToNedQuaternion(phi: number, theta: number, psi: number): [number, number, number, number] {
  const cr = Math.cos(phi / 2);
  const sr = Math.sin(phi / 2);
  const cp = Math.cos(theta / 2);
  const sp = Math.sin(theta / 2);
  const cy = Math.cos(psi / 2);
  const sy = Math.sin(psi / 2);
  return [
    cy * cp * cr + sy * sp * sr,
    cy * cp * sr - sy * sp * cr,
    cy * sp * cr + sy * cp * sr,
    sy * cp * cr - cy * sp * sr,
  ];
}

/** three.js quaternion (x, y, z, w) of the attitude (phi, theta, psi) in rad, for a model whose
 * local axes are FRD mapped by {@link nedToThree}. */
export function attitudeToThree(attitude: readonly [number, number, number]): Quat {
  const [w, x, y, z] = eulerToNedQuaternion(attitude[0], attitude[1], attitude[2]);
  const [tx, ty, tz] = nedToThree([x, y, z]);
  return [tx, ty, tz, w];
}

/** Rotate a vector by a three.js-order quaternion (used by tests and camera helpers that must
 * not depend on three.js). */
export function rotate(q: Quat, v: readonly [number, number, number]): Vec3 {
  const [qx, qy, qz, qw] = q;
  // t = 2 q_vec × v; v' = v + w t + q_vec × t
  const tx = 2 * (qy * v[2] - qz * v[1]);
  const ty = 2 * (qz * v[0] - qx * v[2]);
  const tz = 2 * (qx * v[1] - qy * v[0]);
  return [
    v[0] + qw * tx + (qy * tz - qz * ty),
    v[1] + qw * ty + (qz * tx - qx * tz),
    v[2] + qw * tz + (qx * ty - qy * tx),
  ];
}

/** Unit vector of the direction heading psi (clockwise from north), pitch theta (nose up),
 * in three.js world axes. */
export function headingPitchToThree(psi: number, theta: number): Vec3 {
  const c = Math.cos(theta);
  return nedToThree([c * Math.cos(psi), c * Math.sin(psi), -Math.sin(theta)]);
}

/** three.js quaternion of a rotation by angle (rad, right-handed) about an FRD body axis, for
 * parts that move on the body: fins about their posts, the propeller about the body x axis. */
export function frdAxisAngleToThree(axis: readonly [number, number, number], angle: number): Quat {
  const [x, y, z] = nedToThree(axis);
  const norm = Math.hypot(x, y, z) || 1;
  const s = Math.sin(angle / 2) / norm;
  return [x * s, y * s, z * s, Math.cos(angle / 2)];
}

/** {@link nedToThree} into a typed array at offset (3 floats): for meshes rebuilt each frame,
 * where allocating a tuple per vertex would feed the garbage collector. */
export function nedToThreeInto(n: number, e: number, d: number, out: Float32Array, offset: number): void {
  out[offset] = e;
  out[offset + 1] = -d;
  out[offset + 2] = -n;
}
