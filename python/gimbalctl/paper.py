"""Published numbers of Feng & Zhang (2021), Tables 2-5, for comparison.

The tables are plain sums over the 5000 samples (see :mod:`gimbalctl.metrics`).
"""

from __future__ import annotations

CONTROLLERS = ("PID", "SMC", "FTSMC", "NNFTSMC")
AXES = ("roll", "pitch", "yaw")

#: Table number → (experiment, metric, {controller: (roll, pitch, yaw)}).
TABLES: dict[int, tuple[str, str, dict[str, tuple[float, float, float]]]] = {
    2: (
        "sine_tracking",
        "iae_sum",
        {
            "PID": (492.2142, 504.9194, 493.8248),
            "SMC": (242.5775, 431.4889, 449.9115),
            "FTSMC": (224.0901, 276.1214, 276.1214),
            "NNFTSMC": (14.8143, 7.4626, 26.3504),
        },
    ),
    3: (
        "sine_tracking",
        "ise_sum",
        {
            "PID": (59.8545, 62.8324, 61.6443),
            "SMC": (23.4949, 47.3076, 157.9098),
            "FTSMC": (29.4752, 22.1856, 22.1856),
            "NNFTSMC": (0.38, 0.0493, 1.7482),
        },
    ),
    4: (
        "attitude_locking",
        "iae_sum",
        {
            "PID": (18.0832, 34.9958, 23.771),
            "SMC": (30.0956, 172.9589, 44.382),
            "FTSMC": (41.0811, 78.8189, 27.9659),
            "NNFTSMC": (1.8638, 1.8000, 2.6093),
        },
    ),
    5: (
        "attitude_locking",
        "ise_sum",
        {
            "PID": (0.0752, 0.2693, 0.1592),
            "SMC": (0.2495, 6.6751, 0.536),
            "FTSMC": (0.4566, 1.7567, 0.2645),
            "NNFTSMC": (0.0507, 0.0033, 0.0189),
        },
    ),
}

#: The ordering the paper claims, best first.
CLAIMED_ORDER = ("NNFTSMC", "FTSMC", "SMC", "PID")
