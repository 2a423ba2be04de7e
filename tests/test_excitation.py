"""Excitation profiles (``gimbalctl.excitation``, ``gimbalctl excite``): within the amplitude,
on the lines and in the band they promise, and playable as a recorded series."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gimbalctl
from gimbalctl import excitation

DT = 1e-3


@pytest.mark.parametrize("kind", excitation.KINDS)
def test_every_sample_is_within_the_amplitude_on_the_named_axes(kind: str) -> None:
    t, v = excitation.profile(
        kind, duration=8.0, band=(1.0, 80.0), amplitude=0.3, axes=("pitch", "yaw")
    )
    assert t.shape == (8000,) and v.shape == (8000, 3)
    assert np.abs(v).max() <= 0.3 * (1 + 1e-12) and np.abs(v).max() > 0.29
    assert np.all(v[:, 0] == 0) and np.ptp(v[:, 1]) > 0 and np.ptp(v[:, 2]) > 0


def test_multisine_lines_are_in_the_band_one_axis_each_and_periodic() -> None:
    _, v = excitation.profile(
        "multisine", duration=8.0, band=(2.0, 60.0), amplitude=1.0, axes=("roll", "yaw"), periods=4
    )
    period = 2000
    np.testing.assert_allclose(v[period : 2 * period], v[:period], atol=1e-12)
    frequencies = np.fft.rfftfreq(period, DT)
    lines = []
    for axis in (0, 2):
        power = np.abs(np.fft.rfft(v[:period, axis])) ** 2
        on = power > 1e-12 * power.max()
        assert np.all((frequencies[on] >= 2.0) & (frequencies[on] <= 60.0)), axis
        lines.append(set(np.flatnonzero(on)))
    assert not lines[0] & lines[1], "each line excites one axis"
    assert len(lines[0] | lines[1]) == np.count_nonzero((frequencies >= 2) & (frequencies <= 60))


def test_a_log_chirp_is_the_cores_chirp() -> None:
    # The same sweep written by scipy here and by the core's Sweep::Logarithmic.
    t, v = excitation.profile("chirp", duration=4.0, band=(0.5, 40.0), amplitude=0.2)
    duration = float(t[-1])
    chirp = {
        "amplitude": 0.2,
        "start_frequency": 0.5,
        "end_frequency": 40.0,
        "duration": duration,
        "sweep": "logarithmic",
    }
    run = gimbalctl.simulate(
        controller={"kind": "pid"}, reference={"chirp": chirp}, duration=4.0, record=("reference",)
    )
    np.testing.assert_allclose(run.reference[0], v[:, 0], atol=1e-9)


def test_prbs_is_flat_to_the_band_edge() -> None:
    _, v = excitation.profile("prbs", duration=40.0, band=(0.5, 40.0), amplitude=0.1)
    assert set(np.unique(v[:, 0])) == {-0.1, 0.1}
    from scipy.signal import welch

    f, power = welch(v[:, 0], fs=1 / DT, nperseg=8192)
    low = power[(f >= 0.5) & (f <= 5.0)].mean()
    # The envelope near the band's edge (the largest bin within 2 Hz below it, the lines being
    # a fraction of a hertz apart), against sinc² of f/clock there (clock 2.5 × 40 Hz): -2.4 dB.
    edge = power[(f >= 38.0) & (f <= 40.0)].max()
    assert 10 * np.log10(edge / low) > -3.0


def test_the_cli_writes_a_series_the_loop_plays_and_checks_it(tmp_path: Path) -> None:
    out = tmp_path / "excite.csv"
    command = [sys.executable, "-m", "gimbalctl.cli", "excite", "--kind", "multisine"]
    common = ["--band", "0.5,100", "--amplitude", "0.5", "--duration", "4", "--out", str(out)]
    done = subprocess.run(
        [*command, *common, "--scenario", "sine_tracking_tuned", "--controller", "SMC"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "SMC: within the joint range" in done.stdout
    played = gimbalctl.simulate(
        controller={"kind": "pid"},
        series={
            "disturbance": {
                "path": str(out),
                "columns": ["torque_roll", "torque_pitch", "torque_yaw"],
            }
        },
        duration=4.0,
        record=("disturbance",),
    )
    written = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(played.disturbance[0], written[:, 1], atol=1e-15)
    tight = subprocess.run(
        [*command, *common, "--scenario", "sine_tracking_tuned", "--joint-range", "1e-9"],
        capture_output=True,
        text=True,
    )
    assert tight.returncode == 1 and "NOT within" in tight.stdout
    for extra, says in (
        (["--band", "5,1"], "--band: must be 0 < low < high"),
        (["--kind", "saw"], "--kind: must be one of chirp, multisine, prbs"),
        (["--axis", "rol"], "--axis: one or more of roll, pitch, yaw"),
        (["--amplitude", "-1"], "--amplitude: must be a finite number > 0"),
    ):
        failed = subprocess.run(
            [*command, *extra, "--out", str(out)], capture_output=True, text=True
        )
        assert failed.returncode == 2 and says in failed.stderr, failed.stderr
        assert "Traceback" not in failed.stderr
