"""The compiled readout: every channel equals the simulator's named accessors bit for bit, and
its numpy twins (pairwise sum, interp, max) equal numpy's on adversarial inputs."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from irw_gym.physics import readout as R
from irw_gym.physics.scenario import Scenario
from irw_gym.physics.simulator import Simulator

PREVIEW = np.array([5.0, 10.0, 20.0])


def _numpy_dot_is_an_fma_chain() -> bool:
    """Whether numpy's BLAS computes a 3-vector dot as fma(a2, b2, fma(a1, b1, a0 b0)) (OpenBLAS
    on AVX2): probed on vectors where fused and unfused rounding differ."""
    rng = np.random.default_rng(0)
    for _ in range(2000):
        a, b = rng.standard_normal(3) * 1e3, rng.standard_normal(3)
        fused = float(R.dot3_fma(*a, *b))
        plain = float((a[0] * b[0] + a[1] * b[1]) + a[2] * b[2])
        if fused != plain:
            return float(a @ b) == fused
    return True


def _reference(sim: Simulator) -> dict[str, np.ndarray]:
    """Every channel from the simulator's accessors (what the env read before the readout)."""
    L = sim.layout
    irw = np.array(L.irw_wheelsets)
    w = sim.wheel_quantities()
    s = sim.wheelset_s()
    cs = 0.5 * (s[[c.front_wheelset for c in L.couplings]] + s[[c.rear_wheelset for c in L.couplings]])
    return {
        "s": s, "attack_angle": sim.attack_angles(), "lateral": sim.lateral_displacements(),
        "lateral_velocity": sim.lateral_velocities(), "yaw_relative": sim.yaw_relative(), "speed": [sim.speed()],
        "Q": w["Q_N"], "Y": w["Y_N"], "Y_over_Q": w["Y_over_Q"], "wear": w["wear_number_N"],
        "flange": w["flange_contact"], "irw_lateral": sim.lateral_displacements()[irw],
        "irw_wear": w["wear_number_N"][irw].sum(axis=1), "irw_Y_over_Q": w["Y_over_Q"][irw],
        "irw_flange": (w["flange_contact"][irw] > 0).astype(float),
        "coupling_yaw": sim.coupling_relative_yaw(), "coupling_yaw_rate": sim.coupling_relative_yaw_rate(),
        "coupling_torque": sim.coupling_torque(), "actuator_torque": sim.actuator_torque(),
        "frame_car_yaw": sim.frame_car_relative_yaw(), "frame_yaw_rate": sim.frame_yaw_rates(),
        "frame_lateral_acceleration": sim.frame_lateral_accelerations(),
        "wheel_speed_difference": sim.irw_wheel_speed_difference(),
        "coupling_curvature": sim.track.curvature(cs), "coupling_cant": sim.track.cant(cs),
        "preview_curvature": sim.track.curvature(cs[0] + PREVIEW),
        "max_Y_over_Q": [np.max(w["Y_over_Q"])], "max_abs_lateral": [np.max(np.abs(sim.lateral_displacements()))],
    }


BLAS_CHANNELS = ("frame_car_yaw", "frame_lateral_acceleration")  # numpy hands these dot products to its BLAS


@pytest.mark.parametrize("vehicle, scenario", [
    ("three_car", Scenario(track="curve", radius_m=150.0, speed_kmh=45.0, cant_mm=40.0, tangent_m=36.0,
                           transition_m=10.0, curve_m=20.0, irregularity="fra-4", seed=3)),
    ("five_car", Scenario(track="s-curve", radius_m=200.0, speed_kmh=30.0, tangent_m=60.0, transition_m=8.0,
                          curve_m=10.0, initial_offset_m=0.004)),
])
def test_channels_are_the_accessors_bit_for_bit(vehicle, scenario):
    sim = Simulator.from_scenario(scenario, coupling="coupled", vehicle=vehicle)
    ro = R.StateReadout(sim, PREVIEW)
    assert set(ro.slices) == {name for name, _ in R.CHANNELS}
    fused = _numpy_dot_is_an_fma_chain()
    rng = np.random.default_rng(1)
    n_c = len(sim.coupling_names)
    checked = 0
    for k in range(150):
        sim.set_command(rng.uniform(-8e3, 8e3, n_c))
        if not sim.step(20) or sim.done:
            break
        q = ro.read()
        for name, want in _reference(sim).items():
            want = np.asarray(want, dtype=np.float64).ravel()
            got = q[ro.slices[name]]
            if name in BLAS_CHANNELS and not fused:
                # another BLAS kernel (OpenBLAS picks one per processor: on AMD Zen its 3-vector
                # dot is not the FMA chain) rounds each dot differently; the lateral acceleration
                # sums several of them: within a few ulp of the terms (O(1) rad, O(10) m/s^2),
                # not of a result that cancels to near zero
                np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-13)
            else:
                assert got.tobytes() == want.tobytes(), (k, name, got, want)
            checked += 1
    assert k >= 100 and checked > 2000
    assert np.any(q[ro.slices["flange"]] > 0) or vehicle == "five_car"  # flange contact in the curve case


