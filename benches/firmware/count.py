"""Instructions and estimated cycles of one f32 update of each law on an emulated Cortex-M4F.

Runs the firmware program (`src/main.rs`, built for thumbv7em-none-eabihf) under QEMU's mps2-an386
machine one instruction per translation block, with QEMU logging every instruction it translates
(`in_asm`) and every block it executes (`exec`). Every instruction executed from the entry of
`control` until execution is back in the program's own code belongs to an update; they are counted
by kind and by function, and priced with the instruction timings of the Cortex-M4 Technical
Reference Manual (ARM DDI 0439B, tables 3-1 and 7-1). QEMU executes the code exactly but does not
model time, so the cycles are a model's range, not a measurement: the low end takes the cheapest
case of each timing (a branch refill of 1 cycle, a load or store next to another memory access
pipelined, IT folded, integer divisions in 2 cycles), the high end the dearest (a refill of 3, every
load 2 cycles, IT 1 cycle, divisions 12, and one stall cycle wherever an FPU instruction reads the
register the FPU instruction before it wrote). Immediate-offset stores take 1 cycle in both. Memory
has no wait states (code and data in zero-wait SRAM, or flash behind an accelerator that keeps up).
The mean over the updates is reported beside the dearest single update, which is what a control
period must budget for. The program runs the laws one after another and prints a line `<law>: <n>
updates, ...` for each: the updates are attributed to the laws in that order. The top level of the
JSON is the first law (the paper's NNFTSMC), `laws` has every law.

    python3 benches/firmware/count.py [--elf PATH | --each-law] [--clock-mhz 168] [--json OUT]

With ``--each-law`` it builds the program once per law of :data:`LAWS`, that law alone (the
crate's features), and counts each: a law's inlining then does not depend on the others'.
"""

from __future__ import annotations

