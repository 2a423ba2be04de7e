"""The run bookkeeping of batches (issue 23's planted bugs): the torque-variation stop fires on
any axis over its budget, not only when every axis is, and `bounded` remembers an excursion
after the error came back within the bound."""

from __future__ import annotations

import numpy as np

from gimbalctl import _core

LOOP = {"reference": {"terms": [[1.0, 0.5]]}, "duration": 1.0}
PID = {"kind": "pid"}


def _samples(limit: list[float] | None) -> int:
    variant: dict[str, object] = {"loop": LOOP}
    if limit is not None:
        variant["variation_limit"] = limit
    out = _core.batch_gains([PID], LOOP, variants=[variant])
    return int(np.asarray(out["samples"])[0, 0])


def test_variation_stop_fires_on_one_axis_over_budget() -> None:
    full = _samples(None)
    assert full == 1000
    assert _samples([1e9, 1e9, 1e9]) == full
    # Roll alone over a budget of 1e-6 N·m stops the run within a few samples.
    for axis in range(3):
        limit = [1e9, 1e9, 1e9]
        limit[axis] = 1e-6
        assert _samples(limit) <= 5, axis


def test_bounded_remembers_an_excursion() -> None:
    """The PID's error in sine tracking peaks at 0.17 rad and stays under 0.1 rad over the
    last 0.1 s (measured): with the bound between the two, the run is not bounded although its
    last samples are within it."""
    run = _core.simulate(PID, LOOP)
    error = np.abs(run["angles"] - run["reference"]).max(axis=0)
    peak, late = float(error.max()), float(error[-100:].max())
    assert late < 0.75 * peak
    bound = (late + peak) / 2
    out = _core.batch_gains(
        [PID], LOOP, variants=[{"loop": LOOP}], error_bound=bound, stop_when_unbounded=False
    )
    assert not bool(np.asarray(out["bounded"])[0, 0])
    assert int(np.asarray(out["samples"])[0, 0]) == 1000
    wide = _core.batch_gains([PID], LOOP, variants=[{"loop": LOOP}], error_bound=2 * peak)
    assert bool(np.asarray(wide["bounded"])[0, 0])
