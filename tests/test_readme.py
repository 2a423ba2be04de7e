"""The README is true as written: its Python blocks run, and so do its commands.

The ``sh`` blocks' ``gimbalctl`` commands run in a fresh folder, long ones shortened through
their own options (:data:`SHORTER`); every other command of an ``sh`` block is listed in
:data:`SKIPPED` with the reason, so a new command in the README is either run here or skipped
on purpose. The synopsis under "The command" is checked against each verb's ``--help``.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import pytest

from gimbalctl import cli, tune

README = Path(__file__).resolve().parents[1] / "README.md"

#: Commands of the README's sh blocks not run here, by how they start, and why.
SKIPPED = {
    "make ": "runs the whole set-up, checks and tests, this file among them",
    ".venv/bin/maturin build": "compiles the extension again, minutes",
    "pip install": "installs the wheel into the environment running the tests",
    "gimbalctl reproduce": "about 30 s; tests/test_reproduce.py runs it with --duration 0.4",
}

#: Options set to a smaller value so that a command runs in seconds: option → value.
SHORTER = {
    "--runs": "4",
    "--budget": str(tune.POPULATION),
    "--polish-budget": "10",
    "--restarts": "1",
    "--max-evaluations": "3",
}


def _blocks(language: str) -> list[tuple[int, str]]:
    """``(line number of the first line, text)`` of every fenced block in ``language``."""
    text = README.read_text(encoding="utf-8")
    pattern = re.compile(rf"^```{language}\n(.*?)^```", re.MULTILINE | re.DOTALL)
    return [(text.count("\n", 0, m.start(1)) + 1, m.group(1)) for m in pattern.finditer(text)]


def _commands() -> list[list[list[str]]]:
    """Every command of the README's sh blocks, one line each once continuations are joined,
    by block."""
    blocks = []
    for _, block in _blocks("sh"):
        commands = []
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words:
                commands.append(words)
        blocks.append(commands)
    return blocks


def _skip_reason(words: list[str]) -> str | None:
    line = " ".join(words)
    return next((why for start, why in SKIPPED.items() if line.startswith(start)), None)


def test_python_blocks_run_in_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The blocks build on each other (the second uses the first's ``scenario``): one namespace."""
    blocks = _blocks("python")
    assert len(blocks) >= 3
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, Any] = {}
    try:
        for line, block in blocks:
            # Padded so that a traceback names the README's own line numbers.
            exec(compile("\n" * (line - 1) + block, str(README), "exec"), namespace)
    finally:
        plt.close("all")
    for name in ("run.csv", "run.npz"):
        assert (tmp_path / name).stat().st_size > 0


#: The commands to run, by README block: a block's commands run in order in one folder, so a
#: later one may read what an earlier one wrote.
BLOCKS = [
    run for run in ([w for w in block if _skip_reason(w) is None] for block in _commands()) if run
]


def test_every_command_is_run_or_skipped_with_a_reason() -> None:
    assert BLOCKS, "the README has no gimbalctl command to run"
    for words in (words for block in BLOCKS for words in block):
        assert words[0] == "gimbalctl", f"README command neither run nor skipped: {words}"


@pytest.mark.parametrize("block", BLOCKS, ids=lambda block: " ".join(block[0][:3]))
def test_commands_run(block: list[list[str]], tmp_path: Path) -> None:
    for words in block:
        _run_command(words, tmp_path)


def _run_command(words: list[str], folder: Path) -> None:
    args = [
        SHORTER.get(previous, word) for previous, word in zip(["", *words[:-1]], words, strict=True)
    ]
    proc = subprocess.run(
        [sys.executable, "-m", "gimbalctl.cli", *args[1:]],
        capture_output=True,
        text=True,
        check=False,
        cwd=folder,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, f"{' '.join(args)}: {proc.stderr}"
    if args[1] == "tune":
        # The files the README says it writes.
        label = args[args.index("--controller") + 1]
        out = folder / args[args.index("--out") + 1]
        for name in (f"{label}.toml", f"{label}.md", f"{label}.json", f"{label}_convergence.png"):
            assert (out / name).is_file(), name


SYNOPSIS = [
    line
    for _, block in _blocks("text")
    for part in block.splitlines()
    for line in part.split("#")[0].split(";")
    if line.strip().startswith("gimbalctl")
]


@pytest.mark.parametrize("line", SYNOPSIS, ids=lambda line: " ".join(line.split()[:2]))
def test_synopsis_matches_the_help(line: str, capsys: pytest.CaptureFixture[str]) -> None:
    words = line.split()
    verb = words[1:2] if re.fullmatch("[a-z]+", words[1]) else []
    with pytest.raises(SystemExit) as info:
        cli.main([*verb, "--help"])
    assert info.value.code == 0
    usage = capsys.readouterr().out
    for option in re.findall(r"--[a-z-]+", line):
        assert option in usage, f"{line.strip()}: {option} is not an option of the command"
