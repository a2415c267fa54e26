"""The paper's figures (Shao et al., Figs. 4-6) from any benchmark run.

- Fig. 4, ``fig4_mixtures``: per joint the collision-free excitation data as (qd, r), the fitted mixture's
  log-density contours and 2-sigma ellipses, the nominal (and identified) friction curve; below, BIC over K.
- Fig. 5, ``fig5_window``: a window of a test run: joint velocities, the true external force, and each
  detector's score against its threshold with TP, FP and FN time shaded (alarm = score >= threshold, the
  convention of ``Roc.threshold_at_tp``; every sample stands for its ``sample_durations``).
- Fig. 6, ``fig6_roc_band``: per detector the mean ROC over arms (vertical averaging, as
  ``eval.report.roc_plots.mean_roc``) with a percentile-bootstrap confidence band of that mean over arms.

Each ``fig*`` function builds its Figure with the matching ``*_figure`` function (matplotlib's object API,
no pyplot state; tests inspect those) and writes it as one PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch
from matplotlib.ticker import NullLocator
from scipy.stats import bootstrap

from detectors.gmm import GMMDetector
from detectors.residual import IdentifiedFriction
from eval.scoring.metrics import TARGET_TP, Roc, roc
from gmmcd_env.core.constants import COLLISION_THRESHOLD
from gmmcd_env.core.durations import sample_durations
from gmmcd_env.core.stribeck import NOMINAL_FRICTION, StribeckParams, stribeck_torque
from gmmcd_env.core.validation import check_number

DPI = 100
WIDTH_IN = 11.0  # 1100 px at DPI: the width of the HTML report's page
SEED = 0  # for the scatter subsample and the bootstrap: the same figure every time

MAX_POINTS = 4000  # scatter points per joint in Fig. 4; more only paint the cloud solid
GRID_POINTS = 200  # per axis of the log-density grid
CONTOUR_FRACTIONS = (0.5, 0.9, 0.99, 0.999)  # each contour encloses this fraction of the fitting samples
SIGMAS = 2.0  # ellipse half-axes in standard deviations
STRIBECK_SPAN = 5.0  # friction curves are sampled densely within this many Stribeck velocities of rest

SLACK = 1e-6  # of a sample period: Fig. 5's window edges and sample times closer than this count as equal (round-off)
LOG_DECADES = 1.0  # Fig. 5 draws a score's axis logarithmic when it peaks this many decades above the threshold
OUTCOMES = {"TP": "tab:green", "FP": "tab:red", "FN": "tab:orange"}
TPR_GRID = np.linspace(0.0, 1.0, 101)  # the TP rates of mean ROCs (Fig. 6, and eval.report.roc_plots's)
BOOTSTRAP_RESAMPLES = 9999


# --- shared ---------------------------------------------------------------------------------------------------------


def _save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG at ``path``."""
    path = Path(path)
    fig.savefig(path, dpi=DPI, format="png")
    return path


def _colours(n: int) -> list:
    """``n`` distinguishable colours (tab10, or tab20 past ten)."""
    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(k % cmap.N) for k in range(n)]


def _runs(mask: np.ndarray) -> np.ndarray:
    """(lo, hi) index pairs of the runs of True in ``mask``, hi exclusive."""
    edges = np.diff(np.r_[0, np.asarray(mask, dtype=int), 0])
    return np.column_stack([np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)])


# --- Fig. 4 ---------------------------------------------------------------------------------------------------------


def _check_fit_data(fit: pd.DataFrame, gmm: GMMDetector) -> None:
    if not hasattr(gmm, "mixtures_"):
        raise ValueError("gmm: not fitted (no mixtures_): call gmm.fit(collision_free_data) first")
    missing = [c for j in gmm.joints_ for c in (f"qd{j}", f"r{j}") if c not in fit.columns]
    if missing:
        raise ValueError(f"fit: lacks column(s) {missing} of the GMM's joints {gmm.joints_}")
    if "in_collision" in fit.columns and fit["in_collision"].astype(bool).any():
        raise ValueError(f"fit: holds {int(fit['in_collision'].astype(bool).sum())} collision sample(s); "
                         "Fig. 4 shows the collision-free fitting data")


