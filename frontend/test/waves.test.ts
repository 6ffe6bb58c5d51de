import { describe, expect, it } from "vitest";
import type { Waves } from "../src/protocol";
import { WavePatch, compileWaves, significantHeight, surfacePoint } from "../src/waves";

// Reference values from the backend's own kernel, produced once with
//   cd backend && uv run --frozen python -c '
//   import numpy as np, json
//   from uuvtwin.core.environment.waves import WaveSettings, wave_field, surface_point, wave_field_dict
//   f = wave_field(WaveSettings(n_frequencies=3, n_directions=2), np.random.default_rng(7))
//   print(json.dumps(wave_field_dict(f)))
//   for (x, y, t) in [(0,0,0), (10,-5,3.5), (-37.25,120.5,61.0), (1000,1000,1234.5)]:
//       print([x, y, t], surface_point(f, float(x), float(y), float(t)).tolist())'
const FIELD: Waves = {
  amplitude: [
    [0.07216878364870322, 0.07216878364870322],
    [0.07216878364870322, 0.07216878364870322],
    [0.07216878364870322, 0.07216878364870322],
  ],
  wavenumber: [0.09336914478489249, 0.15011721701845462, 0.2927010125586072],
  omega: [0.9570534521852974, 1.2135278731661008, 1.694519676250452],
  direction: [5.497787143782138, 0.7853981633974483],
  phase: [
    [3.927590651355011, 5.637360571650786],
    [4.873776931938056, 1.4150185072200883],
    [1.8860003910648933, 5.488698173149897],
  ],
};
const REFERENCE: Array<[[number, number, number], [number, number, number]]> = [
  [[0, 0, 0], [0.05466818960665288, -0.02124587300977785, -0.057619433021915176]],
  [[10, -5, 3.5], [9.933464438610867, -4.9655286980496784, 0.05162245133445209]],
  [[-37.25, 120.5, 61.0], [-37.21632005679675, 120.4485920615385, 0.10052157396201818]],
  [[1000, 1000, 1234.5], [1000.0542255475677, 1000.1616890947994, 0.13163197238485283]],
];

describe("Gerstner surface", () => {
  const waves = compileWaves(FIELD);

  it.each(REFERENCE)("matches the backend's surface_point at (x0, y0, t) = %j", ([x, y, t], expected) => {
    const p = surfacePoint(waves, x, y, t);
    // the same float64 formula; only the order of the sums differs
    p.forEach((v, i) => expect(v).toBeCloseTo(expected[i], 12));
  });

  it("has the significant height 4·sqrt(Σa²/2) of its amplitudes", () => {
    // 6 components of 0.0721688 m: Hs = 4 sqrt(6 · 0.0721688² / 2) = 0.5 m, the preset's Hs
    expect(significantHeight(waves)).toBeCloseTo(0.5, 12);
  });

  it("is flat for a field of zero amplitude (waves disabled)", () => {
    const flat = compileWaves({ amplitude: [[0]], wavenumber: [0.1], omega: [1], direction: [0], phase: [[0]] });
    const [n, e, d] = surfacePoint(flat, 3, 4, 5);
    expect([n, e, Math.abs(d)]).toEqual([3, 4, 0]);
  });

  it("the sea mesh's cached evaluation gives the backend's numbers too", () => {
    const patch = new WavePatch(waves, REFERENCE.length);
    const out = new Float64Array(3 * REFERENCE.length);
    patch.setRest(REFERENCE.flatMap(([[x, y]]) => [x, y]));
    // one time per call: evaluate each reference point at its own time
    REFERENCE.forEach(([[x, y, t], expected], k) => {
      patch.displace(t, out);
      expect(x + out[3 * k]).toBeCloseTo(expected[0], 12);
      expect(y + out[3 * k + 1]).toBeCloseTo(expected[1], 12);
      expect(out[3 * k + 2]).toBeCloseTo(expected[2], 12);
    });
  });
});