def test_fma_chain_is_numpys_blas_dot_here():
    """On this kind of machine (OpenBLAS, AVX2) numpy's dot is the fused chain: the readout
    reproduces numpy's sensors exactly; the probe must find the two roundings differ."""
    rng = np.random.default_rng(0)
    differ = 0
    for _ in range(2000):
        a, b = rng.standard_normal(3) * 1e3, rng.standard_normal(3)
        differ += float(R.dot3_fma(*a, *b)) != float((a[0] * b[0] + a[1] * b[1]) + a[2] * b[2])
    assert differ > 100  # the fused chain is not the plain sum


def test_pickled_readout_reads_the_new_simulator():
    sim = Simulator.from_scenario(Scenario(track="tangent", tangent_m=60.0, initial_offset_m=0.003), coupling="coupled")
    ro = R.StateReadout(sim, PREVIEW)
    sim.step(40)
    sim2, ro2 = pickle.loads(pickle.dumps((sim, ro)))
    sim2.step(40)
    assert ro2.read()[ro2.slices["s"]].tobytes() == sim2.wheelset_s().tobytes()
    assert not np.array_equal(ro2.read(), ro.read())  # the original did not move


@pytest.mark.parametrize("n", [0, 1, 2, 3, 7, 8, 9, 15, 16, 17, 33, 64, 127, 128])
def test_np_sum_is_numpys_add_reduce(n):
    rng = np.random.default_rng(n)
    for trial in range(400):
        a = rng.standard_normal(n) * 10.0 ** rng.integers(-12, 12, n)
        if trial % 5 == 0:
            a[rng.random(n) < 0.5] = -0.0  # signed zeros
        if trial % 7 == 0 and n:
            a[rng.integers(n)] = rng.choice([np.inf, -np.inf, np.nan])
        want = np.add.reduce(a)
        got = R.np_sum(np.concatenate([[3.0], a]), 1, n)  # an offset start
        assert np.float64(got).tobytes() == np.float64(want).tobytes(), (a, got, want)
    assert np.float64(R.np_sum(np.full(n, -0.0), 0, n)).tobytes() == np.float64(np.sum(np.full(n, -0.0))).tobytes()


def test_np_sum_refuses_what_it_does_not_reproduce():
    with pytest.raises(ValueError, match="128"):
        R.np_sum(np.ones(129), 0, 129)


def test_interp_is_numpys():
    grid = np.linspace(0.0, 10.0, 101)
    rng = np.random.default_rng(2)
    fp = rng.standard_normal(101)
    fp[50] = np.inf
    fp[60] = fp[61] = -np.inf
    xs = np.concatenate([rng.uniform(-1.0, 11.0, 3000), grid, [-np.inf, np.inf, np.nan, 0.0, 10.0, 4.95, 6.05]])
    for x in xs:
        want = np.interp(x, grid, fp)
        got = R.interp(float(x), grid, fp)
        assert np.float64(got).tobytes() == np.float64(want).tobytes(), (x, got, want)


def test_nan_max_is_numpys_max():
    rng = np.random.default_rng(3)
    for _ in range(500):
        a = rng.standard_normal(int(rng.integers(1, 20)))
        if rng.random() < 0.3:
            a[rng.integers(a.size)] = np.nan
        for absolute in (False, True):
            want = np.max(np.abs(a)) if absolute else np.max(a)
            got = R.nan_max(a, 0, a.size, absolute)
            assert (np.isnan(got) and np.isnan(want)) or got == want
