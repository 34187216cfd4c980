"""Every fenced shell command of README.md works in a fresh folder holding only what the repository ships
(examples/, sample_logs/), through the installed `impactlog` entry point, in the README's order; the
viewer commands without a display do what the README says (one line, the .rrd written instead). The few
that are not run here (installs, the suite itself, linters, a benchmark, the regeneration scripts) are
named in NOT_RUN with where they are checked; `.ci/run` is the README's install and test commands."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).parents[1]
BIN = Path(sys.executable).parent

NOT_RUN = {
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test]'": ".ci/run (test_ci_run_is_the_readme)",
    "pytest": "this suite; .ci/run (test_ci_run_is_the_readme)",
    "pytest -q": "this suite",
    "pip install -e '.[test,dev]'": "an install from the package index; .ci/run installs '.[test]'",
    "ruff check . && ruff format --check . && mypy": "the dev extra's linters, run before every landing",
    "python benchmarks/bench_store.py": "a benchmark (minutes); docs/performance.md has its figures",
    "python scripts/make_samples.py": "tests/test_samples.py regenerates the samples and compares them",
    "impactlog optimize examples/nailing_optimize.toml -o opt/ --jobs 2": "60 design+simulate+analyze evaluations "
    "(minutes on 2 cores); tests/test_optimize.py runs the optimizer and the command",
}
# `python -m` of a package module writes into the installed (editable: this) tree, so these two are checked
# by regenerating into a temporary folder and comparing with the shipped files:
NOT_RUN["python -m impactlog.robot.humanoid"] = "tests/test_robot_humanoid.py::test_regenerate_matches_committed"
NOT_RUN["python -m impactlog.blueprints"] = "tests/test_blueprints.py::test_committed_rbl_files_are_current"


def readme_commands(text: str) -> list[str]:
    """The commands of the ```bash blocks: comments dropped, backslash continuations joined."""
    out: list[str] = []
    for block in re.findall(r"^```(?:bash|sh|shell)\n(.*?)^```", text, re.S | re.M):
        pending = ""
        for line in block.splitlines():
            line = re.sub(r"\s+#.*$", "", line).rstrip()
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            pending += line.strip()
            if pending.endswith("\\"):
                pending = pending[:-1].rstrip() + " "
                continue
            out.append(pending)
            pending = ""
    return out


def _run(cmd: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "PYTHONPATH")}
    env["PATH"] = f"{BIN}{os.pathsep}/usr/bin{os.pathsep}/bin"  # the README's activated venv
    return subprocess.run(["bash", "-c", cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def test_ci_run_is_the_readme() -> None:
    """.ci/run: a fresh venv, the README's install command, then pytest (with quiet flags), nothing else."""
    install = next(c for c in readme_commands((REPO / "README.md").read_text()) if "pip install -e '.[test]'" in c)
    lines = [ln.strip() for ln in (REPO / ".ci" / "run").read_text().splitlines()]
    steps = [ln for ln in lines if ln and not ln.startswith(("#", "set -", "cd ", "rm -rf"))]
    want = [part.strip() for part in install.split("&&")]
    assert [s for s in steps if s != "pip install -q --upgrade pip"][:-1] == want
    assert shlex.split(steps[-1])[0] == "pytest"
    assert "pytest" in readme_commands((REPO / "README.md").read_text())


@pytest.mark.slow
def test_every_readme_command_runs_in_a_fresh_folder(tmp_path: Path) -> None:
    commands = readme_commands((REPO / "README.md").read_text())
    run = [c for c in commands if c not in NOT_RUN]
    assert set(NOT_RUN) <= set(commands), (
        f"NOT_RUN lists commands the README no longer has: {set(NOT_RUN) - set(commands)}"
    )
    work = tmp_path / "work"
    work.mkdir()
    for shipped in ("examples", "sample_logs"):
        shutil.copytree(REPO / shipped, work / shipped)
    for cmd in run:
        r = _run(cmd, work)
        assert r.returncode == 0 and "Traceback" not in r.stderr, f"{cmd}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
        if cmd.startswith(("impactlog demo", "impactlog view")):  # no display: one line and the .rrd instead
            m = re.search(r"no display \(DISPLAY/WAYLAND_DISPLAY unset\): wrote (\S+) instead", r.stdout)
            assert m, f"{cmd}: {r.stdout}"
            assert (work / m[1]).stat().st_size > 100_000, cmd
    for produced in ("out/nailing.pos", "run42/trial.json", "logs/run42.sh_qOut", "run42.mcap", "report/run42.md"):
        assert (work / produced).is_file(), produced
