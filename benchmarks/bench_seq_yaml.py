"""Choreonoid BodyMotion ``.seq`` reading: our YAML-subset reader against PyYAML's C loader.

    .venv/bin/python benchmarks/bench_seq_yaml.py [--frames 10000]

A ``--frames`` long 30-joint JointDisplacement written with ``write_body_motion``; ``read_body_motion``
(the hand-written subset, frames parsed as one numpy block) against ``yaml.load(..., CSafeLoader)``
(libyaml, parse only: building the arrays afterwards would cost more). Best of 3. This is the measured
reason the reader does not use PyYAML (issue 14).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_parsers import _best  # noqa: E402  (the benchmarks' best-of-n timer)
from impactlog.parsers._common import JointNaming  # noqa: E402
from impactlog.parsers.choreonoid import read_body_motion, write_body_motion  # noqa: E402

from impactlog.store import Signal, Trial  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10000)
    n = ap.parse_args().frames
    joints = tuple(f"J{i}" for i in range(30))
    t = np.arange(n, dtype=np.int64) * 5_000_000
    trial = Trial(role="designed")
    trial.add(Signal.canonical("q", t, np.random.default_rng(0).normal(size=(n, 30)), joints))
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "m.seq"
        write_body_motion(trial, out)
        text = out.read_text()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ours = _best(lambda: read_body_motion(out, naming=JointNaming(joints, "x")))
    try:
        import yaml
    except ImportError:
        print(f"ours {ours:.3f} s; PyYAML not installed (pip install pyyaml) for the comparison")
        return
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    theirs = _best(lambda: yaml.load(text, Loader=loader))
    print(
        f"{n} frames x 30 joints ({len(text) / 1e6:.1f} MB): read_body_motion {ours:.3f} s, "
        f"yaml.load({loader.__name__}) {theirs:.3f} s (parse only, {theirs / ours:.1f}x); PyYAML {yaml.__version__}"
    )


if __name__ == "__main__":
    main()