def _friction_curve(ax: Axes, qd: np.ndarray, params: StribeckParams, label: str, **style) -> None:
    """The residual friction alone would give, -tau_f(qd), sampled densely near rest where Stribeck bites."""
    near_rest = params.stribeck_velocity * np.linspace(-STRIBECK_SPAN, STRIBECK_SPAN, GRID_POINTS)
    grid = np.unique(np.r_[np.linspace(qd.min(), qd.max(), GRID_POINTS), near_rest[np.abs(near_rest) <= np.abs(qd).max()]])
    ax.plot(grid, -stribeck_torque(grid, params), label=label, **style)


def _mixture_panel(ax: Axes, qd: np.ndarray, r: np.ndarray, mixture, rng: np.random.Generator) -> None:
    """Data (subsampled), log-density contours at the levels enclosing CONTOUR_FRACTIONS, component ellipses."""
    shown = rng.choice(len(qd), MAX_POINTS, replace=False) if len(qd) > MAX_POINTS else np.arange(len(qd))
    ax.scatter(qd[shown], r[shown], s=3, color="tab:blue", alpha=0.45, linewidths=0, rasterized=True)
    pad_x, pad_y = 0.08 * np.ptp(qd), 0.08 * np.ptp(r)
    gx, gy = np.meshgrid(np.linspace(qd.min() - pad_x, qd.max() + pad_x, GRID_POINTS),
                         np.linspace(r.min() - pad_y, r.max() + pad_y, GRID_POINTS))
    density = mixture.score_samples(np.column_stack([gx.ravel(), gy.ravel()])).reshape(gx.shape)
    levels = np.unique(np.quantile(mixture.score_samples(np.column_stack([qd, r])), 1.0 - np.array(CONTOUR_FRACTIONS)))
    contours = ax.contour(gx, gy, density, levels=levels, cmap="viridis", linewidths=1.0)
    ax.clabel(contours, fmt="%.1f", fontsize=7)
    for mean, cov in zip(mixture.means_, mixture.covariances_):
        eigval, eigvec = np.linalg.eigh(cov)
        angle = np.degrees(np.arctan2(eigvec[1, -1], eigvec[0, -1]))
        ax.add_patch(Ellipse(mean, *(2 * SIGMAS * np.sqrt(eigval[::-1])), angle=angle, fill=False, color="k", lw=1.2))
    ax.plot(*mixture.means_.T, "k+", ms=7)
    ax.set_xlim(gx.min(), gx.max())
    ax.set_ylim(gy.min(), gy.max())


def _bic_panel(ax: Axes, bic: np.ndarray, chosen: int, rule: str) -> None:
    """BIC over the candidate K with the chosen K marked (a single candidate: K was fixed)."""
    ks = np.arange(1, len(bic) + 1) if len(bic) > 1 else np.array([chosen])
    at = bic[ks == chosen][0]
    ax.plot(ks, bic, "o-", color="0.3", ms=4)
    ax.plot([chosen], [at], "o", ms=10, mfc="none", mec="tab:red", mew=2, label=f"chosen K ({rule})")
    ax.annotate(f"K = {chosen}", (chosen, at), xytext=(8, 8), textcoords="offset points", ha="left", va="bottom",
                color="tab:red", fontsize=8, bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1})
    ax.set_xticks(ks)
    ax.set_xlabel("components K")
    ax.margins(y=0.25)


def mixtures_figure(fit: pd.DataFrame, gmm: GMMDetector, identified: IdentifiedFriction | None = None) -> Figure:
    """Fig. 4 as a Figure: top row the mixture over the data per joint, bottom row its BIC curve."""
    _check_fit_data(fit, gmm)
    joints = gmm.joints_
    friction = dict(zip(identified.joints_, identified.friction_)) if identified is not None else {}
    fig = Figure(figsize=(WIDTH_IN, 6.6), layout="constrained")
    axes = fig.subplots(2, len(joints), squeeze=False, height_ratios=[2.3, 1])
    rng = np.random.default_rng(SEED)
    rule = "fixed" if gmm.n_components is not None else f"{gmm.component_rule} rule"
    for k, j in enumerate(joints):
        top, bottom = axes[0, k], axes[1, k]
        qd, r = fit[f"qd{j}"].to_numpy(float), fit[f"r{j}"].to_numpy(float)
        _mixture_panel(top, qd, r, gmm.mixtures_[k], rng)
        _friction_curve(top, qd, NOMINAL_FRICTION, "nominal friction", color="tab:orange", ls="--", lw=1.4)
        if j in friction:
            _friction_curve(top, qd, friction[j], "identified friction (ID-f)", color="tab:red", lw=1.4)
        top.set(title=f"joint {j}", xlabel="joint velocity qd (rad/s)")
        _bic_panel(bottom, np.asarray(gmm.bic_[k], float), gmm.n_components_[k], rule)
    axes[0, 0].set_ylabel("residual r (Nm)")
    axes[1, 0].set_ylabel("BIC")
    shown = min(len(fit), MAX_POINTS)
    handles = [Line2D([], [], marker="o", ls="", ms=4, color="tab:blue", alpha=0.6,
                      label=f"excitation data ({shown} of {len(fit)} samples shown)"),
               *axes[0, 0].get_legend_handles_labels()[0], *axes[1, 0].get_legend_handles_labels()[0]]
    percent = "/".join(f"{100 * f:g}" for f in CONTOUR_FRACTIONS)
    handles += [Line2D([], [], color=colormaps["viridis"](0.5),
                       label=f"contours of log density, labelled (enclose {percent} % of data)"),
                Patch(fill=False, edgecolor="k", label=f"component mean (+) and {SIGMAS:g}-sigma ellipse")]
    fig.legend(handles=handles, loc="outside upper center", ncols=3, fontsize=8)
    return fig


