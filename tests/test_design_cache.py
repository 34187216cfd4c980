"""``load_design`` keeps a designed task in a cache keyed by the task file's content."""

from __future__ import annotations

import functools
import time
from pathlib import Path

import numpy as np

from impactlog.design.load import design_cache_dir
from impactlog.design.load import load_design as _load_design
from impactlog.simulate import self_collision_pairs

load_design = functools.partial(_load_design, collision_pairs=self_collision_pairs)


TASK = Path(__file__).resolve().parent.parent / "examples" / "nailing.toml"


def test_unchanged_task_comes_from_the_cache_and_an_edit_designs_again(tmp_path, monkeypatch):
    """Second load: same trial from the cache, fast; a changed byte in the task: a new entry."""
    monkeypatch.setenv("IMPACTLOG_CACHE_DIR", str(tmp_path / "cache"))
    task = tmp_path / "nailing.toml"
    task.write_bytes(TASK.read_bytes())
    t0 = time.perf_counter()
    first = load_design(task)
    t_design = time.perf_counter() - t0
    assert len(list(design_cache_dir().iterdir())) == 1
    t0 = time.perf_counter()
    again = load_design(task)
    t_cached = time.perf_counter() - t0
    assert np.array_equal(again["q"].values, first["q"].values) and again.meta["scene"] == first.meta["scene"]
    assert any("from the cache" in n for n in again.notes)
    assert t_cached < t_design / 3, (t_cached, t_design)
    task.write_text(TASK.read_text() + "\n# edited\n")
    load_design(task)
    assert len(list(design_cache_dir().iterdir())) == 2
    assert not any("from the cache" in n for n in load_design(task, cache=False).notes)


def test_the_key_covers_every_module_a_design_runs():
    """The cache key hashes every impactlog source file the designer imports (the oracle: the modules
    a fresh Python process has loaded after a design), not only ``impactlog/design``: a change to the
    kinematics or the collision pairs must not serve a stale design."""
    import json
    import subprocess
    import sys

    from impactlog.design import load as L

    probe = (
        "import json, sys\n"
        "from impactlog.design.load import load_design\n"
        "from impactlog.simulate import self_collision_pairs\n"
        f"load_design({str(TASK)!r}, cache=False, collision_pairs=self_collision_pairs)\n"
        "print(json.dumps(sorted(m.__file__ for n, m in list(sys.modules.items())"
        " if (n == 'impactlog' or n.startswith('impactlog.')) and getattr(m, '__file__', None))))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    used = {Path(f).resolve() for f in json.loads(out.strip().splitlines()[-1])}
    hashed = {f.resolve() for f in L._designer_code_files()}
    assert used, "no impactlog module loaded?"
    missing = sorted(str(f) for f in used - hashed)
    assert not missing, missing
    assert any(f.name == "kinematics.py" for f in used & hashed)
