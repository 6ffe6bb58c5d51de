// The Gerstner sea of the backend (core/environment/waves.py, surface_point; paper eqs 1-3),
// evaluated in the browser from hello.waves so the drawn water is the water the vehicle feels.
//
//   chi_ij = k_i (x0 cos beta_j + y0 sin beta_j) - omega_i t + phi_ij
//   north  = x0 - sum a_ij cos beta_j sin chi_ij
//   east   = y0 - sum a_ij sin beta_j sin chi_ij
//   down   =    - sum a_ij cos chi_ij

import type { Waves } from "./protocol";

/** The field flattened once into typed arrays: the sea mesh evaluates it for thousands of
 * vertices every frame, and nested JS arrays would cost more than the trigonometry. */
export interface WaveComponents {
  count: number;
  amplitude: Float64Array;
  wavenumber: Float64Array;
  omega: Float64Array;
  cosBeta: Float64Array;
  sinBeta: Float64Array;
  phase: Float64Array;
}

export function compileWaves(w: Waves): WaveComponents {
  const n = w.wavenumber.length;
  const m = w.direction.length;
  const count = n * m;
  const out: WaveComponents = {
    count,
    amplitude: new Float64Array(count),
    wavenumber: new Float64Array(count),
    omega: new Float64Array(count),
    cosBeta: new Float64Array(count),
    sinBeta: new Float64Array(count),
    phase: new Float64Array(count),
  };
  let c = 0;
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < m; j++) {
      out.amplitude[c] = w.amplitude[i][j];
      out.wavenumber[c] = w.wavenumber[i];
      out.omega[c] = w.omega[i];
      out.cosBeta[c] = Math.cos(w.direction[j]);
      out.sinBeta[c] = Math.sin(w.direction[j]);
      out.phase[c] = w.phase[i][j];
      c++;
    }
  }
  return out;
}

/** NED position of the surface point at rest at (x0 north, y0 east, 0) at time t, written to
 * out (returned). */
export function surfacePoint(
  waves: WaveComponents,
  x0: number,
  y0: number,
  t: number,
  out: [number, number, number] = [0, 0, 0],
): [number, number, number] {
  let n = x0;
  let e = y0;
  let d = 0;
  for (let c = 0; c < waves.count; c++) {
    const cb = waves.cosBeta[c];
    const sb = waves.sinBeta[c];
    const chi = waves.wavenumber[c] * (x0 * cb + y0 * sb) - waves.omega[c] * t + waves.phase[c];
    const a = waves.amplitude[c];
    const s = a * Math.sin(chi);
    n -= cb * s;
    e -= sb * s;
    d -= a * Math.cos(chi);
  }
  out[0] = n;
  out[1] = e;
  out[2] = d;
  return out;
}

/** Significant height 4·sqrt(sum a²/2), for the legend and for scaling the mesh's skirt. */
export function significantHeight(waves: WaveComponents): number {
  let v = 0;
  for (let c = 0; c < waves.count; c++) v += (waves.amplitude[c] * waves.amplitude[c]) / 2;
  return 4 * Math.sqrt(v);
}

/** The field at many fixed rest points, every frame: the sea mesh's inner loop.
 *
 * chi = A + B with the spatial phase A = k (x0 cos β + y0 sin β), fixed while the points
 * stay put, and the temporal phase B = −ω t + φ, shared by all points. Caching sin A, cos A
 * and taking sin B, cos B once per component turns the per-point trigonometry into the
 * angle-addition products: the same numbers as {@link surfacePoint} (to rounding) at a
 * fraction of the cost. */
export class WavePatch {
  private readonly sinA: Float64Array;
  private readonly cosA: Float64Array;
  private readonly sinB: Float64Array;
  private readonly cosB: Float64Array;

  constructor(
    private readonly waves: WaveComponents,
    readonly count: number,
  ) {
    this.sinA = new Float64Array(count * waves.count);
    this.cosA = new Float64Array(count * waves.count);
    this.sinB = new Float64Array(waves.count);
    this.cosB = new Float64Array(waves.count);
  }

  /** Rest positions (north, east) of the points, as pairs. */
  setRest(rest: ArrayLike<number>): void {
    const w = this.waves;
    for (let k = 0; k < this.count; k++) {
      const x0 = rest[2 * k];
      const y0 = rest[2 * k + 1];
      const o = k * w.count;
      for (let c = 0; c < w.count; c++) {
        const a = w.wavenumber[c] * (x0 * w.cosBeta[c] + y0 * w.sinBeta[c]);
        this.sinA[o + c] = Math.sin(a);
        this.cosA[o + c] = Math.cos(a);
      }
    }
  }

  /** NED displacement (north, east, down) of each point at time t, as triples into out. */
  displace(t: number, out: Float64Array): void {
    const w = this.waves;
    const n = w.count;
    for (let c = 0; c < n; c++) {
      const b = -w.omega[c] * t + w.phase[c];
      this.sinB[c] = Math.sin(b);
      this.cosB[c] = Math.cos(b);
    }
    for (let k = 0; k < this.count; k++) {
      const o = k * n;
      let dn = 0;
      let de = 0;
      let dd = 0;
      for (let c = 0; c < n; c++) {
        const sa = this.sinA[o + c];
        const ca = this.cosA[o + c];
        const sb = this.sinB[c];
        const cb = this.cosB[c];
        const amp = w.amplitude[c];
        const s = amp * (sa * cb + ca * sb);
        dn -= w.cosBeta[c] * s;
        de -= w.sinBeta[c] * s;
        dd -= amp * (ca * cb - sa * sb);
      }
      out[3 * k] = dn;
      out[3 * k + 1] = de;
      out[3 * k + 2] = dd;
    }
  }
}
