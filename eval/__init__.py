"""Duration-based scoring (Eq. 14), event figures, the standard benchmark and its leaderboard."""

from eval.benchmark import BENCHMARKS, BenchmarkSpec
from eval.events import alarm_summary, breakdown, event_stats, false_alarms_per_minute, push_events
from eval.leaderboard import Evaluation, LeaderboardResult, evaluate, run_leaderboard
from eval.metrics import Roc, detection_rates, roc, sample_durations
from eval.report import write_outputs

__all__ = ["BENCHMARKS", "BenchmarkSpec", "Evaluation", "LeaderboardResult", "Roc", "alarm_summary", "breakdown",
           "event_stats",
           "detection_rates", "evaluate", "false_alarms_per_minute", "push_events", "roc", "run_leaderboard",
           "sample_durations", "write_outputs"]
