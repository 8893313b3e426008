"""Controllers, sensors and torque limits are values: they cannot change after construction,
a changed copy is checked again, and they (and a result holding them) pickle."""

import dataclasses
import multiprocessing
import pickle

import numpy as np
import pytest

from armlib import (AdaptivePD, AdaptiveTracking, Pendulum, PlanarArm, Sensor, Trajectory, TwoLinkArm,
                    TwoSpringImpedance, simulate)
from armlib.sim.sampled import TorqueLimit

ARM = PlanarArm([1.0, 0.8, 0.6, 0.4], [2.0, 1.5, 1.0, 0.5], [0.5, 0.4, 0.3, 0.2], [0.2, 0.1, 0.05, 0.01],
                gravity=0.0)


def values():
    arm = TwoLinkArm()
    yield "tracking", AdaptiveTracking(arm, 5.0, 10.0, 0.1), "K_D", np.diag([10.0, -10.0])
    yield "pd", AdaptivePD(arm, 5.0, 100.0, 10.0, 0.1), "K_p", np.diag([1.0, 0.0])
    pend = Pendulum(1.0, 0.2, 3.0)
    yield ("projected", AdaptiveTracking(pend, 1.0, 2.0, [5.0, 5.0, 20.0], a_hat0=[0.0, 0.0, 8.0],
                                         bounds=([0.0, 0.0, 1.0], None)), "a_hat0", np.array([0.0, 0.0, 0.5]))
    yield ("impedance", TwoSpringImpedance(ARM, [1.5, 1.0], [0.6, 0.7], 60.0, 15.0, 40.0, 10.0), "K_de",
           -np.eye(2))
    yield "sensor", Sensor(1000.0, 1e-3, 1e-2, seed=3), "rate", -1.0
    yield "limit", TorqueLimit([30.0, 5.0], 2), "tau_max", [30.0, np.nan]


def _models_pickle() -> bool:
    try:
        pickle.dumps(TwoLinkArm())
    except (pickle.PicklingError, AttributeError, TypeError):
        return False
    return True


# the models (armlib.models) make themselves picklable; until they do, what holds one cannot be
models_pickle = pytest.mark.skipif(not _models_pickle(), reason="armlib's models do not pickle")
VALUES = list(values())
IDS = [v[0] for v in VALUES]


@pytest.mark.parametrize("name, obj, field, bad", VALUES, ids=IDS)
def test_a_value_cannot_change_and_a_changed_copy_is_checked(name, obj, field, bad):
    with pytest.raises(dataclasses.FrozenInstanceError, match=rf"make a new one.*replace\(obj, {field}="):
        setattr(obj, field, bad)
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(obj, **{field: bad})
    arr = getattr(obj, field)
    if isinstance(arr, np.ndarray):
        with pytest.raises(ValueError, match="read-only"):
            arr.flat[0] = -1.0
    again = dataclasses.replace(obj)          # every field as it is: accepted, and equal
    assert np.array_equal(getattr(again, field), arr)


def test_a_gain_given_as_an_array_is_copied_not_frozen_in_place():
    K = np.diag([10.0, 10.0])
    ctrl = AdaptiveTracking(TwoLinkArm(), 5.0, K, 0.1)
    K[0, 0] = -1.0                             # the caller's array stays theirs
    assert ctrl.K_D[0, 0] == 10.0


@models_pickle
@pytest.mark.parametrize("name, obj, field, bad", VALUES, ids=IDS)
def test_a_value_pickles_to_an_equal_value(name, obj, field, bad):
    back = pickle.loads(pickle.dumps(obj))
    assert type(back) is type(obj)
    for f in dataclasses.fields(obj):
        a, b = getattr(obj, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b) and not b.flags.writeable
    if callable(obj) and name not in ("sensor", "limit"):
        q = np.full(obj.n, 0.3)
        ref = (np.zeros(obj.n),) * 3 if obj.needs_reference else None
        tau, _ = obj(0.1, q, q, obj.z0, ref)
        assert np.array_equal(tau, back(0.1, q, q, back.z0, ref)[0])


def _run(K_D):
    arm = TwoLinkArm()
    return simulate(arm, AdaptiveTracking(arm, 5.0, K_D, 0.1), 1.0, [0.0, 0.0],
                    reference=Trajectory.problem2(), n_out=51)


@models_pickle
def test_a_gain_sweep_in_a_process_pool_gives_the_bits_of_a_serial_loop():
    gains = [2.0, 5.0, 10.0, 20.0, 40.0, 60.0, 80.0, 100.0]
    serial = [_run(k) for k in gains]
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        parallel = pool.map(_run, gains)
    for a, b in zip(serial, parallel):
        assert b.loop == a.loop == "fused"
        for name in ("t", "q", "dq", "z", "tau"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.abs(serial[0].q - serial[-1].q).max() > 1e-3      # the gains do change the run


@models_pickle
def test_a_result_pickles_and_its_pieces_run_the_same_loop():
    res = _run(10.0)
    back = pickle.loads(pickle.dumps(res))
    assert np.array_equal(back.q, res.q) and np.array_equal(back.s, res.s)
    again = simulate(back.plant, back.controller, 1.0, [0.0, 0.0], reference=Trajectory.problem2(), n_out=51)
    assert np.array_equal(again.q, res.q)
