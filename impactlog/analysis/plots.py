"""Static PNG plots of an impact analysis (matplotlib, Agg backend): force, ZMP with the polygon, speed."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from impactlog.analysis.report import ImpactReport
from impactlog.analysis.trial_arrays import TrialArrays
from impactlog.errors import ImpactlogError


def _save(plt, fig, path: Path) -> Path:  # noqa: ANN001 - pyplot and its Figure
    """Lay ``fig`` out, write it to ``path`` (110 dpi) and close it; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _pyplot():  # noqa: ANN202 - matplotlib.pyplot module
    # here, not at the top: matplotlib.pyplot costs 1.8 s after impactlog.analysis (measured at load 7),
    # paid only by `analyze --plots` and `catalog plot`
    import matplotlib

    matplotlib.use("Agg", force=True)  # files only: never opens a window
    import matplotlib.pyplot as plt

    return plt


def _mm(v: float | None) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{v * 1e3:.1f} mm"


def write_plots(
    report: ImpactReport, arrays: TrialArrays, out_dir: str | Path, *, around_s: float = 0.15
) -> list[Path]:
    """Write the report's PNGs into ``out_dir``; returns their paths.

    Files: ``impact_<k>_force.png`` (force components and magnitude around impact k, contact / peak /
    end marked), ``zmp.png`` (ZMP path in the plane with the support polygon, impacts marked) and
    ``impact_<k>_zmp.png`` (ZMP over time around impact k, force peak and ZMP deflection marked) when the
    ZMP is known, ``speed.png`` (tool speed over the log, impacts marked) when the speed is known,
    ``overview.png`` (force magnitude over the whole log).

    Args:
        report: the analysis.
        arrays: the arrays it was computed from (``trial_arrays``).
        out_dir: directory, created if needed.
        around_s: time shown before contact and after its end in the force plots [s].
    """
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t, f = arrays.t_s, arrays.force
    paths: list[Path] = []
    frame = arrays.force_frame

    fig, ax = plt.subplots(figsize=(8, 3))
    ax.plot(t, np.linalg.norm(f, axis=1), lw=0.8, color="k")
    for imp in report.impacts:
        ax.axvspan(imp.t_contact_s, imp.t_end_s, color="tab:red", alpha=0.3)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|F| [N]")
    ax.set_title(f"{report.sensor}: force magnitude, {len(report.impacts)} impact(s)")
    paths.append(_save(plt, fig, out / "overview.png"))

    for imp in report.impacts:
        sel = (t >= imp.t_contact_s - around_s) & (t <= imp.t_end_s + around_s)
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for j, lab in enumerate(("fx", "fy", "fz")[: f.shape[1]]):
            ax.plot(t[sel], f[sel, j], lw=1, label=lab)
        ax.plot(t[sel], np.linalg.norm(f[sel], axis=1), lw=1.2, color="k", label="|F|")
        for x, lab, c in (
            (imp.t_contact_s, "contact", "tab:green"),
            (imp.t_peak_s, "peak", "tab:red"),
            (imp.t_end_s, "end", "tab:purple"),
        ):
            ax.axvline(x, color=c, ls="--", lw=0.8, label=lab)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"force [N] ({frame})")
        ax.set_title(
            f"impact {imp.index}: {imp.peak_force_n:.1f} N peak, {imp.duration_s * 1e3:.1f} ms, "
            f"{imp.impulse_ns:.3f} N s"
        )
        ax.legend(fontsize=7, ncol=4)
        paths.append(_save(plt, fig, out / f"impact_{imp.index}_force.png"))

    if arrays.zmp_xy is not None and np.isfinite(arrays.zmp_xy).any():
        z = arrays.zmp_xy
        fig, ax = plt.subplots(figsize=(5, 5))
        hull = None
        if arrays.polygon is not None:
            i = int(np.searchsorted(t, report.impacts[0].t_contact_s)) if report.impacts else 0
            try:
                hull = arrays.polygon(i)
            except ImpactlogError:
                hull = None
        if hull is not None:
            poly = np.vstack([hull, hull[:1]])
            ax.plot(poly[:, 0], poly[:, 1], color="k", lw=1.5, label="support polygon")
        ax.plot(z[:, 0], z[:, 1], lw=0.6, color="0.5", label="ZMP")
        for imp in report.impacts:
            sel = (t >= imp.t_contact_s) & (t <= imp.t_end_s + 0.3)
            ax.plot(z[sel, 0], z[sel, 1], lw=1.2, label=f"after impact {imp.index}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"ZMP ({arrays.zmp_source})")
        ax.legend(fontsize=7)
        paths.append(_save(plt, fig, out / "zmp.png"))

        # the ZMP around each impact over time, with the force peak and the delay found
        for imp in report.impacts:
            sel = (t >= imp.t_contact_s - around_s) & (t <= imp.t_end_s + 2 * around_s)
            fig, ax = plt.subplots(figsize=(7, 3.2))
            ax.plot(t[sel], z[sel, 0] * 1e3, lw=1, label="ZMP x")
            ax.plot(t[sel], z[sel, 1] * 1e3, lw=1, label="ZMP y")
            ax.axvline(imp.t_peak_s, color="tab:red", ls="--", lw=0.8, label="force peak")
            if imp.zmp_delay_s is not None:
                ax.axvline(
                    imp.t_peak_s + imp.zmp_delay_s,
                    color="tab:purple",
                    ls=":",
                    lw=1.0,
                    label=f"ZMP deflection ({imp.zmp_delay_s * 1e3:+.0f} ms)",
                )
            ax.set_xlabel("time [s]")
            ax.set_ylabel("ZMP [mm]")
            ax.set_title(
                f"impact {imp.index}: ZMP, margin {_mm(imp.zmp_margin_min_m)}, max distance {_mm(imp.zmp_excursion_m)}"
            )
            ax.legend(fontsize=7)
            paths.append(_save(plt, fig, out / f"impact_{imp.index}_zmp.png"))

    if arrays.tool_velocity is not None:
        v = arrays.tool_velocity
        speed = np.linalg.norm(v.reshape(len(t), -1), axis=1)
        fig, ax = plt.subplots(figsize=(8, 3))
        ax.plot(t, speed, lw=1, label="tool speed (causal filter)")
        if arrays.tool_velocity_after is not None:
            ax.plot(
                t,
                np.linalg.norm(arrays.tool_velocity_after.reshape(len(t), -1), axis=1),
                lw=0.8,
                ls=":",
                label="anti-causal filter",
            )
        for imp in report.impacts:
            ax.axvspan(imp.t_contact_s, imp.t_end_s, color="tab:red", alpha=0.3)
        d = report.design
        if d is not None and d.t_contact_designed_s is not None and d.tool_speed_designed_mps is not None:
            ax.plot([d.t_contact_designed_s], [d.tool_speed_designed_mps], "k*", ms=9, label="designed at contact")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("speed [m/s]")
        ax.set_title(f"tool speed ({report.tool or 'tool'})")
        ax.legend(fontsize=7)
        paths.append(_save(plt, fig, out / "speed.png"))
    return paths