def fig4_mixtures(fit: pd.DataFrame, gmm: GMMDetector, path: str | Path,
                  identified: IdentifiedFriction | None = None) -> Path:
    """Fig. 4 analogue: the GMM per joint on the collision-free excitation data ``fit`` (the data ``gmm`` was
    fitted on), with the friction curves (``identified``'s too, if given) and the BIC curve; returns ``path``."""
    return _save(mixtures_figure(fit, gmm, identified), path)


# --- Fig. 5 ---------------------------------------------------------------------------------------------------------


def _episodes(test: pd.DataFrame) -> np.ndarray:
    return test["episode"].to_numpy() if "episode" in test.columns else np.zeros(len(test), int)


def _check_test_data(test: pd.DataFrame, scores: dict[str, np.ndarray], thresholds: dict[str, float]) -> None:
    missing = [c for c in ("t", "in_collision", "f_ext") if c not in test.columns]
    if missing:
        raise ValueError(f"test: lacks column(s) {missing}")
    if not scores:
        raise ValueError("scores: expected at least one detector's scores")
    if set(scores) != set(thresholds):
        raise ValueError(f"scores and thresholds must name the same detectors: scores has {sorted(scores)}, "
                         f"thresholds {sorted(thresholds)}")
    for name, score in scores.items():
        if np.shape(score) != (len(test),):
            raise ValueError(f"scores[{name!r}]: expected one score per row of test ({len(test)},), "
                             f"got shape {np.shape(score)}")
        if not np.all(np.isfinite(score)):
            raise ValueError(f"scores[{name!r}]: {int((~np.isfinite(score)).sum())} non-finite value(s)")
        check_number(f"thresholds[{name!r}]", thresholds[name])


def default_window(test: pd.DataFrame, seconds: float = 8.0, episode: int | None = None) -> tuple[int, float]:
    """(episode, start) of Fig. 5's default window, deterministic: in ``episode`` (default: the first one holding
    both collision and collision-free time, else the first), of the windows of ``seconds`` starting at a sample,
    the one holding the most whole collision intervals (runs of ``in_collision``), ties broken by collision time
    closest to half the window, then by the earliest start."""
    seconds = check_number("seconds", seconds, minimum=0.0, strict=True)
    labels = _episodes(test)
    if episode is None:
        truth = test["in_collision"].to_numpy(bool)
        mixed = [e for e in pd.unique(labels) if 0 < truth[labels == e].mean() < 1]
        episode = mixed[0] if mixed else labels[0]
    rows, t, d = _episode_times(test, episode)
    slack = SLACK * np.median(d)
    end = t[-1] + d[-1]
    starts = t[t + seconds <= end + slack]
    if len(starts) == 0:
        raise ValueError(f"episode {episode}: lasts {end - t[0]:.3g} s, shorter than the window of {seconds:g} s")
    truth = test["in_collision"].to_numpy(bool)[rows]
    intervals = _runs(truth)
    onsets, offsets = t[intervals[:, 0]], t[intervals[:, 1] - 1] + d[intervals[:, 1] - 1]
    whole = (np.searchsorted(offsets, starts + seconds + slack, side="right")
             - np.searchsorted(onsets, starts - slack, side="left"))
    covered = np.r_[0.0, np.cumsum(d * truth)]
    collision = covered[np.searchsorted(t, starts + seconds - slack)] - covered[np.searchsorted(t, starts - slack)]
    best = np.lexsort((starts, np.abs(collision / seconds - 0.5), -np.maximum(whole, 0)))[0]
    return int(episode), float(starts[best])


