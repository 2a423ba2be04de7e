"""Instructions and estimated cycles of one f32 NNFTSMC update on an emulated Cortex-M4F.

Runs the firmware program (`src/main.rs`, built for thumbv7em-none-eabihf) under QEMU's
mps2-an386 machine one instruction per translation block, with QEMU logging every instruction
it translates (`in_asm`) and every block it executes (`exec`). Every instruction executed from
the entry of `control` until execution is back in `main` belongs to an update; they are counted
by kind and priced with the instruction timings of the Cortex-M4 Technical Reference Manual
(ARM DDI 0439B, tables 3-1 and 7-1), as a range: a lower bound with the cheapest case of each
timing (branch refill of 1 cycle, loads after another load or store pipelined, IT folded,
divisions in 2 cycles) and an upper bound with the dearest (refill of 3, every load 2 cycles,
divisions 12). QEMU executes the code exactly; it does not model time, so the cycles are an
estimate from the counted instructions, with no wait states (code and data in zero-wait SRAM,
or flash behind an accelerator that keeps up).

    python3 benches/firmware/count.py [--elf PATH] [--clock-mhz 168] [--json OUT]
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


def cycles(name: str, operands: str, taken: bool, after_memory: bool) -> tuple[int, int]:
    """(fewest, most) cycles of one instruction by the Cortex-M4 TRM timings."""
    refill = (1, 3) if taken else (0, 0)
    if name in BRANCHES:
        base = 2 if name in ("tbb", "tbh") else 1
        return base + refill[0], base + refill[1]
    if name == "it" or re.fullmatch(r"it[te]{1,3}", name):
        return 0, 1
    if name in ("vdiv", "vsqrt"):
        return 14, 14
    if name in ("vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"):
        return 3, 3
    if name in ("vldr", "vstr"):
        return 2, 2
    if name in ("vpush", "vpop", "vldm", "vstm", "vldmia", "vstmia", "vstmdb"):
        n = 1 + register_count(operands)
        return n, n
    if name in ("push", "pop", "ldm", "stm", "ldmia", "stmia", "stmdb", "ldmdb"):
        n = 1 + register_count(operands)
        pc = 1 if "pc" in operands else 0
        return n + pc * 1, n + pc * 3
    if name in ("ldrd", "strd"):
        return 3, 3
    if name.startswith(("ldr", "str")):
        return (1 if after_memory else 2), 2
    if name in ("sdiv", "udiv"):
        return 2, 12
    if name in ("mla", "mls"):
        return 2, 2
    if name in ("isb", "dsb", "dmb"):
        return 1, 4
    return 1, 1


def trace(elf: Path) -> Path:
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
    return log


def count(log: Path) -> dict[str, object]:
    translated: dict[int, tuple[str, str, int]] = {}
    executed: list[tuple[int, bool, str]] = []  # (pc, inside an update, function)
    inside = False
    updates = 0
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
                if "firmware_bench7control" in symbol and not inside:
                    inside, updates = True, updates + 1
                elif "cortex_m_rt_main" in symbol:
                    inside = False
                executed.append((pc, inside, readable(symbol)))
    kinds: collections.Counter[str] = collections.Counter()
    functions: collections.Counter[str] = collections.Counter()
    low = high = 0
    previous_memory = False
    for (pc, inside, function), (next_pc, _, _) in itertools.pairwise(executed):
        if not inside:
            continue
        functions[function] += 1
        mnemonic, operands, size = translated[pc]
        name = base_mnemonic(mnemonic)
        taken = next_pc != pc + size
        fewest, most = cycles(name, operands, taken, previous_memory)
        previous_memory = name.startswith(("ldr", "str"))
        kinds[name] += 1
        low += fewest
        high += most
    total = sum(kinds.values())
    return {
        "updates": updates,
        "instructions_per_update": total / updates,
        "cycles_per_update": [low / updates, high / updates],
        "kinds_per_update": {k: v / updates for k, v in kinds.most_common()},
        "functions_per_update": {k: v / updates for k, v in functions.most_common()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elf", type=Path, default=ELF)
    parser.add_argument("--clock-mhz", type=float, default=168.0)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    if not args.elf.is_file():
        sys.exit(
            f"count.py: {args.elf} not found: build it with "
            "`cargo build --release` in benches/firmware"
        )
    log = trace(args.elf)
    result = count(log)
    log.unlink()
    low, high = result["cycles_per_update"]  # type: ignore[misc]
    per_us = args.clock_mhz
    result["clock_mhz"] = args.clock_mhz
    result["microseconds_per_update"] = [low / per_us, high / per_us]
    print(
        f"{result['updates']} updates: {result['instructions_per_update']:.0f} instructions, "
        f"{low:.0f}-{high:.0f} cycles each, {low / per_us:.1f}-{high / per_us:.1f} µs at "
        f"{args.clock_mhz:g} MHz ({100 * high / per_us / 1000:.1f} % of a 1 kHz tick at most)"
    )
    top = list(result["kinds_per_update"].items())[:12]  # type: ignore[attr-defined]
    print("most executed: " + ", ".join(f"{k} {v:.0f}" for k, v in top))
    functions = result["functions_per_update"].items()  # type: ignore[attr-defined]
    print("by function: " + ", ".join(f"{k} {v:.0f}" for k, v in functions))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
