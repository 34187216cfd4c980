"""Where the bytes of a ``.rrd`` go (issue 22 item 2): Arrow bytes per entity group, static and temporal.

    .venv/bin/python benchmarks/rrd_bytes.py RECORDING.rrd [--depth 2] [--seconds S]

Reads the recording with Rerun's own reader (``rerun.chunk.RrdReader``) and sums each chunk's Arrow
record-batch size (uncompressed, what the viewer holds in memory; the file is LZ4-compressed) by the
first ``--depth`` parts of its entity path (``/measured/kin``, ``/plots/joints``...), with its row count.
With ``--seconds`` (the logged duration) it prints bytes per logged second too. The file's own size is
printed beside the sum.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

from rerun.chunk import RrdReader


def breakdown(path: Path, depth: int = 2) -> dict[str, tuple[int, int, bool]]:
    """``group -> (bytes, rows, static)`` of the recording at ``path``."""
    out: dict[str, list] = defaultdict(lambda: [0, 0, False])
    for chunk in RrdReader(path).stream():
        rb = chunk.to_record_batch()
        parts = chunk.entity_path.strip("/").split("/")
        group = "/" + "/".join(parts[:depth])
        if chunk.is_static:
            group += " (static)"
        g = out[group]
        g[0] += rb.nbytes
        g[1] += rb.num_rows
        g[2] = chunk.is_static
    return {k: (v[0], v[1], v[2]) for k, v in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", type=Path)
    ap.add_argument("--depth", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=None)
    a = ap.parse_args()
    rows = sorted(breakdown(a.rrd, a.depth).items(), key=lambda kv: -kv[1][0])
    total = sum(v[0] for _, v in rows)
    per = f"{'MB/logged s':>12}" if a.seconds else ""
    print(f"{'group':60} {'MB':>9} {'share':>6} {'rows':>10} {per}")
    for group, (nbytes, n, _) in rows:
        extra = f" {nbytes / 1e6 / a.seconds:12.4f}" if a.seconds else ""
        print(f"{group:60} {nbytes / 1e6:9.2f} {nbytes / total:6.1%} {n:10d}{extra}")
    size = a.rrd.stat().st_size
    print(
        f"Arrow total {total / 1e6:.1f} MB; file {size / 1e6:.1f} MB"
        + (f", {size / 1e6 / a.seconds:.3f} MB per logged s" if a.seconds else "")
    )


if __name__ == "__main__":
    main()
