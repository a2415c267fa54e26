"""eval.scoring.events: pushes detected or missed, delays, false alarms per minute, breakdowns."""

import numpy as np
import pandas as pd
import pytest

from eval import alarm_summary, breakdown, detection_rates, false_alarms_per_minute, push_events, sample_durations


def _timeline(n=80, period=0.01):
    t = np.arange(n) * period
    return pd.DataFrame({"episode": 0, "t": t, "in_collision": False, "push_id": -1})


def test_push_events_delay_and_miss():
    """One push detected 30 ms into its collision, one never; alarms outside the interval do not count."""
    data = _timeline()
    data.loc[10:20, ["in_collision", "push_id"]] = [True, 0]
    data.loc[40:50, ["in_collision", "push_id"]] = [True, 1]
    alarm = np.zeros(len(data), bool)
    alarm[3:6] = True  # before push 0: a false alarm
    alarm[13:16] = True  # 30 ms after push 0's onset
    alarm[35:40] = True  # right before push 1, off at its onset
    alarm[51:60] = True  # right after push 1
    events = push_events(data, alarm)
    assert list(events.push_id) == [0, 1]
    assert list(events.detected) == [True, False]
    assert events.delay_ms.iloc[0] == pytest.approx(30.0, abs=1e-9)
    assert np.isnan(events.delay_ms.iloc[1])
    assert events.onset.tolist() == pytest.approx([0.10, 0.40])


def test_push_events_alarm_after_the_collision_is_a_miss():
    """An alarm that rises only after the push let go does not detect it."""
    data = _timeline()
    data.loc[10:20, ["in_collision", "push_id"]] = [True, 0]
    data.loc[21:30, "push_id"] = 0  # the push still acts, but below the 1.5 N ground-truth threshold
    alarm = np.zeros(len(data), bool)
    alarm[21:30] = True
    events = push_events(data, alarm)
    assert len(events) == 1 and not events.detected.iloc[0]


def test_push_events_kept_per_episode_and_push_id():
    """Push ids restart in each episode: events are keyed by (episode, push_id), with each episode's own onset."""
    first, second = _timeline(), _timeline()
    second["episode"] = 1
    first.loc[10:20, ["in_collision", "push_id"]] = [True, 0]
    first.loc[40:50, ["in_collision", "push_id"]] = [True, 1]
    second.loc[5:25, ["in_collision", "push_id"]] = [True, 0]
    second.loc[60:70, ["in_collision", "push_id"]] = [True, 1]
    data = pd.concat([first, second], ignore_index=True)
    alarm = np.zeros(len(data), bool)
    alarm[80 + 7] = True  # episode 1, push 0, 20 ms in
    alarm[45] = True  # episode 0, push 1, 50 ms in
    events = push_events(data, alarm)
    assert list(zip(events.episode, events.push_id)) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert events.onset.tolist() == pytest.approx([0.10, 0.40, 0.05, 0.60])
    assert list(events.detected) == [False, True, True, False]
    assert events.delay_ms.iloc[1] == pytest.approx(50.0, abs=1e-9)
    assert events.delay_ms.iloc[2] == pytest.approx(20.0, abs=1e-9)


def test_push_events_of_a_push_that_dips_below_the_threshold():
    """A push whose force dips below the threshold and rises again is one event: its onset is its first sample
    above it, and an alarm in its second stretch detects it, timed from that onset; a later push with a lower id
    sorts first."""
    data = _timeline()
    data.loc[10:20, ["in_collision", "push_id"]] = [True, 1]
    data.loc[21:29, "push_id"] = 1  # below the threshold
    data.loc[30:35, ["in_collision", "push_id"]] = [True, 1]
    data.loc[50:60, ["in_collision", "push_id"]] = [True, 0]
    alarm = np.zeros(len(data), bool)
    alarm[25:33] = True  # off during the dip's start, on from sample 25: the first hit is sample 30
    events = push_events(data, alarm)
    assert list(events.push_id) == [0, 1]
    assert list(events.detected) == [False, True]
    assert events.onset.tolist() == pytest.approx([0.50, 0.10])
    assert events.delay_ms.iloc[1] == pytest.approx(200.0, abs=1e-9)
    assert np.isnan(events.delay_ms.iloc[0])


def test_push_events_ignore_pushes_below_ground_truth():
    """A push that never reached the ground-truth threshold yields no event."""
    data = _timeline()
    data.loc[10:20, "push_id"] = 0
    data.loc[40:50, ["in_collision", "push_id"]] = [True, 1]
    events = push_events(data, np.zeros(len(data), bool))
    assert list(events.push_id) == [1]


def test_false_alarms_per_minute():
    """Alarm rising edges outside collisions (and alarms on at an episode's start), per free minute."""
    data = pd.DataFrame({
        "episode": [0, 0, 0, 0, 0, 0, 1, 1, 1, 1],
        "t": [0, 1, 2, 4, 5, 6, 0, 3, 4, 6],
        "in_collision": [False, False, True, True, False, False, False, False, True, False],
        "push_id": [-1, -1, 0, 0, -1, -1, -1, -1, 0, -1],
    })
    alarm = np.array([False, True, False, True, False, True, True, True, False, False])
    # rising outside collisions: row 1, row 5; row 6 is on at the start of episode 1 (row 5 was on too);
    # row 3 rises inside a collision and does not count
    w = sample_durations(data.t.to_numpy(dtype=float), data.episode.to_numpy())
    np.testing.assert_allclose(w, [1, 1, 2, 1, 1, 1, 3, 1, 2, 2])
    free_s = 1 + 1 + 1 + 1 + 3 + 1 + 2
    assert false_alarms_per_minute(data, alarm, w) == pytest.approx(3 / (free_s / 60.0))


