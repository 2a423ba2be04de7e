"""The cycle model of benches/firmware/count.py against the Cortex-M4 TRM's timings, by hand."""

import importlib.util
import json
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benches" / "firmware" / "count.py"
_SPEC = importlib.util.spec_from_file_location("firmware_count", _PATH)
assert _SPEC is not None and _SPEC.loader is not None
count = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(count)


@pytest.mark.parametrize(
    ("mnemonic", "base"),
    [
        ("vmla.f32", "vmla"),
        ("bne.w", "b"),
        ("bls", "b"),
        ("ldr.w", "ldr"),
        ("bic", "bic"),
        ("bl", "bl"),
        ("movs", "movs"),
    ],
)
def test_mnemonics_lose_width_type_and_condition_suffixes(mnemonic: str, base: str) -> None:
    assert count.base_mnemonic(mnemonic) == base


def test_register_lists_count_words() -> None:
    assert count.register_count("{r4, r5, r6, r7, lr}") == 5
    assert count.register_count("{d8, d9}") == 4  # a double register is two words
    assert count.register_count("{s16-s19}") == 4
    assert count.register_count("r0, {r1}") == 1


@pytest.mark.parametrize(
    ("name", "operands", "taken", "after_memory", "expected"),
    [
        ("add", "r0, r1", False, False, (1, 1)),
        ("b", "#0x10", True, False, (2, 4)),  # 1 + refill of 1 to 3
        ("b", "#0x10", False, False, (1, 1)),  # a condition that fails costs 1
        ("vdiv", "s0, s1, s2", False, False, (14, 14)),
        ("vmla", "s0, s1, s2", False, False, (3, 3)),
        ("ldr", "r0, [r1]", False, True, (1, 2)),  # pipelined behind another access
        ("ldr", "r0, [r1]", False, False, (2, 2)),
        ("vldr", "s0, [r1, #4]", False, True, (1, 2)),
        ("str", "r0, [r1, #4]", False, False, (1, 1)),  # immediate offset: always 1
        ("str", "r0, [r1, r2, lsl #2]", False, False, (2, 2)),  # register offset
        ("ldr", "pc, [sp], #4", True, False, (3, 5)),  # a write to pc refills
        ("pop", "{r4, r5, pc}", True, False, (5, 7)),  # 1 + 3 words + refill
        ("vpush", "{d8, d9}", False, False, (5, 5)),
        ("itt", "eq", False, False, (0, 1)),
        ("udiv", "r0, r1, r2", False, False, (2, 12)),
    ],
)
def test_cycles_follow_the_trm(
    name: str, operands: str, taken: bool, after_memory: bool, expected: tuple[int, int]
) -> None:
    assert count.cycles(name, operands, taken, after_memory) == expected


def test_a_dependent_fpu_instruction_stalls_at_the_high_end_only() -> None:
    assert count.cycles("vadd", "s0, s1, s2", False, False, stalled=True) == (1, 2)
    assert count.cycles("vmla", "s0, s1, s2", False, False, stalled=True) == (3, 4)


@pytest.mark.parametrize(
    ("name", "operands", "written", "read"),
    [
        ("vadd", "s0, s1, s2", "s0", {"s1", "s2"}),
        ("vmla", "s0, s1, s2", "s0", {"s0", "s1", "s2"}),  # accumulates into s0
        ("vmov", "r0, s1", None, {"s1"}),  # to a core register
        ("vmov", "s3, r2", "s3", set()),
        ("vcmp", "s4, s5", None, {"s4", "s5"}),
        ("vstr", "s6, [r0, #8]", None, {"s6"}),
        ("vldr", "s7, [r0]", "s7", set()),
        ("add", "r0, r1", None, set()),
    ],
)
def test_fpu_registers_written_and_read(
    name: str, operands: str, written: str | None, read: set[str]
) -> None:
    assert count.fpu_registers(name, operands) == (written, read)


def test_readme_states_the_measured_firmware_cost() -> None:
    """The README's figures are those of the committed measurement (benches/results)."""
    root = Path(__file__).resolve().parents[1]
    measured = json.loads((root / "benches" / "results" / "firmware.json").read_text())
    low, high = measured["cycles_per_update"]
    thousands = f"{measured['instructions_per_update'] / 1000:.1f} k instructions"
    cycles = f"{low / 1000:.1f}-{high / 1000:.1f} k cycles"
    most = measured["most_cycles_of_one_update"]
    dearest = f"{most / 1000:.1f} k"
    clock = measured["clock_mhz"]
    micros = f"{measured['microseconds_of_the_dearest_update']:.0f} µs at {clock:g} MHz"
    readme = (root / "README.md").read_text(encoding="utf-8")
    for figure in (thousands, cycles, dearest, micros):
        assert figure in readme, figure
    core_readme = (root / "crates" / "gimbalctl-core" / "README.md").read_text(encoding="utf-8")
    assert thousands in core_readme
    benches = (root / "benches" / "README.md").read_text(encoding="utf-8")
    for figure in (
        f"| instructions executed, mean (fewest-most) | {measured['instructions_per_update']:.0f} "
        f"({measured['instructions_range'][0]}-{measured['instructions_range'][1]}) |",
        f"| estimated cycles, mean | {low:.0f}-{high:.0f} |",
        f"| estimated cycles, the dearest update, at most | {most} |",
    ):
        assert figure in benches, figure
    names = {"nnftsmc": "NNFTSMC", "gftsmc": "GFTSMC", "gftsmc_eso": "GFTSMC-ESO"}
    names |= {"nnftsmc_eso": "NNFTSMC-ESO", "stsmc": "STSMC", "ladrc": "LADRC"}
    assert list(measured["laws"]) == list(names)
    for law, r in measured["laws"].items():
        low, high = r["cycles_per_update"]
        fewest, most = r["instructions_range"]
        row = (
            f"| {names[law]} | {r['instructions_per_update']:.0f} ({fewest}-{most}) "
            f"| {low:.0f}-{high:.0f} | {r['most_cycles_of_one_update']} |"
        )
        assert row in benches, row
        if law != "nnftsmc" and law != "gftsmc":
            readme_figure = f"{r['instructions_per_update'] / 1000:.1f} k ({names[law]})"
            assert readme_figure in readme, readme_figure
