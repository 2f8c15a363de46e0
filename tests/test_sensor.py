"""corot.Sensor: streaming updates from the previous equilibrium give the path-independent answer.

The finger is elastic, so the force at a displacement does not depend on
the path that led there: every update is checked against a cold solve from
the unloaded finger, and against force control (push) of its own forces.
"""

import numpy as np
import pytest

from corot import ModelError, Sensor, from_design, push, sense
from corot import PathControls
from geometry import FinRayDesign

LABELS = [3, 6]


@pytest.fixture(scope="module")
def model():
    return from_design(FinRayDesign())


def trajectory(n=60, peak=8e-3):
    """Press, hold, release of two contact points [m], (n, 2)."""
    t = np.concatenate([np.linspace(0, peak, n // 3), np.full(n // 3, peak), np.linspace(peak, 0, n - 2 * (n // 3))])
    return np.column_stack([t, 0.6 * t])


def test_a_press_hold_release_stream_matches_cold_solves(model):
    sensor = Sensor(model, LABELS)
    traj = trajectory()
    readings = [sensor.update(d) for d in traj]
    assert all(r.converged and not r.snapped for r in readings)
    for k in (5, 19, 30, 45, 59):
        cold = sense(model, LABELS, traj[k])
        # both converged to round-off: they agree far below the forces' size
        np.testing.assert_allclose(readings[k].forces_N, cold.forces_N, rtol=1e-9, atol=1e-12)
    back = push(model, LABELS, readings[30].forces_N)
    np.testing.assert_allclose(back.displacements_m[:, 0], traj[30], rtol=0, atol=1e-9)  # m


def test_backends_agree_on_a_stream(model):
    pytest.importorskip("numba")
    a, b = Sensor(model, LABELS, controls=PathControls.of(n_inc=1, backend="numba")), Sensor(model, LABELS, controls=PathControls.of(n_inc=1, backend="numpy"))
    for d in trajectory(12):
        ra, rb = a.update(d), b.update(d)
        # the same Newton steps; the linear solves' round-off, amplified by the tangent's condition
        np.testing.assert_allclose(ra.forces_N, rb.forces_N, rtol=1e-10, atol=1e-12)


def test_an_update_past_the_tips_snap_is_reported_and_the_stream_goes_on(model):
    sensor = Sensor(model, [9])
    assert sensor.update([8e-3]).converged
    r = sensor.update([10e-3])  # the connected path folds at 9.06 mm: the finger snaps (docs/snap.md)
    assert r.converged and r.snapped and r.post_snap and r.stable
    assert "limit point" in r.message and "post-snap" in r.message
    again = sensor.update([8.5e-3])  # back from 10 mm: on the post-snap branch, which reaches down to 6.3 mm
    assert again.converged and again.post_snap and not again.snapped
    post = sense(model, [9], [8.5e-3], start=sense(model, [9], [10e-3]), controls=PathControls.of(n_inc=1))
    np.testing.assert_allclose(again.forces_N, post.forces_N, rtol=1e-9)
    assert again.forces_N[0] < 0.5 * sense(model, [9], [8.5e-3]).forces_N[0]  # not the pre-snap branch


def test_sticking_contact_holds_uy(model):
    sensor = Sensor(model, [4], contact="sticking")
    r = sensor.update([5e-3])
    cold = sense(model, [4], [5e-3], contact="sticking")
    np.testing.assert_allclose([r.forces_N[0], r.tangential_N[0]], [cold.forces_N[0], cold.tangential_N[0]],
                               rtol=1e-9, atol=1e-12)


def test_bad_samples_name_the_field_and_unit(model):
    sensor = Sensor(model, LABELS)
    with pytest.raises(ModelError, match=r"2 node labels but 1 displacements \(m\)"):
        sensor.update([1e-3])
    with pytest.raises(ModelError, match="finite"):
        sensor.update([np.nan, 1e-3])
    with pytest.raises(ModelError, match="label 12"):
        Sensor(model, [12])
    assert "Sensor(nodes [3, 6]" in repr(sensor)
