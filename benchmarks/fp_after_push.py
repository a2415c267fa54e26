"""Where the best rows' false positives lie, and whether undoing the observer's lag removes them.

    python benchmarks/fp_after_push.py [--arms 900-905] [--jobs 0] [--since]

At 90 % TP the ``-lp`` rows' false-positive time could be spread over free motion or sit just after the pushes,
where the residual still decays: the momentum observer follows the disturbance with a first-order lag of
1/K_O = 20 ms (dr/dt = K_O (tau_dist - r); ``gmmcd_env.control.observer``) and the rows' low-pass adds 50 ms.
This runs bench-v2's protocol (the paper tier, its pushes, the observable headline) on as-built tuning arms
that bench-v2 never runs and prints, per detector, FP at 90 % TP and how much of the collision-free time it
alarms on lies within 0.1 s and 0.1-0.3 s after a push, within 0.1 s before one, and elsewhere; and of the first,
how much has the push still acting below the label's 1.5 N, and how much has its force gone after a hard push
(``PushConfig``'s fast onsets and releases).

It then tries the observer's inverse: the disturbance the residual follows is, by the observer's own step,
tau_hat_k = r_{k-1} + (r_k - r_{k-1}) / (K_O dt_k). The ``-lead`` probes are TR-lp and GMM-lp on tau_hat in
place of r, the lead at the observer's K_O (the full inverse) and at 2 K_O (half of it), before the low-pass.
They are probes on tuning arms only, not registered rows. GMM-lp-release (``detectors.release``) and GMM-lp-decay
(``detectors.free_decay``), the rows built on what this script found, are measured beside them.

With ``--since`` it runs GMM-lp, GMM-lp-release and GMM-lp-decay only and splits their false-positive time finer, by
the time since the push's label ended (``SINCE``, in ms): a test that must see the residual decay after a release
cannot end the alarm in the first samples after it.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from detectors import FastRelease, FreeDecayRelease, GMMDetector, LowPassed, LowPassedGMM, LowPassedTR, TotalResidual
from detectors.base import joint_indices, sample_scores, sample_steps
from eval.bench.rollouts import arm_frames
from eval.bench.specs import tuning_spec
from eval.cache_dirs import rollout_cache
from eval.cli.common import print_over_arms, tuning_parser
from eval.scoring.evaluation import evaluate
from gmmcd_env.control.observer import DEFAULT_GAIN
from gmmcd_env.core.durations import sample_durations

AFTER, LATE_AFTER, BEFORE = 0.1, 0.3, 0.1  # s: the windows around a push the false-positive time is split into
SINCE = (0.0, 0.002, 0.006, 0.01, 0.02, 0.04, 0.1, 0.3, np.inf)  # s: --since's finer split, after a push


def disturbance_estimate(r: np.ndarray, step: np.ndarray, gain: float) -> np.ndarray:
    """tau_hat_k = r_{k-1} + (r_k - r_{k-1}) / (gain dt_k), r itself at an episode's first row (``step`` 0)."""
    previous = np.roll(r, 1, axis=0)
    start = step == 0.0
    previous[start] = r[start]
    rate = np.divide(r - previous, gain * step[:, None], out=np.zeros_like(r), where=~start[:, None])
    return previous + rate


class Lead(LowPassed):
    """A low-passed row on the disturbance estimate with ``gain`` instead of the residual (offline scoring only)."""

    def __init__(self, detector=None, time_constant: float = 0.05, gain: float = DEFAULT_GAIN):
        super().__init__(detector, time_constant)
        self.gain = gain

    def _smooth(self, data: pd.DataFrame, joints: list[int] | None = None) -> pd.DataFrame:
        joints = joint_indices(data, self.signals) if joints is None else joints
        columns = [f"r{i}" for i in joints]
        data = data.copy()
        data[columns] = disturbance_estimate(data[columns].to_numpy(dtype=float),
                                             sample_steps(data, "Lead", "the residual's rate"), self.gain)
        return super()._smooth(data, joints)


