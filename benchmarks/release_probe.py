"""How GMM-lp-release's two filters and its fast detector were chosen: on tuning arms, never on a test score.

    python benchmarks/release_probe.py [--arms 900-915] [--jobs 0] [--lead | --decay | --step | --zero | --short | --onset]

``detectors.release.FastRelease`` scores min(z_slow, z_fast): a slow low-passed detector must see a contact for an
alarm to start, and a fast one ends it. This runs bench-v2's protocol (the paper tier, its pushes, the observable
headline) on as-built tuning arms that bench-v2 never runs (by default 16: the first 6, the benchmark scripts'
``TUNING_ARMS``, left one candidate's failure unseen) and prints FP at 90 % TP and the median delay of
- GMM-lp on one filter of 10, 15, 20, 30 or 50 ms (the registered GMM-lp);
- release detectors of two GMM-lp, slow 50 or 100 ms, fast 5, 7.5, 10, 15, 20 or 30 ms (5-10 ms added on 2026-12-21);
- at 50 and 20 ms, a fast TR or ID-f, and two TRs;
- with ``--lead``, the release by the observer's inverse (``fp_after_push.Lead``: the disturbance the residual
  follows, r + (dr/dt) / K_O, without the observer's 20 ms lag): a fast TR on it low-passed at 5, 10 or 15 ms (and
  at 10 ms with half the lead, 2 K_O), a fast GMM at 10 or 15 ms, a fast ID-f at 10 ms (probes, not registered).
The registered GMM-lp-release (50 / 15 ms) is the lowest mean FP at 90 % TP over the arms, candidates within 0.05
points of the best counting as tied and the shortest median delay among them winning.

With ``--decay`` it runs instead GMM-lp-release beside the candidates for GMM-lp-decay (``detectors.free_decay``: the
fast filter restarted where the observer's free decay fits the last 10-40 ms better than a held contact, by a
log-likelihood ratio above a level): the restart on GMM-lp-release's fast part at levels 4, 8, 16 and 32; with a fast
part of 20 or 30 ms (level 8); on a single GMM-lp of 20 or 50 ms (level 8). The registered GMM-lp-decay is chosen by
the same rule.

With ``--step`` it runs GMM-lp-release and GMM-lp-decay beside the candidates for GMM-lp-step (the same test against
the observer's response to a step of the disturbance, b + c exp(-K_O (t - t_0)), the filter restarted at b, the
disturbance now): levels 4, 8, 16 and 32 over the 10, 20 and 40 ms windows; level 8 over 20 and 40 ms, and over 10,
20, 40 and 80 ms. The registered GMM-lp-step is chosen by the same rule.

With ``--zero`` it runs GMM-lp-release and GMM-lp-decay beside the same free-decay test restarting the filter at zero,
the disturbance a free decay implies (``target="zero"``), at levels 4, 8, 16, 32 and 64. With ``--short`` it runs them
beside the test with a first window of 6 or 4 ms before the 10, 20 and 40 ms ones, restarting at the present value
(levels 4, 8 and 16 with 6 ms; 8 with 4 ms) or at zero (8, 16 and 32 with 6 ms; 16 with 4 ms).

With ``--onset`` it runs GMM-lp-decay beside a fast onset (``FastOnset``): joint i's score is max(min(z_slow_i,
z_fast_i), z_fast_i - margin), so that a contact the fast part alone sees by ``margin`` units above the slow part's
need starts the alarm without waiting for the 50 ms filter; margins 1, 2, 4, 8 and 16. Its question: how much of the
release rows' median delay (36 ms, against the GMM's 2 ms + 20 that issue 17 asks for) is the slow filter's? On arms
900-915 (2026-12-25, 4 min with the rollouts cached): 0.46 % [32.5 ms], 0.45 [34.1], 0.45 [35.4], 0.45 [35.7], 0.45
[35.7], against GMM-lp-decay's 0.45 [35.7]: 3 ms at most. The delay is the fast filter's and the observer's.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from fp_after_push import Lead  # this script's directory is on the path

from detectors import (
    FastRelease,
    FreeDecayLowPassedGMM,
    FreeDecayRelease,
    GMMDetector,
    IdentifiedFriction,
    LowPassedGMM,
    LowPassedIDf,
    LowPassedTR,
    TotalResidual,
)
from detectors.base import Detector
from eval.bench.rollouts import ensure_rollouts
from eval.bench.specs import ArmRuns, tuning_spec
from eval.cache_dirs import rollout_cache
from eval.cli.common import candidate_rows, print_over_arms, tuning_parser
from eval.parallel import parallel_map
from gmmcd_env.control.observer import DEFAULT_GAIN

SLOW, FAST = (0.05, 0.1), (0.005, 0.0075, 0.01, 0.015, 0.02, 0.03)  # s
SINGLE = (0.01, 0.015, 0.02, 0.03, 0.05)  # s
ARMS = tuple(range(900, 916))
LEVELS = (4.0, 8.0, 16.0, 32.0)  # the free-decay test's log-likelihood ratios


def decay_candidates() -> dict[str, Detector]:
    """GMM-lp-release and the candidates for GMM-lp-decay, by name."""
    out: dict[str, Detector] = {"GMM-lp-release": FastRelease()}
    for level in LEVELS:
        name = f"GMM-lp 50 / restarted 15 ms, level {level:g}"
        out[name + (" (registered)" if level == 4.0 else "")] = FreeDecayRelease(fast=FreeDecayLowPassedGMM(level=level))
    for fast in (0.02, 0.03):
        out[f"GMM-lp 50 / restarted {fast * 1e3:.0f} ms, level 8"] = FreeDecayRelease(
            fast=FreeDecayLowPassedGMM(time_constant=fast, level=8.0))
    for single in (0.02, 0.05):
        out[f"restarted GMM-lp {single * 1e3:.0f} ms alone, level 8"] = FreeDecayLowPassedGMM(time_constant=single,
                                                                                            level=8.0)
    return out


def step_candidates() -> dict[str, Detector]:
    """GMM-lp-release, GMM-lp-decay and the candidates for GMM-lp-step, by name."""
    out: dict[str, Detector] = {"GMM-lp-release": FastRelease(), "GMM-lp-decay": FreeDecayRelease()}
    for level in LEVELS:
        out[f"GMM-lp 50 / stepped 15 ms, level {level:g}"] = FreeDecayRelease(
            fast=FreeDecayLowPassedGMM(level=level, target="level"))
    for windows in ((0.02, 0.04), (0.01, 0.02, 0.04, 0.08)):
        out[f"GMM-lp 50 / stepped 15 ms, level 8, windows {'/'.join(f'{w * 1e3:.0f}' for w in windows)} ms"] = (
            FreeDecayRelease(fast=FreeDecayLowPassedGMM(level=8.0, windows=windows, target="level")))
    return out


def zero_candidates() -> dict[str, Detector]:
    """GMM-lp-release, GMM-lp-decay and the candidates for GMM-lp-zero, by name."""
    out: dict[str, Detector] = {"GMM-lp-release": FastRelease(), "GMM-lp-decay": FreeDecayRelease()}
    for level in (*LEVELS, 64.0):
        out[f"GMM-lp 50 / zeroed 15 ms, level {level:g}"] = FreeDecayRelease(
            fast=FreeDecayLowPassedGMM(level=level, target="zero"))
    return out


def short_window_candidates() -> dict[str, Detector]:
    """GMM-lp-release, GMM-lp-decay and the free-decay test with a shorter first window, restarting at the present
    value or at zero, by name."""
    out: dict[str, Detector] = {"GMM-lp-release": FastRelease(), "GMM-lp-decay": FreeDecayRelease()}
    for first, target, levels in ((0.006, "present", (4.0, 8.0, 16.0)), (0.006, "zero", (8.0, 16.0, 32.0)),
                                  (0.004, "present", (8.0,)), (0.004, "zero", (16.0,))):
        for level in levels:
            out[f"GMM-lp 50 / {target} 15 ms, windows {first * 1e3:g}/10/20/40 ms, level {level:g}"] = FreeDecayRelease(
                fast=FreeDecayLowPassedGMM(level=level, windows=(first, 0.01, 0.02, 0.04), target=target))
    return out


class FastOnset(FreeDecayRelease):
    """GMM-lp-decay whose fast part alone also starts an alarm, ``margin`` units above its own level (``--onset``)."""

    def __init__(self, slow=None, fast=None, threshold: float | None = None, fit_quantile: float = 0.99,
                 margin: float = 2.0):
        super().__init__(slow, fast, threshold, fit_quantile)
        self.margin = margin

    def _combine(self, slow, fast):
        fast_median, fast_unit = self.units_[1]
        return np.maximum(super()._combine(slow, fast), (fast - fast_median) / fast_unit - self.margin)


def onset_candidates() -> dict[str, Detector]:
    """GMM-lp-decay and the fast onsets, by name."""
    out: dict[str, Detector] = {"GMM-lp-decay": FreeDecayRelease()}
    for margin in (1.0, 2.0, 4.0, 8.0, 16.0):
        out[f"GMM-lp-decay, fast onset at {margin:g} units"] = FastOnset(margin=margin)
    return out


def candidates(lead: bool = False) -> dict[str, Detector]:
    """GMM-lp and the release detectors the module docstring lists, by name (``lead``: with the lead probes)."""
    out: dict[str, Detector] = {f"GMM-lp {tc * 1e3:.0f} ms": LowPassedGMM(time_constant=tc) for tc in SINGLE}
    for slow in SLOW:
        for fast in FAST:
            name = f"GMM-lp {slow * 1e3:.0f} / GMM-lp {fast * 1e3:g} ms"
            out[name + (" (registered)" if (slow, fast) == (0.05, 0.015) else "")] = FastRelease(
                LowPassedGMM(time_constant=slow), LowPassedGMM(time_constant=fast))
    out["GMM-lp 50 / TR-lp 20 ms"] = FastRelease(fast=LowPassedTR(time_constant=0.02))
    out["GMM-lp 50 / ID-f-lp 20 ms"] = FastRelease(fast=LowPassedIDf(time_constant=0.02))
    out["TR-lp 50 / TR-lp 20 ms"] = FastRelease(LowPassedTR(), LowPassedTR(time_constant=0.02))
    if lead:
        for tc in (0.005, 0.01, 0.015):
            out[f"GMM-lp 50 / TR-lead {tc * 1e3:.0f} ms"] = FastRelease(fast=Lead(TotalResidual(), tc))
        out["GMM-lp 50 / TR-lead 10 ms (2 K_O)"] = FastRelease(fast=Lead(TotalResidual(), 0.01, gain=2 * DEFAULT_GAIN))
        for tc in (0.01, 0.015):
            out[f"GMM-lp 50 / GMM-lead {tc * 1e3:.0f} ms"] = FastRelease(fast=Lead(GMMDetector(), tc))
        out["GMM-lp 50 / ID-f-lead 10 ms"] = FastRelease(fast=Lead(IdentifiedFriction(), 0.01))
    return out


def arm_rows(arm: ArmRuns, paths: dict, headline: str, lead: bool = False, decay: bool = False,
             step: bool = False, zero: bool = False, short: bool = False, onset: bool = False) -> list[dict]:
    """Every candidate's FP at 90 % TP and median delay on one arm (a worker's task)."""
    chosen = (onset_candidates() if onset else short_window_candidates() if short else zero_candidates() if zero
              else step_candidates() if step else decay_candidates() if decay else candidates(lead))
    return candidate_rows(arm, paths, headline, chosen)


def main() -> None:
    parser = tuning_parser(__doc__.splitlines()[0])
    parser.set_defaults(arms=ARMS)
    kind = parser.add_mutually_exclusive_group()
    kind.add_argument("--lead", action="store_true", help="also the release by the observer's inverse (probes)")
    kind.add_argument("--decay", action="store_true", help="instead, the candidates for GMM-lp-decay")
    kind.add_argument("--step", action="store_true", help="instead, the candidates for GMM-lp-step")
    kind.add_argument("--zero", action="store_true", help="instead, the candidates for GMM-lp-zero")
    kind.add_argument("--short", action="store_true", help="instead, the free-decay test with a shorter first window")
    kind.add_argument("--onset", action="store_true", help="instead, GMM-lp-decay with a fast onset")
    args = parser.parse_args()
    spec = tuning_spec(args.arms)
    arms = spec.arms()
    paths = ensure_rollouts([run for arm in arms for run in (*arm.fit, *arm.test)], rollout_cache(), args.jobs)
    per_arm = parallel_map(arm_rows, [(arm, paths, spec.headline, args.lead, args.decay, args.step, args.zero,
                                          args.short, args.onset)
                                         for arm in arms], args.jobs)
    print_over_arms(pd.DataFrame([row for rows in per_arm for row in rows]),
                    f"bench-v2's protocol on arms {list(args.arms)}: mean over arms (FP@TP90 on observable time)")


if __name__ == "__main__":
    main()
