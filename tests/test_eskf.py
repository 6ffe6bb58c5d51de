"""INS + DVL + depth in the error-state filter, on the docking run's true trajectory."""

import math

import numpy as np
import pytest

from uuvtwin.core.geodesy import DEFAULT_ORIGIN
from uuvtwin.core.navigation.eskf import (
    FilterSettings,
    fuse_body_velocity,
    fuse_depth,
    initial_covariance,
    nav_filter,
    new_workspace,
    predict,
)
from uuvtwin.core.scenarios.presets import preset
from uuvtwin.core.scenarios.run import simulate
from uuvtwin.core.sensors import depth as depth_sensor
from uuvtwin.core.sensors import dvl as dvl_sensor
from uuvtwin.core.sensors.imu import (
    SIZE,
    ImuSettings,
    compile_imu,
    imu_bias_init,
    imu_interval_truth,
    imu_measure,
)
from uuvtwin.core.sensors.ins import ins_init_from_truth, ins_ned


@pytest.fixture(scope="module")
def run():
    scenario = preset("docking")
    scenario.navigation.enabled = False  # the true trajectory of issue 2's autopilot
    return simulate(scenario, 1)


def test_ins_with_dvl_aiding_drifts_less_than_one_percent_of_distance(run):
    trace, seabed = run.trace, run.seabed
    dt = 0.02
    origin = DEFAULT_ORIGIN
    rng = np.random.default_rng(11)
    imu_settings = ImuSettings()
    imu = compile_imu(imu_settings)
    dvl = dvl_sensor.compile_dvl(dvl_sensor.DvlSettings(mount_position=(0.0, 0.0, 0.0)))
    depth = depth_sensor.compile_depth(depth_sensor.DepthSettings())
    settings = FilterSettings()
    nf = nav_filter(settings, imu_settings, origin)
    P = initial_covariance(settings, imu_settings)
    w = new_workspace()
    eta, nu = trace.eta, trace.nu
    nu_dot = np.gradient(nu, dt, axis=0)
    start = 500  # 10 s in, the vehicle under way and submerged
    ins = ins_init_from_truth(origin, eta[start], nu[start])
    bias_true = imu_bias_init(imu, rng)
    bias_est = np.zeros(6)
    imu_msg = np.zeros(SIZE)
    dvl_msg = np.zeros(dvl_sensor.SIZE)
    depth_msg = np.zeros(depth_sensor.SIZE)
    errors = []
    for k in range(start, len(trace.t) - 1):
        truth = imu_interval_truth(
            origin, eta[k], nu[k], nu_dot[k], eta[k + 1], nu[k + 1], nu_dot[k + 1], dt
        )
        imu_measure(trace.t[k + 1], truth, imu, bias_true, rng, imu_msg)
        predict(nf, ins, bias_est, P, imu_msg[2:5].copy(), imu_msg[5:8].copy(), dt, w)
        if (k + 1) % 5 == 0:
            dvl_sensor.dvl_measure(trace.t[k + 1], eta[k + 1], nu[k + 1], seabed, dvl, rng, dvl_msg)
            if dvl_msg[dvl_sensor.VALID]:
                fuse_body_velocity(nf, ins, bias_est, P, dvl_msg[dvl_sensor.VELOCITY].copy(), w)
            depth_sensor.depth_measure(trace.t[k + 1], eta[k + 1, 2], depth, rng, depth_msg)
            if depth_msg[depth_sensor.VALID]:
                fuse_depth(nf, ins, bias_est, P, depth_msg[depth_sensor.DEPTH], w)
        if (k + 1) % 50 == 0:
            errors.append(np.subtract(ins_ned(ins, origin), eta[k + 1, :3]))
    errors = np.array(errors)
    travelled = np.sum(np.linalg.norm(np.diff(eta[start:, :3], axis=0), axis=1))
    horizontal = np.linalg.norm(errors[:, :2], axis=1)
    print(  # pytest -s shows the figures: 1412 m, 0.91 m max (0.06 %), seed 11
        f"travelled {travelled:.0f} m, max horizontal error {horizontal.max():.2f} m, "
        f"vertical {np.abs(errors[:, 2]).max():.3f} m, sigma {math.sqrt(P[0, 0] + P[1, 1]):.2f} m"
    )
    assert travelled > 1300.0
    assert horizontal.max() < 0.01 * travelled, (horizontal.max(), travelled)
    assert np.abs(errors[:, 2]).max() < 0.5  # the depth sensor holds the vertical
    # the filter's own 1-sigma horizontal position agrees in size with the error it makes
    sigma = math.sqrt(P[0, 0] + P[1, 1])
    assert 0.1 * horizontal[-1] < sigma < 10 * max(horizontal[-1], 0.1)
