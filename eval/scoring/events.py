"""Event-level figures: each push detected or missed and how fast, false alarms per minute, breakdowns.

A push's ground-truth interval is where it holds the force above 1.5 N (``in_collision`` with its
``push_id``). It is detected if the alarm is on at any sample of that interval; the delay runs from
the interval's onset to the first such sample (0 if the alarm was already on). A false alarm is an
alarm that rises (or is up at the start of an episode) outside every collision; false alarms per
minute count them against the collision-free time. Rows of an episode are taken to be contiguous
and in time order, as datasets store them. A log without a ``push_id`` column (a user's recording)
has one push per run of consecutive ``in_collision`` samples of an episode.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from eval.scoring.metrics import detection_rates


def push_events(data: pd.DataFrame, alarm: np.ndarray) -> pd.DataFrame:
    """One row per push that reached the ground-truth threshold: episode, push_id, kind, target,
    onset (s), detected, delay_ms (NaN if missed)."""
    columns = ["episode", "push_id", "kind", "target", "onset", "detected", "delay_ms"]
    episode = data["episode"].to_numpy() if "episode" in data else np.zeros(len(data), int)
    push_id, t = data["push_id"].to_numpy(), data["t"].to_numpy(dtype=float)
    rows = np.flatnonzero(data["in_collision"].to_numpy(bool) & (push_id >= 0))
    if not len(rows):
        return pd.DataFrame([], columns=columns)
    # Each push's samples in time order, pushes sorted by (episode, push_id): a push may dip below the threshold
    # and rise again, so its samples need not be contiguous. Vectorised: a groupby with a row per push costs more
    # than the scoring of a detector on bench-v2's 90 000 test rows.
    rows = rows[np.lexsort((rows, push_id[rows], episode[rows]))]
    key_changes = (np.diff(episode[rows]) != 0) | (np.diff(push_id[rows]) != 0)
    first = rows[np.r_[True, key_changes]]
    starts = np.flatnonzero(np.r_[True, key_changes])
    alarmed = np.asarray(alarm, bool)[rows]
    position = np.where(alarmed, np.arange(len(rows)), len(rows))
    first_alarm = np.minimum.reduceat(position, starts)
    ends = np.r_[starts[1:], len(rows)]
    detected = first_alarm < ends
    onset = t[first]
    hit_time = t[rows[np.minimum(first_alarm, len(rows) - 1)]]
    labels = {name: data[column].iloc[first].astype(str).to_numpy() if column in data else np.full(len(first), "")
              for name, column in (("kind", "push_kind"), ("target", "push_target"))}
    return pd.DataFrame({"episode": episode[first], "push_id": push_id[first].astype(int), **labels, "onset": onset,
                         "detected": detected, "delay_ms": np.where(detected, 1000.0 * (hit_time - onset), np.nan)},
                        columns=columns)


def false_alarms_per_minute(data: pd.DataFrame, alarm: np.ndarray, weight: np.ndarray) -> float:
    """Alarms rising outside collisions, per minute of collision-free time."""
    alarm, truth = np.asarray(alarm, bool), data["in_collision"].to_numpy(bool)
    episode = data["episode"].to_numpy() if "episode" in data else np.zeros(len(data))
    first = np.r_[True, episode[1:] != episode[:-1]]
    rising = alarm & (first | ~np.r_[False, alarm[:-1]])
    free_minutes = weight[~truth].sum() / 60.0
    return float((rising & ~truth).sum() / free_minutes) if free_minutes > 0 else float("nan")


def breakdown(data: pd.DataFrame, alarm: np.ndarray, weight: np.ndarray, events: pd.DataFrame,
              by: str) -> pd.DataFrame:
    """TP rate (by duration), event recall and median delay per push ``kind`` or ``target``."""
    column = {"kind": "push_kind", "target": "push_target"}[by]
    truth = data["in_collision"].to_numpy(bool)
    labels = data[column][truth].astype(str).to_numpy()  # collision rows only: the labels of the rest go unused
    alarm, weight = np.asarray(alarm, bool)[truth], weight[truth]
    rows = []
    for label in sorted(set(labels)):
        mine = labels == label
        tp = weight[alarm & mine].sum() / weight[mine].sum()
        ev = events[events[by] == label]
        rows.append({by: label, "collision_s": float(weight[mine].sum()), "tp_rate": float(tp), "pushes": len(ev),
                     **event_stats(ev)})
    return pd.DataFrame(rows)


def event_stats(events: pd.DataFrame) -> dict[str, float]:
    """Share of pushes detected and the median delay of those detected (NaN where there are none)."""
    return {"event_recall": float(events.detected.mean()) if len(events) else np.nan,
            "median_delay_ms": float(events.delay_ms.median()) if len(events) and events.detected.any() else np.nan}


def labelled_runs(data: pd.DataFrame) -> np.ndarray:
    """A push id per sample from the labels alone: runs of consecutive ``in_collision`` samples of an
    episode numbered 0, 1, ... in order, -1 outside them."""
    truth = data["in_collision"].to_numpy(bool)
    episode = data["episode"].to_numpy() if "episode" in data else np.zeros(len(data))
    first = np.r_[True, episode[1:] != episode[:-1]]
    onset = truth & (first | ~np.r_[False, truth[:-1]])
    return np.where(truth, np.cumsum(onset) - 1, -1)


def events_of(data: pd.DataFrame, alarm: np.ndarray) -> pd.DataFrame:
    """``push_events``, with pushes taken from ``labelled_runs`` in data without a ``push_id`` column."""
    return push_events(data if "push_id" in data else data.assign(push_id=labelled_runs(data)), alarm)


def alarm_summary(data: pd.DataFrame, alarm: np.ndarray, weight: np.ndarray,
                  events: pd.DataFrame | None = None) -> dict[str, float]:
    """TP and FP rates, event recall, median delay and false alarms per minute of one alarm signal
    (``events``: its push events if already computed; the event figures are NaN without collisions)."""
    tp, fp = detection_rates(alarm, data["in_collision"].to_numpy(bool), weight)
    return {"tp_rate": tp, "fp_rate": fp, **event_stats(events_of(data, alarm) if events is None else events),
            "false_alarms_per_min": false_alarms_per_minute(data, alarm, weight)}
