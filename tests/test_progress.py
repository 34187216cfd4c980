"""Progress bars of the long commands: on stderr when it is a terminal, nothing when it is not.

``analyze --markdown`` of a sample takes 5-9 s; it runs here once under a pseudo-terminal (the bar's
"analyze" description appears on the terminal) and once with stderr a pipe (no bar, the report alone)."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "sample_logs" / "nailing_trial"


def _run(args: list[str], cwd: Path, *, tty: bool) -> tuple[int, str, str]:
    cmd = [sys.executable, "-m", "impactlog", *args]
    env = dict(os.environ, COLUMNS="120")
    if not tty:
        p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env, timeout=600)
        return p.returncode, p.stdout, p.stderr
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))  # a 0-column terminal gets no bar
    p = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=slave, env=env, text=True)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    out, _ = p.communicate(timeout=600)
    os.close(master)
    return p.returncode, out, b"".join(chunks).decode("utf-8", "replace")


@pytest.mark.slow
def test_analyze_markdown_shows_a_bar_on_a_terminal_only(tmp_path):
    args = ["analyze", str(SAMPLE), "--markdown", str(tmp_path / "r.md")]
    rc, out, err = _run(args, tmp_path, tty=True)
    assert rc == 0 and "wrote" in out
    assert "analyze:" in err and "stage" in err  # tqdm's "analyze: 33%|...| 1/3 [..., ...stage/s]"
    rc, out, err = _run([*args[:-1], str(tmp_path / "r2.md")], tmp_path, tty=False)
    assert rc == 0 and "wrote" in out
    assert "analyze:" not in err and "stage" not in err
    assert (tmp_path / "r.md").read_text() == (tmp_path / "r2.md").read_text().replace("r2_plots", "r_plots")