def test_false_alarms_held_alarm_counts_once():
    """An alarm held on for many samples is one false alarm, not one per sample."""
    data = _timeline(n=600, period=0.1)  # 60 s collision-free ... and one collision below
    data.loc[300:310, ["in_collision", "push_id"]] = [True, 0]
    alarm = np.zeros(len(data), bool)
    alarm[100:200] = True
    alarm[400:401] = True
    w = sample_durations(data.t.to_numpy())
    free_min = w[~data.in_collision.to_numpy(bool)].sum() / 60.0
    assert false_alarms_per_minute(data, alarm, w) == pytest.approx(2 / free_min)


ROWS = [  # t, in_collision, push_id, kind, target, alarm
    (0.00, False, -1, "", "", True),
    (0.01, True, 0, "hard", "link2", False),
    (0.02, True, 0, "hard", "link2", True),
    (0.04, True, 0, "hard", "link2", True),
    (0.07, False, -1, "", "", False),
    (0.08, True, 1, "soft", "link3", False),
    (0.10, True, 1, "soft", "link3", False),
    (0.11, False, -1, "", "", False),
    (0.12, True, 2, "hard", "ee", False),
    (0.13, True, 2, "hard", "ee", False),
    (0.15, True, 2, "hard", "ee", True),
    (0.20, False, -1, "", "", False),
]


def _labelled():
    frame = pd.DataFrame(ROWS, columns=["t", "in_collision", "push_id", "push_kind", "push_target", "alarm"])
    frame["episode"] = 0
    frame["push_kind"] = frame.push_kind.astype("category")  # as the dataset stores them
    frame["push_target"] = frame.push_target.astype("category")
    alarm = frame.pop("alarm").to_numpy()
    return frame, alarm, sample_durations(frame.t.to_numpy())


def test_breakdown_by_kind():
    """Per push kind: TP rate by duration, event recall and median delay, by hand."""
    data, alarm, w = _labelled()
    np.testing.assert_allclose(w, [.01, .01, .02, .03, .01, .02, .01, .01, .01, .02, .05, .01], atol=1e-12)
    events = push_events(data, alarm)
    out = breakdown(data, alarm, w, events, "kind").set_index("kind")
    assert sorted(out.index) == ["hard", "soft"]
    assert out.loc["hard", "collision_s"] == pytest.approx(0.14)
    assert out.loc["hard", "tp_rate"] == pytest.approx(0.10 / 0.14)
    assert out.loc["hard", "pushes"] == 2
    assert out.loc["hard", "event_recall"] == pytest.approx(1.0)
    assert out.loc["hard", "median_delay_ms"] == pytest.approx(20.0)  # median of 10 and 30 ms
    assert out.loc["soft", "collision_s"] == pytest.approx(0.03)
    assert out.loc["soft", "tp_rate"] == 0.0
    assert out.loc["soft", "pushes"] == 1
    assert out.loc["soft", "event_recall"] == 0.0
    assert np.isnan(out.loc["soft", "median_delay_ms"])


def test_breakdown_by_target():
    """Per pushed link: TP rate by duration, event recall and median delay, by hand."""
    data, alarm, w = _labelled()
    events = push_events(data, alarm)
    out = breakdown(data, alarm, w, events, "target").set_index("target")
    assert sorted(out.index) == ["ee", "link2", "link3"]
    assert out.tp_rate.to_dict() == pytest.approx({"ee": 0.05 / 0.08, "link2": 0.05 / 0.06, "link3": 0.0})
    assert out.event_recall.to_dict() == pytest.approx({"ee": 1.0, "link2": 1.0, "link3": 0.0})
    assert out.loc["link2", "median_delay_ms"] == pytest.approx(10.0)
    assert out.loc["ee", "median_delay_ms"] == pytest.approx(30.0)
    assert np.isnan(out.loc["link3", "median_delay_ms"])
    assert "" not in out.index  # collision-free rows carry no label


def test_alarm_summary_consistent():
    """alarm_summary's figures agree with the hand values and with the functions it summarises."""
    data, alarm, w = _labelled()
    summary = alarm_summary(data, alarm, w)
    assert set(summary) == {"tp_rate", "fp_rate", "event_recall", "median_delay_ms", "false_alarms_per_min"}
    assert summary["tp_rate"] == pytest.approx(0.10 / 0.17)
    assert summary["fp_rate"] == pytest.approx(0.01 / 0.04)
    assert summary["event_recall"] == pytest.approx(2 / 3)
    assert summary["median_delay_ms"] == pytest.approx(20.0)
    assert summary["false_alarms_per_min"] == pytest.approx(1 / (0.04 / 60))
    tp, fp = detection_rates(alarm, data.in_collision.to_numpy(bool), w)
    events = push_events(data, alarm)
    assert (summary["tp_rate"], summary["fp_rate"]) == (tp, fp)
    assert summary["event_recall"] == events.detected.mean()
    assert summary["median_delay_ms"] == events.delay_ms.median()
    assert summary["false_alarms_per_min"] == false_alarms_per_minute(data, alarm, w)