def time_to_pushes(t: np.ndarray, episode: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row: seconds since the last collision sample of its episode, and until the next (inf: none)."""
    since, until = np.full(len(t), np.inf), np.full(len(t), np.inf)
    for e in np.unique(episode):
        rows = np.flatnonzero(episode == e)
        hit = rows[truth[rows]]
        if not len(hit):
            continue
        last = np.searchsorted(t[hit], t[rows], side="right") - 1  # the last collision sample at or before
        since[rows[last >= 0]] = t[rows][last >= 0] - t[hit][last[last >= 0]]
        nxt = np.searchsorted(t[hit], t[rows], side="left")
        until[rows[nxt < len(hit)]] = t[hit][nxt[nxt < len(hit)]] - t[rows][nxt < len(hit)]
    return since, until


def since_shares(false: np.ndarray, weight: np.ndarray, since: np.ndarray, free: float) -> dict[str, float]:
    """The false-positive time's share of the collision-free time (%) in each of ``SINCE``'s bins after a push."""
    return {f"{a * 1e3:g}-{b * 1e3:g} ms %": 100 * weight[false & (since >= a) & (since < b)].sum() / free
            for a, b in zip(SINCE[:-1], SINCE[1:])}


def main() -> None:
    parser = tuning_parser(__doc__.splitlines()[0])
    parser.add_argument("--since", action="store_true", help="the registered rows only, split by time since a push")
    args = parser.parse_args()
    spec = tuning_spec(args.arms)
    detectors = {"TR-lp": LowPassedTR(), "GMM-lp": LowPassedGMM(), "GMM-lp-release": FastRelease(),
                 "GMM-lp-decay": FreeDecayRelease(),
                 "TR-lead (K_O)": Lead(TotalResidual()), "TR-lead (2 K_O)": Lead(TotalResidual(), gain=2 * DEFAULT_GAIN),
                 "GMM-lead (K_O)": Lead(GMMDetector()), "GMM-lead (2 K_O)": Lead(GMMDetector(), gain=2 * DEFAULT_GAIN)}
    if args.since:
        detectors = {name: detectors[name] for name in ("GMM-lp", "GMM-lp-release", "GMM-lp-decay")}
    rows = []
    for arm, fit, test in arm_frames(spec.arms(), rollout_cache(), args.jobs):
        for name, detector in detectors.items():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                evaluation = evaluate(name, detector, fit, test, spec.headline)
            # the rows the headline counts: its threshold's alarms on collision-free time
            score = sample_scores(evaluation.model, test)
            truth = test["in_collision"].to_numpy(bool)
            weight = sample_durations(test["t"].to_numpy(), test["episode"].to_numpy())
            since, until = time_to_pushes(test["t"].to_numpy(), test["episode"].to_numpy(), truth)
            false = (score >= evaluation.threshold) & ~truth
            free = weight[~truth].sum()
            still_pushed = test["f_ext"].to_numpy() > 0.0  # a push below the label's 1.5 N, still acting
            last_kind = test["push_kind"].astype(str).replace("", np.nan).ffill().to_numpy()  # the latest push's
            if args.since:
                share = since_shares(false, weight, since, free)
            else:
                share = {f"{label} %": 100 * weight[false & where].sum() / free for label, where in (
                    ("after <0.1 s", since < AFTER), ("of which force > 0", (since < AFTER) & still_pushed),
                    ("of which force gone, after a hard push", (since < AFTER) & ~still_pushed & (last_kind == "hard")),
                    ("after 0.1-0.3 s", (since >= AFTER) & (since < LATE_AFTER)),
                    ("before <0.1 s", (until < BEFORE) & (since >= LATE_AFTER)),
                    ("elsewhere", (since >= LATE_AFTER) & (until >= BEFORE)))}
            rows.append({"arm": arm.arm_seed, "detector": name, "FP@TP90 %": 100 * evaluation.summary["fp_at_tp90"],
                         **share, "median delay ms": evaluation.summary["median_delay_ms"]})
        print(f"arm {arm.arm_seed} done", flush=True)
    print_over_arms(pd.DataFrame(rows), f"bench-v2's protocol on arms {list(args.arms)}: mean over arms (FP@TP90 on "
                    "observable time; the shares are of collision-free time, at the FP@TP90 threshold, which also "
                    "counts unobservable collision time as neither)")


if __name__ == "__main__":
    main()