import argparse
import collections
import itertools
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ELF = HERE / "target" / "thumbv7em-none-eabihf" / "release" / "gimbalctl-firmware-bench"
QEMU = [
    "qemu-system-arm",
    "-machine",
    "mps2-an386",
    "-cpu",
    "cortex-m4",
    "-nographic",
    "-semihosting-config",
    "enable=on,target=native",
    "-singlestep",
]
TRANSLATED = re.compile(r"^0x([0-9a-f]+):\s+((?:[0-9a-f]{4} ?){1,2})\s+(\S+)\s*(.*)$")
BRANCHES = {"b", "bl", "bx", "blx", "cbz", "cbnz", "tbb", "tbh"}
CONDITIONS = ("eq", "ne", "hs", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le")


def base_mnemonic(mnemonic: str) -> str:
    """`vmla.f32` -> `vmla`, `bne.w` -> `b`, `ldr.w` -> `ldr`, `movs` stays (flags don't cost)."""
    name = mnemonic.split(".")[0]
    if name.startswith("b") and name[1:] in CONDITIONS:
        return "b"
    return name


def register_count(operands: str) -> int:
    """Words moved by a register list: `{r4, r5, lr}` is 3, `{d8, d9}` is 4, `{s16-s19}` is 4."""
    inside = operands[operands.find("{") + 1 : operands.find("}")]
    words = 0
    for item in filter(None, (part.strip() for part in inside.split(","))):
        first, _, last = item.partition("-")
        count = int(last[1:]) - int(first[1:]) + 1 if last else 1
        words += count * (2 if first.startswith("d") else 1)
    return words


def readable(symbol: str) -> str:
    """A mangled Rust symbol's last path segments: `_ZN4libm4math4powf4powf17h…E` -> `powf::powf`,
    `…2td31TrackingDifferentiator$LT$T$GT$6update17h…E` -> `TrackingDifferentiator<T>::update`."""
    if not symbol.startswith("_ZN"):
        return symbol
    parts, rest = [], symbol[3:]
    while rest and rest[0].isdigit():
        digits = len(rest) - len(rest.lstrip("0123456789"))
        length = int(rest[:digits])
        parts.append(rest[digits : digits + length])
        rest = rest[digits + length :]
    names = [p for p in parts if not re.fullmatch(r"h[0-9a-f]{16}", p)]
    return "::".join(names[-2:]).replace("$LT$", "<").replace("$GT$", ">")


#: Multiply-accumulates: 3 cycles, and their first operand is read as well as written.
MULTIPLY_ACCUMULATE = {"vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"}
#: FPU instructions that only read their first operand (compares, stores).
READS_ONLY = {"vcmp", "vcmpe", "vstr"}
#: FPU instructions whose first operand is read.
READS_FIRST = MULTIPLY_ACCUMULATE | READS_ONLY
#: FPU instructions that wait for their source registers (the high end adds a stall cycle when
#: one reads what the FPU instruction just before it wrote).
FPU_ARITHMETIC = READS_FIRST | {
    "vadd", "vsub", "vmul", "vnmul", "vneg", "vabs", "vcvt", "vdiv", "vsqrt", "vmov",
}  # fmt: skip
#: Loads and stores, which pipeline with a neighbouring one.
MEMORY_ACCESSES = ("ldr", "str", "vldr", "vstr")
FPU_REGISTER = re.compile(r"\b[sd]\d+\b")


def fpu_registers(name: str, operands: str) -> tuple[str | None, set[str]]:
    """(the FPU register written, the FPU registers read) by an instruction: the first operand
    is written when it is an FPU register (`vmov r0, s1` writes a core register)."""
    if not name.startswith("v"):
        return None, set()
    fields = [f.strip() for f in operands.split("[")[0].split(",") if f.strip()]
    registers = [f for f in fields if FPU_REGISTER.fullmatch(f)]
    first_is_fpu = bool(fields) and FPU_REGISTER.fullmatch(fields[0]) is not None
    if name in READS_FIRST:
        return None if name in READS_ONLY else fields[0], set(registers)
    written = fields[0] if first_is_fpu else None
    return written, set(registers[1:] if first_is_fpu else registers)


def immediate_store(name: str, operands: str) -> bool:
    """`str`, `strb`, `strh` with an immediate offset (or none): 1 cycle by the TRM."""
    if not name.startswith("str") or name == "strd":
        return False
    address = operands[operands.find("[") :]
    return not re.search(r"\[\s*\w+\s*,\s*r\d+", address)


def cycles(
    name: str, operands: str, taken: bool, after_memory: bool, stalled: bool = False
) -> tuple[int, int]:
    """(fewest, most) cycles of one instruction by the Cortex-M4 TRM timings; `taken`: the next
    instruction executed is not the next in memory; `after_memory`: the one before was a load
    or store; `stalled`: it reads an FPU register the FPU instruction before it wrote."""
    refill = (1, 3) if taken else (0, 0)
    stall = 1 if stalled else 0
    if name in BRANCHES:
        base = 2 if name in ("tbb", "tbh") else 1
        return base + refill[0], base + refill[1]
    if name in ("push", "pop", "ldm", "stm", "ldmia", "stmia", "stmdb", "ldmdb"):
        n = 1 + register_count(operands)
        pc = 1 if "pc" in operands else 0
        return n + pc * 1, n + pc * 3
    if name == "it" or re.fullmatch(r"it[te]{1,3}", name):
        return 0, 1
    if name in ("vdiv", "vsqrt"):
        base = (14, 14)
    elif name in MULTIPLY_ACCUMULATE:
        base = (3, 3)
    elif name in ("vpush", "vpop", "vldm", "vstm", "vldmia", "vstmia", "vstmdb"):
        n = 1 + register_count(operands)
        base = (n, n)
    elif name in ("ldrd", "strd"):
        base = (3, 3)
    elif immediate_store(name, operands):
        base = (1, 1)
    elif name.startswith(MEMORY_ACCESSES):
        base = (1 if after_memory else 2, 2)
    elif name in ("sdiv", "udiv"):
        base = (2, 12)
    elif name in ("mla", "mls"):
        base = (2, 2)
    elif name in ("isb", "dsb", "dmb"):
        base = (1, 4)
    else:
        base = (1, 1)
    # A write to pc (`ldr pc`, `mov pc`, `add pc`) refills the pipeline like a branch.
    return base[0] + refill[0], base[1] + refill[1] + stall


#: The laws of the program's features, the paper's NNFTSMC first.
LAWS = ("nnftsmc", "gftsmc", "gftsmc_eso", "nnftsmc_eso", "stsmc", "ladrc")
#: A law's line in the program's output.
LAW_LINE = re.compile(r"^(\w+): (\d+) updates, torques summed")


def trace(elf: Path) -> tuple[Path, list[tuple[str, int]]]:
    """The QEMU log of the program and its laws with their update counts, in order."""
    log = Path(tempfile.mkdtemp(prefix="gimbalctl-fw-")) / "qemu.log"
    run = subprocess.run(
        [*QEMU, "-d", "in_asm,exec,nochain", "-D", str(log), "-kernel", str(elf)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    sys.stdout.write(run.stdout)
    if run.returncode != 0:
        sys.exit(f"count.py: the firmware program failed under QEMU (exit {run.returncode})")
    laws = [
        (m.group(1), int(m.group(2))) for m in map(LAW_LINE.match, run.stdout.splitlines()) if m
    ]
    return log, laws


def count(log: Path, laws: list[tuple[str, int]]) -> dict[str, object]:
    """The first law's summary (:func:`summary`) with every law's under ``laws``."""
    translated: dict[int, tuple[str, str, int]] = {}
    executed: list[tuple[int, bool, str]] = []  # (pc, inside an update, function)
    inside = False
    with log.open() as lines:
        for line in lines:
            match = TRANSLATED.match(line)
            if match:
                size = len(match.group(2).split()) * 2
                translated[int(match.group(1), 16)] = (match.group(3), match.group(4), size)
            elif line.startswith("Trace"):
                fields = line.split()
                pc = int(fields[3].strip("[").split("/")[1], 16)
                symbol = fields[-1]
                # An update runs from control's entry until the program's own code (main, or
                # the loop that calls control) runs again.
                if "firmware_bench7control" in symbol:
                    inside = True
                elif "cortex_m_rt_main" in symbol or "gimbalctl_firmware_bench" in symbol:
                    inside = False
                executed.append((pc, inside, readable(symbol)))
    if not laws:
        sys.exit("count.py: the program reported no law")
    # Kinds and functions of the first law's updates only.
    first_kinds: collections.Counter[str] = collections.Counter()
    first_functions: collections.Counter[str] = collections.Counter()
    # Per update: instructions, fewest and most cycles.
    per_update: list[list[int]] = []
    previous_memory, previous_written = False, None
    was_inside = False
    for (pc, inside, function), (next_pc, _, _) in itertools.pairwise(executed):
        if not inside:
            was_inside = False
            continue
        if not was_inside:
            per_update.append([0, 0, 0])
            was_inside = True
        first = len(per_update) <= laws[0][1]
        if first:
            first_functions[function] += 1
        mnemonic, operands, size = translated[pc]
        name = base_mnemonic(mnemonic)
        written, read = fpu_registers(name, operands)
        stalled = name in FPU_ARITHMETIC and previous_written in read
        fewest, most = cycles(name, operands, next_pc != pc + size, previous_memory, stalled)
        previous_memory = name.startswith(MEMORY_ACCESSES)
        if name.startswith("v"):
            previous_written = written
        if first:
            first_kinds[name] += 1
        totals = per_update[-1]
        totals[0] += 1
        totals[1] += fewest
        totals[2] += most
    if len(per_update) != sum(n for _, n in laws):
        sys.exit(f"count.py: {len(per_update)} updates traced, the program reported {laws}")
    starts = list(itertools.accumulate([0] + [n for _, n in laws]))
    by_law = {
        name: _summary(per_update[starts[k] : starts[k + 1]]) for k, (name, _) in enumerate(laws)
    }
    first = laws[0][0]
    totals = len(per_update[: starts[1]])
    return {
        **by_law[first],
        "law": first,
        "kinds_per_update": {k: v / totals for k, v in first_kinds.most_common()},
        "functions_per_update": {k: v / totals for k, v in first_functions.most_common()},
        "laws": by_law,
    }


def _summary(per_update: list[list[int]]) -> dict[str, object]:
    """Means and extremes of per-update (instructions, fewest cycles, most cycles)."""
    updates = len(per_update)
    columns = list(zip(*per_update, strict=True))
    return {
        "updates": updates,
        "instructions_per_update": sum(columns[0]) / updates,
        "cycles_per_update": [sum(columns[1]) / updates, sum(columns[2]) / updates],
        "instructions_range": [min(columns[0]), max(columns[0])],
        "most_cycles_of_one_update": max(columns[2]),
    }


def traced(elf: Path) -> dict[str, object]:
    """:func:`count` of one run of ``elf``."""
    log, laws = trace(elf)
    result = count(log, laws)
    log.unlink()
    return result


def each_law() -> dict[str, object]:
    """The first law's full count with every law's summary under ``laws``, each law built and
    run alone."""
    results = {}
    for law in LAWS:
        subprocess.run(
            ["cargo", "build", "--release", "--quiet", "--no-default-features", "--features", law],
            cwd=HERE,
            check=True,
        )
        results[law] = traced(ELF)
    first = dict(results[LAWS[0]])
    first["laws"] = {law: r["laws"][law] for law, r in results.items()}  # type: ignore[index]
    return first


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elf", type=Path, default=ELF)
    parser.add_argument("--clock-mhz", type=float, default=168.0)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--each-law", action="store_true", help="build and count each law alone")
    args = parser.parse_args()
    if args.each_law:
        result = each_law()
    else:
        if not args.elf.is_file():
            sys.exit(
                f"count.py: {args.elf} not found: build it with "
                "`cargo build --release` in benches/firmware"
            )
        result = traced(args.elf)
    low, high = result["cycles_per_update"]  # type: ignore[misc]
    dearest = result["most_cycles_of_one_update"]
    per_us = args.clock_mhz
    result["clock_mhz"] = args.clock_mhz
    result["microseconds_per_update"] = [low / per_us, high / per_us]
    result["microseconds_of_the_dearest_update"] = dearest / per_us  # type: ignore[operator]
    fewest, most = result["instructions_range"]  # type: ignore[misc]
    print(
        f"{result['updates']} updates: {result['instructions_per_update']:.0f} instructions "
        f"({fewest}-{most}), {low:.0f}-{high:.0f} cycles on average, {low / per_us:.1f}-"
        f"{high / per_us:.1f} µs at {args.clock_mhz:g} MHz; the dearest update {dearest} cycles "
        f"at most, {dearest / per_us:.1f} µs ({dearest / per_us / 10:.1f} % of a 1 kHz tick)"
    )
    top = list(result["kinds_per_update"].items())[:12]  # type: ignore[attr-defined]
    print("most executed: " + ", ".join(f"{k} {v:.0f}" for k, v in top))
    functions = result["functions_per_update"].items()  # type: ignore[attr-defined]
    print("by function: " + ", ".join(f"{k} {v:.0f}" for k, v in functions))
    for name, law in result["laws"].items():  # type: ignore[attr-defined]
        low, high = law["cycles_per_update"]
        fewest, most = law["instructions_range"]
        print(
            f"{name}: {law['instructions_per_update']:.0f} instructions ({fewest}-{most}), "
            f"{low:.0f}-{high:.0f} cycles, the dearest {law['most_cycles_of_one_update']} cycles"
        )
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
