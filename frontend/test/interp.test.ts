import { describe, expect, it } from "vitest";
import type { Frame } from "../src/protocol";
import { FrameBuffer, interpolate, lerpPose } from "../src/interp";
import { FRAME } from "./fixtures/frame";

function at(t: number, north: number, psi = 0): Frame {
  return { ...FRAME, t, truth: { position: [north, 0, 10], attitude: [0, 0, psi] }, estimate: null };
}

describe("interpolation between frames", () => {
  it("is linear in position and takes the short way round in angle", () => {
    const a = { position: [0, 0, 0] as [number, number, number], attitude: [0, 0, 3.1] as [number, number, number] };
    const b = { position: [2, 4, 6] as [number, number, number], attitude: [0, 0, -3.1] as [number, number, number] };
    const m = lerpPose(a, b, 0.5)!;
    expect(m.position).toEqual([1, 2, 3]);
    // from 3.1 to -3.1 rad is 0.083 rad through ±π, not 6.2 rad through 0
    expect(Math.abs(Math.abs(m.attitude[2]) - Math.PI)).toBeLessThan(1e-9);
  });

  it("clamps outside the two frames", () => {
    expect(interpolate(at(1, 10), at(2, 20), 3).truth!.position[0]).toBe(20);
    expect(interpolate(at(1, 10), at(2, 20), 0).truth!.position[0]).toBe(10);
    expect(interpolate(at(1, 10), at(2, 20), 1.25).truth!.position[0]).toBeCloseTo(12.5, 12);
  });
});

describe("the render clock", () => {
  it("runs smoothly behind a 20 Hz stream at speed 1", () => {
    const buf = new FrameBuffer(20);
    buf.rate = 1;
    let wall = 0;
    let t = 0;
    const drawn: number[] = [];
    for (let k = 0; k < 120; k++) {
      // frames every 50 ms, rendering every 1/60 s
      wall += 1 / 60;
      while (t <= wall + 1e-9) {
        buf.push(at(t, t * 1.5), t);
        t += 0.05;
      }
      drawn.push(buf.advance(1 / 60)!.t);
    }
    const steps = drawn.slice(60).map((v, i, arr) => (i ? v - arr[i - 1] : 1 / 60)).slice(1);
    // every render step advances by about one 60th of a second: no stutter, no stalls
    for (const s of steps) expect(s).toBeGreaterThan(0.6 / 60);
    for (const s of steps) expect(s).toBeLessThan(1.5 / 60);
    // and stays within two frame intervals of the newest frame
    expect(buf.latest!.t - drawn[drawn.length - 1]).toBeLessThan(0.1);
  });

  it("shows the newest frame at once while paused (a seek's frame)", () => {
    const buf = new FrameBuffer(20);
    buf.rate = 0;
    buf.push(at(0, 0), 0);
    buf.advance(0.016);
    buf.push(at(570, 855), 10);
    const s = buf.advance(0.016)!;
    expect(s.t).toBe(570);
    expect(s.truth!.position[0]).toBe(855);
  });

  it("starts over when time jumps back (seek, restart)", () => {
    const buf = new FrameBuffer(20);
    buf.rate = 1;
    for (let k = 0; k <= 20; k++) buf.push(at(100 + k * 0.05, k), k * 0.05);
    buf.advance(0.1);
    buf.push(at(5, -1), 1.1);
    const s = buf.advance(0.016)!;
    expect(s.t).toBe(5);
    expect(buf.latest!.t).toBe(5);
  });

  it("follows a stream at 100× whose frames are 5 s of simulated time apart", () => {
    const buf = new FrameBuffer(20);
    buf.rate = 100;
    let wall = 0;
    let t = 0;
    let prev = -1;
    for (let k = 0; k < 300; k++) {
      wall += 1 / 60;
      while (t / 100 <= wall + 1e-9) {
        buf.push(at(t, t), t / 100);
        t += 5;
      }
      const s = buf.advance(1 / 60)!;
      expect(s.t).toBeGreaterThanOrEqual(prev);
      prev = s.t;
    }
    expect(buf.latest!.t - prev).toBeLessThan(10);
  });
});
