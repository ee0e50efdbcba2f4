"""Figures in the style of Patel et al. Figure 7: (a) desired vs actual joint
positions, (b) tracking error, with and without the step disturbance."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from armloop.metrics import load_csv, tracking_errors_deg  # noqa: E402


def tracking_error_figure(out_dir: Path, cfg, name: str = "tracking_error.png") -> Path:
    trace = load_csv(out_dir / "trace.csv")
    t = trace["t"]
    err = tracking_errors_deg(trace)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    for j in range(2):
        ax = axes[0, j]
        ax.plot(t, np.degrees(trace[f"qd{j + 1}"]), "k--", lw=1.2, label="desired")
        ax.plot(t, np.degrees(trace[f"q{j + 1}"]), "C0", lw=1.0, label="actual")
        ax.set_ylabel(f"q{j + 1} (deg)")
        ax.set_title(f"(a) joint {j + 1} position")
        ax.legend(loc="upper right", fontsize=8)
        ax = axes[1, j]
        ax.plot(t, err[:, j], "C3", lw=0.8)
        ax.set_ylabel(f"e{j + 1} (deg)")
        ax.set_xlabel("t (s)")
        ax.set_title(f"(b) joint {j + 1} tracking error")
        if cfg.disturbance_time_s is not None:
            for row in range(2):
                axes[row, j].axvline(cfg.disturbance_time_s, color="0.5", ls=":", lw=1)
    dist = "" if cfg.disturbance_time_s is None else f", d(t) from t = {cfg.disturbance_time_s:g} s"
    fig.suptitle(f"{cfg.controller.upper()} on {cfg.trajectory} at {cfg.rate_hz:g} Hz{dist}")
    fig.tight_layout()
    path = out_dir / name
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure7(runs: list[tuple[str, Path, float | None]], path: Path) -> Path:
    """Overlay of several runs of one trajectory: (label, run dir, t_dist).
    Row (c) zooms into the half second after the disturbance."""
    fig, axes = plt.subplots(3, 2, figsize=(11, 8.5))
    t_zoom = next((d for _, _, d in runs if d is not None), None)
    for i, (label, run_dir, t_dist) in enumerate(runs):
        trace = load_csv(run_dir / "trace.csv")
        t = trace["t"]
        err = tracking_errors_deg(trace)
        for j in range(2):
            if i == 0:
                axes[0, j].plot(t, np.degrees(trace[f"qd{j + 1}"]), "k--", lw=1.2, label="desired")
            axes[0, j].plot(t, np.degrees(trace[f"q{j + 1}"]), f"C{i}", lw=1.0, label=label)
            axes[1, j].plot(t, err[:, j], f"C{i}", lw=0.8, label=label)
            if t_zoom is not None:
                near = (t >= t_zoom - 0.05) & (t <= t_zoom + 0.5)
                axes[2, j].plot(t[near], err[near, j], f"C{i}", lw=1.0, label=label)
            if t_dist is not None:
                for row in (1, 2):
                    axes[row, j].axvline(t_dist, color="0.5", ls=":", lw=1)
    for j in range(2):
        axes[0, j].set_title(f"(a) joint {j + 1}: desired vs actual")
        axes[0, j].set_ylabel("q (deg)")
        axes[1, j].set_title(f"(b) joint {j + 1}: tracking error")
        axes[1, j].set_ylabel("e (deg)")
        axes[2, j].set_title(f"(c) joint {j + 1}: tracking error after the disturbance")
        axes[2, j].set_ylabel("e (deg)")
        axes[2, j].set_xlabel("t (s)")
        for row in range(3):
            axes[row, j].legend(fontsize=8, loc="upper right")
    fig.suptitle("ASMC with and without disturbance (cf. Patel et al., Figure 7)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure8(runs: dict[bool, list[tuple[str, Path]]], t_dist: float, path: Path) -> Path:
    """Tracking error of several controllers on one trajectory (cf. Patel et
    al., Figure 8): row (a) without the disturbance, (b) with it from t_dist,
    (c) the half second after t_dist. runs[disturbed] = [(label, run dir)]."""
    fig, axes = plt.subplots(3, 2, figsize=(11, 8.5))
    for disturbed, row in ((False, 0), (True, 1)):
        for i, (label, run_dir) in enumerate(runs[disturbed]):
            trace = load_csv(run_dir / "trace.csv")
            t = trace["t"]
            err = tracking_errors_deg(trace)
            for j in range(2):
                axes[row, j].plot(t, err[:, j], f"C{i}", lw=0.8, label=label)
                if disturbed:
                    near = (t >= t_dist - 0.05) & (t <= t_dist + 0.5)
                    axes[2, j].plot(t[near], err[near, j], f"C{i}", lw=1.0, label=label)
    for j in range(2):
        axes[0, j].set_title(f"(a) joint {j + 1}: tracking error, no disturbance")
        axes[1, j].set_title(f"(b) joint {j + 1}: tracking error, d(t) from t = {t_dist:g} s")
        axes[2, j].set_title(f"(c) joint {j + 1}: after the disturbance")
        axes[2, j].set_xlabel("t (s)")
        for row in range(3):
            axes[row, j].set_ylabel("e (deg)")
            axes[row, j].legend(fontsize=8, loc="upper right")
        for row in (1, 2):
            axes[row, j].axvline(t_dist, color="0.5", ls=":", lw=1)
    fig.suptitle("ASMC vs LSTM + ASMC vs GRU + ASMC (cf. Patel et al., Figure 8)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
