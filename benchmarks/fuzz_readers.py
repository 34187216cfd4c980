"""Damage fuzzing at scale: thousands of mutated files per reader, counted by outcome.

    .venv/bin/python benchmarks/fuzz_readers.py [--cases 2000] [--seed 0] [--only datalogger ...]

Each case takes the reader's valid file (``tests/fuzz_cases.py``), applies one mutation drawn at random
(a truncation, a byte flip with a random mask, or an insertion of 1-8 random or chosen bytes at a random
offset) and reads it strict and lenient. Outcomes (per read): ``clear error`` (a one-line ParseError naming
the file), ``exact`` (every row is a row of the intact file), ``mutated line`` (text formats: a changed row
that is exactly what the damaged line says, e.g. a flipped digit), ``other`` (anything else: a failure; the
first ones are printed).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import fuzz_cases  # noqa: E402

CHOSEN = [b"\n", b" ", b"-", b"1", b"e9", b"\x00", b",", b"%", b"9999999", b"\xef\xbb\xbf"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=2000, help="mutations per reader (each read strict and lenient)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", nargs="*", default=None, choices=sorted(fuzz_cases.READERS))
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    total_bad = 0
    for name in args.only or sorted(fuzz_cases.READERS):
        size = len(fuzz_cases.intact(name))
        counts: Counter[str] = Counter()
        failures: list[str] = []
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d)
            for _ in range(args.cases):
                kind = str(rng.choice(["truncate", "flip", "insert"]))
                at = int(rng.integers(0, size))
                if rng.random() < 0.5:
                    payload = bytes(rng.integers(0, 256, size=int(rng.integers(1, 9)), dtype=np.uint8))
                else:
                    payload = CHOSEN[int(rng.integers(0, len(CHOSEN)))]
                for lenient in (False, True):
                    try:
                        counts[fuzz_cases.check(name, tmp, kind, at, payload, lenient)] += 1
                    except AssertionError as exc:
                        counts["other"] += 1
                        if len(failures) < 5:
                            failures.append(str(exc)[:300])
        total_bad += counts["other"]
        out = {
            "reader": name,
            "file_bytes": size,
            "reads": sum(counts.values()),
            "clear_error": counts["clear error"],
            "exact": counts["exact"],
            "mutated_line": counts["mutated line read as written"],
            "other": counts["other"],
            "seconds": round(time.perf_counter() - t0, 1),
        }
        print(json.dumps(out))
        for f in failures:
            print("  other:", f)
    sys.exit(1 if total_bad else 0)


if __name__ == "__main__":
    main()
