"""ROC plots of a leaderboard: one detector's on every arm, and every detector's mean over arms."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from eval.bench.leaderboard import LeaderboardResult
from eval.report import paper_figures
from eval.scoring.metrics import TARGET_TP, Roc

TPR_GRID = paper_figures.TPR_GRID
ARMS_NAMED = 10  # a detector's ROC plot names each arm up to this many (matplotlib's default cycle has 10 colours)


def mean_roc(rocs: Sequence[Roc]) -> np.ndarray:
    """FP rate averaged over arms at each TP rate of ``TPR_GRID`` (vertical averaging) of ``rocs`` (one per arm)."""
    return paper_figures.fp_on_grid(rocs).mean(axis=0)


def detector_rocs(result: LeaderboardResult, name: str) -> dict[int, Roc]:
    """Each arm's ROC of detector ``name``."""
    return {arm: ev.roc for (d, arm), ev in result.evaluations.items() if d == name}


def plot_roc(name: str, benchmark: str, rocs: dict[int, Roc], mean: np.ndarray, path: Path) -> None:
    """One detector's ROC on every arm (``rocs``: arm -> ROC) and their ``mean`` (``mean_roc``)."""
    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    # past ARMS_NAMED arms a colour per arm repeats and a legend entry per arm covers the plot: one grey for all
    named = len(rocs) <= ARMS_NAMED
    for k, (arm, roc) in enumerate(rocs.items()):
        label = f"arm {arm}" if named else (f"each of the {len(rocs)} arms" if k == 0 else None)
        ax.plot(roc.fpr, roc.tpr, lw=0.8, alpha=0.5, label=label, **({} if named else {"color": "0.55"}))
    ax.plot(mean, TPR_GRID, color="k", lw=2, label="mean over arms")
    ax.axhline(TARGET_TP, color="0.6", ls="--", lw=0.8)
    ax.plot([0, 1], [0, 1], color="0.8", lw=0.8)
    ax.set(xlabel="FP rate (by duration)", ylabel="TP rate (by duration)", title=f"{name}: ROC on {benchmark}",
           xlim=(0, 1), ylim=(0, 1))
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def plot_all(benchmark: str, mean_rocs: dict[str, np.ndarray], path: Path) -> None:
    """Every detector's mean ROC over arms (``mean_rocs``: name -> FP rates on ``TPR_GRID``), in table order."""
    fig = Figure(figsize=(5.5, 5))
    ax = fig.subplots()
    # matplotlib's default cycle has 10 colours and the registry more rows: past ten, the colours come round
    # again dashed, so that no two curves look alike
    for k, (name, fpr) in enumerate(mean_rocs.items()):
        ax.plot(fpr, TPR_GRID, lw=1.8, label=name, color=f"C{k % 10}", ls="-" if k < 10 else "--")
    ax.axhline(TARGET_TP, color="0.6", ls="--", lw=0.8)
    ax.plot([0, 1], [0, 1], color="0.8", lw=0.8)
    ax.set(xlabel="FP rate (by duration)", ylabel="TP rate (by duration)",
           title=f"ROC, mean over arms ({benchmark})", xlim=(0, 1), ylim=(0, 1))
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