def _episode_times(test: pd.DataFrame, episode: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows of ``episode``, their times and the durations they stand for."""
    labels = _episodes(test)
    rows = np.flatnonzero(labels == episode)
    if len(rows) == 0:
        raise ValueError(f"episode: {episode!r} is not in the test data (episodes {sorted(pd.unique(labels).tolist())})")
    t = test["t"].to_numpy(float)[rows]
    return rows, t, sample_durations(t)


def _window_rows(test: pd.DataFrame, episode: int, start: float, seconds: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Rows of ``episode`` inside [start, start + seconds), the durations they stand for, and the window's end;
    the window must lie in the episode's data."""
    rows, t, d = _episode_times(test, episode)
    slack = SLACK * np.median(d)
    end = start + seconds
    if start < t[0] - d[0] - slack or end > t[-1] + d[-1] + slack:
        raise ValueError(f"window [{start:g}, {end:g}] s lies outside episode {episode}'s data "
                         f"[{t[0]:g}, {t[-1] + d[-1]:g}] s")
    inside = (t >= start - slack) & (t < end - slack)
    return rows[inside], d[inside], end


def outcome_spans(t: np.ndarray, duration: np.ndarray, alarm: np.ndarray, truth: np.ndarray,
                  end: float) -> dict[str, list[tuple[float, float]]]:
    """(start, width) time spans of TP (alarm and collision), FP (alarm, no collision) and FN (no alarm,
    collision), each sample standing for ``duration`` from its time, clipped at ``end``."""
    masks = {"TP": alarm & truth, "FP": alarm & ~truth, "FN": ~alarm & truth}
    return {kind: _spans(t, duration, mask, end) for kind, mask in masks.items()}


def _spans(t: np.ndarray, duration: np.ndarray, mask: np.ndarray, end: float) -> list[tuple[float, float]]:
    """(start, width) of the runs of ``mask``, each sample standing for ``duration`` from its time, clipped at ``end``."""
    stop = np.minimum(t + duration, end)
    return [(t[lo], stop[hi - 1] - t[lo]) for lo, hi in _runs(mask)]


def _shade(ax: Axes, spans: dict[str, list[tuple[float, float]]]) -> None:
    """Each outcome's spans over the axis' full height, one collection (labelled by outcome) each."""
    for kind, colour in OUTCOMES.items():
        ax.broken_barh(spans[kind], (0, 1), transform=ax.get_xaxis_transform(), color=colour, alpha=0.35,
                       linewidth=0, label=kind)


def _score_panel(ax: Axes, name: str, t: np.ndarray, score: np.ndarray, threshold: float,
                 spans: dict[str, list[tuple[float, float]]]) -> None:
    _shade(ax, spans)
    ax.plot(t, score, color="k", lw=0.7)
    ax.axhline(threshold, color="tab:blue", ls="--", lw=1.4, label="threshold")
    _score_scale(ax, score, threshold)
    seconds = {kind: sum(w for _, w in spans[kind]) for kind in OUTCOMES}
    ax.set_title(f"{name}: threshold {threshold:.3g};  in this window " + ", ".join(f"{k} {s:.2f} s" for k, s in
                 seconds.items()), loc="left", fontsize=8, pad=2)
    ax.set_ylabel(f"{name}\nscore", fontsize=8)


def _score_scale(ax: Axes, score: np.ndarray, threshold: float) -> None:
    """A log axis when the score peaks at least LOG_DECADES decades above a positive threshold, so both the peaks
    and the threshold crossings stay visible; it reaches as many decades below the threshold at the most (lower
    scores are clipped: they are below it, which is all the figure says of them), or, where the score reaches
    zero or below, a symmetric-log axis linear up to the threshold and clipped at minus it."""
    if not (threshold > 0 and np.log10(score.max() / threshold) >= LOG_DECADES):
        return
    if score.min() > 0:
        ax.set_yscale("log")
        ax.set_ylim(bottom=max(score.min(), threshold / 10**LOG_DECADES))
    else:  # negative scores are below the threshold too: clipped at minus it, in the linear part
        ax.set_yscale("symlog", linthresh=threshold)
        ax.set_ylim(bottom=-threshold)
        decades = range(int(np.ceil(np.log10(threshold))), int(np.floor(np.log10(score.max()))) + 1)
        ax.set_yticks([0.0, *(10.0**k for k in decades)])  # the default ticks crowd the small panel
        ax.yaxis.set_minor_locator(NullLocator())


def window_figure(test: pd.DataFrame, scores: dict[str, np.ndarray], thresholds: dict[str, float],
                  start: float | None = None, seconds: float = 8.0, episode: int | None = None) -> Figure:
    """Fig. 5 as a Figure: velocities, true force, then one row per detector, on a shared time axis."""
    _check_test_data(test, scores, thresholds)
    seconds = check_number("seconds", seconds, minimum=0.0, strict=True)
    if start is None:
        episode, start = default_window(test, seconds, episode)
    elif episode is None:
        episode = int(_episodes(test)[0])
    rows, duration, end = _window_rows(test, episode, check_number("start", start), seconds)
    window = test.iloc[rows]
    t = window["t"].to_numpy(float)
    truth = window["in_collision"].to_numpy(bool)
    joints = [c for c in window.columns if c.startswith("qd") and c[2:].isdigit()]
    fig = Figure(figsize=(WIDTH_IN, 1.9 * 2 + 1.05 * len(scores) + 0.5), layout="constrained")
    axes = fig.subplots(2 + len(scores), 1, sharex=True, height_ratios=[1.8, 1.4] + [1.0] * len(scores))
    for column, colour in zip(joints, _colours(len(joints))):
        axes[0].plot(t, window[column], lw=1.0, color=colour, label=f"qd, joint {column[2:]}")
    axes[0].set_ylabel("joint velocity\nqd (rad/s)", fontsize=8)
    axes[1].broken_barh(_spans(t, duration, truth, end), (0, 1), transform=axes[1].get_xaxis_transform(),
                        color="0.85", linewidth=0, label=f"ground truth: in collision (> {COLLISION_THRESHOLD:g} N)")
    axes[1].plot(t, window["f_ext"], color="k", lw=1.0, label="true external force |F|")
    axes[1].axhline(COLLISION_THRESHOLD, color="k", ls=":", lw=1.0, label=f"{COLLISION_THRESHOLD:g} N")
    axes[1].set_ylabel("external force\n|F| (N)", fontsize=8)
    for ax, (name, score) in zip(axes[2:], scores.items()):
        shown, threshold = np.asarray(score, float)[rows], float(thresholds[name])
        _score_panel(ax, name, t, shown, threshold, outcome_spans(t, duration, shown >= threshold, truth, end))
    axes[-1].set_xlim(start, end)
    axes[-1].set_xlabel(f"time t (s) in episode {episode}")
    handles = [*axes[0].get_legend_handles_labels()[0], *axes[1].get_legend_handles_labels()[0],
               *(Patch(color=c, alpha=0.35, label=k) for k, c in
                 zip(("TP: alarm, collision", "FP: alarm, no collision", "FN: no alarm, collision"), OUTCOMES.values())),
               Line2D([], [], color="tab:blue", ls="--", lw=1.4, label="threshold (alarm: score >= threshold)")]
    fig.legend(handles=handles, loc="outside upper center", ncols=4, fontsize=8)
    return fig


def fig5_window(test: pd.DataFrame, scores: dict[str, np.ndarray], thresholds: dict[str, float], path: str | Path,
                start: float | None = None, seconds: float = 8.0, episode: int | None = None) -> Path:
    """Fig. 5 analogue: ``seconds`` of ``test`` from ``start`` in ``episode`` (``start`` None: ``default_window``
    in ``episode``; ``episode`` None with a ``start``: the first episode), each detector's score (one per row of
    ``test``) against its threshold, TP/FP/FN time shaded; returns ``path``."""
    return _save(window_figure(test, scores, thresholds, start, seconds, episode), path)


def tp_thresholds(test: pd.DataFrame, scores: dict[str, np.ndarray], target: float = TARGET_TP) -> dict[str, float]:
    """Each detector's threshold reaching TP rate ``target`` on all of ``test`` (the leaderboard's choice)."""
    weight = sample_durations(test["t"].to_numpy(float), _episodes(test))
    truth = test["in_collision"].to_numpy(bool)
    return {name: roc(score, truth, weight).threshold_at_tp(target) for name, score in scores.items()}


# --- Fig. 6 ---------------------------------------------------------------------------------------------------------


def fp_on_grid(curves: list[Roc]) -> np.ndarray:
    """Each arm's FP rate at each TP rate of ``TPR_GRID`` (arms x grid), for vertical averaging."""
    if not curves:
        raise ValueError("curves: expected at least one arm's ROC")
    return np.array([[c.fp_at_tp(t) if t > 0 else 0.0 for t in TPR_GRID] for c in curves])


def roc_band(curves: list[Roc], confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(mean, low, high) FP rate over arms at each TP rate of ``TPR_GRID``: the vertical average and its
    percentile-bootstrap confidence interval over arms (None, None with a single arm)."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: expected a level in (0, 1), got {confidence!r}")
    fp = fp_on_grid(curves)
    if len(curves) == 1:
        return fp[0], None, None
    ci = bootstrap((fp,), np.mean, axis=0, vectorized=True, confidence_level=confidence, method="percentile",
                   n_resamples=BOOTSTRAP_RESAMPLES, rng=np.random.default_rng(SEED)).confidence_interval
    return fp.mean(axis=0), ci.low, ci.high


def _roc_axes(ax: Axes) -> None:
    ax.axhline(TARGET_TP, color="0.5", ls="--", lw=0.8)
    ax.plot([0, 1], [0, 1], color="0.75", lw=0.8)
    ax.set(xlim=(0, 1), ylim=(0, 1), aspect="equal")


def roc_band_figure(rocs: dict[str, list[Roc]], confidence: float = 0.95) -> Figure:
    """Fig. 6 as a Figure: left, every detector's mean ROC; right, one small panel per detector with its band."""
    if not rocs:
        raise ValueError("rocs: expected at least one detector")
    bands = {name: roc_band(curves, confidence) for name, curves in rocs.items()}
    headline = {name: float(np.mean([c.fp_at_tp(TARGET_TP) for c in curves])) for name, curves in rocs.items()}
    order = sorted(bands, key=headline.get)
    colour = dict(zip(order, _colours(len(order))))
    arms = sorted({len(c) for c in rocs.values()})
    cols = int(np.ceil(np.sqrt(len(order))))
    rows = int(np.ceil(len(order) / cols))
    fig = Figure(figsize=(WIDTH_IN, max(5.2, 1.9 * rows + 0.9)), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=[1, 1])
    ax = left.subplots()
    for name in order:
        mean = bands[name][0]
        ax.plot(mean, TPR_GRID, lw=1.8, color=colour[name],
                label=f"{name}: FP {100 * headline[name]:.1f} % at {100 * TARGET_TP:g} % TP")
    _roc_axes(ax)
    ax.set(xlabel="FP rate (by duration)", ylabel="TP rate (by duration)")
    ax.legend(loc="lower right", fontsize=7)
    ax.set_title(f"ROC, mean over {'/'.join(map(str, arms))} arms (vertical averaging)" if arms[-1] > 1
                 else "ROC (1 arm)", fontsize=10)
    small = right.subplots(rows, cols, sharex=True, sharey=True, squeeze=False).ravel()
    for panel, name in zip(small, order):
        mean, low, high = bands[name]
        if low is not None:
            panel.fill_betweenx(TPR_GRID, low, high, color=colour[name], alpha=0.3, linewidth=0, label="band")
        panel.plot(mean, TPR_GRID, lw=1.3, color=colour[name])
        _roc_axes(panel)
        panel.set_title(name if low is not None else f"{name} (1 arm: no band)", fontsize=8)
        panel.tick_params(labelsize=7)
    for panel in small[len(order):]:
        panel.set_visible(False)
    right.supxlabel("FP rate", fontsize=8)
    right.supylabel("TP rate", fontsize=8)
    right.suptitle(f"mean and {100 * confidence:g} % CI of the mean over arms (percentile bootstrap)" if arms[-1] > 1
                   else "per detector (1 arm: no confidence band)", fontsize=9)
    return fig


def fig6_roc_band(rocs: dict[str, list[Roc]], path: str | Path, confidence: float = 0.95) -> Path:
    """Fig. 6 analogue: per detector (``rocs``: its per-arm ROCs) the mean ROC over arms with a ``confidence``
    percentile-bootstrap band over arms, the 90 % TP line and the diagonal; returns ``path``."""
    return _save(roc_band_figure(rocs, confidence), path)
