"""`gmmcd evaluate`: detectors scored on a recorded log."""

import re

import numpy as np
import pandas as pd
import pytest

from detectors import REGISTRY
from eval.cli.main import main


def cells(line: str) -> list[str]:
    """The cells of a row of a printed Markdown table."""
    return [cell.strip() for cell in line.strip("|").split("|")]


@pytest.mark.xdist_group("fitted")  # on the worker of tests/detectors' `fitted`: its mixtures are this log's fits
def test_cli_evaluate(log, capsys):
    """`gmmcd evaluate` fits on the selected rows and prints the table of every registered detector, each with an FP
    rate in [0, 100] %. (Without --out, so that no figure of 14 detectors is drawn: what --out writes is
    test_cli_evaluate_csv's.)"""
    assert main(["evaluate", "--data", str(log), "--fit", "episode == 0"]) == 0
    lines = [cells(line) for line in capsys.readouterr().out.splitlines() if line.startswith("| ")]  # no ruler
    header, rows = lines[0], {row[0]: row for row in lines[1:]}
    column = header.index("FP@TP90 %")
    assert header[0] == "detector" and sorted(rows) == sorted(REGISTRY)
    assert all(0.0 <= float(row[column]) <= 100.0 for row in rows.values())


@pytest.mark.parametrize("fit, match", [("episode == 5", "selects 0 of"), ("episode >= 0", r"selects (\d+) of \1 "),
                                        ("bogus_column > 0", "bogus_column"), ("1 - episode", "boolean")])
def test_cli_evaluate_bad_fit(log, tmp_path, capsys, fit, match):
    """A --fit selecting nothing or naming an unknown column exits 2 with a message, writing nothing."""
    out = tmp_path / "out"
    assert main(["evaluate", "--data", str(log), "--fit", fit, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "error" in err and re.search(match, err)
    assert not out.exists()


def test_cli_evaluate_csv(log, tmp_path, capsys):
    """The same log as CSV is scored like the Parquet one."""
    csv_log = tmp_path / "log.csv"
    pd.read_parquet(log).to_csv(csv_log, index=False)
    assert main(["evaluate", "--data", str(csv_log), "--fit", "episode == 0", "--detector", "TR",
                 "--out", str(tmp_path / "a")]) == 0
    assert main(["evaluate", "--data", str(log), "--fit", "episode == 0", "--detector", "TR",
                 "--out", str(tmp_path / "b")]) == 0
    a, b = pd.read_csv(tmp_path / "a" / "leaderboard.csv"), pd.read_csv(tmp_path / "b" / "leaderboard.csv")
    np.testing.assert_allclose(a.fp_at_tp90, b.fp_at_tp90, rtol=1e-9)
    np.testing.assert_allclose(a.event_recall, b.event_recall, rtol=1e-9)


def test_cli_evaluate_log_without_push_ids(log, tmp_path, capsys):
    """A log without push_id / push_kind / push_target is scored or refused with exit 2 naming push_id: no crash."""
    bare = tmp_path / "bare.parquet"
    pd.read_parquet(log).drop(columns=["push_id", "push_kind", "push_target"]).to_parquet(bare, index=False)
    out = tmp_path / "out"
    code = main(["evaluate", "--data", str(bare), "--fit", "episode == 0", "--detector", "TR", "--out", str(out)])
    if code == 2:
        assert "push_id" in capsys.readouterr().err and not out.exists()
    else:
        assert code == 0 and (out / "leaderboard.csv").exists()


def test_cli_evaluate_bad_file(tmp_path, capsys):
    """A missing file or a .txt file exits 2 with a message naming the problem, writing nothing."""
    out = tmp_path / "out"
    assert main(["evaluate", "--data", str(tmp_path / "missing.parquet"), "--fit", "episode == 0",
                 "--out", str(out)]) == 2
    assert "no such file" in capsys.readouterr().err
    text = tmp_path / "log.txt"
    text.write_text("episode,t\n0,0.0\n")
    assert main(["evaluate", "--data", str(text), "--fit", "episode == 0", "--out", str(out)]) == 2
    assert ".parquet or .csv" in capsys.readouterr().err
    assert not out.exists()


def user_log(log):
    """The log as a user's recorder might write it: 6 joints at 100 Hz, labels but no push ids."""
    frame = pd.read_parquet(log).iloc[::5].drop(columns=["push_id", "push_kind", "push_target"])
    for j, source in ((5, 1), (6, 2)):
        for prefix in ("q", "qd", "tau_cmd", "r", "tau_ext"):
            frame[f"{prefix}{j}"] = frame[f"{prefix}{source}"]
    return frame.reset_index(drop=True)


def test_cli_evaluate_user_log(log, tmp_path, capsys):
    """On a 6-joint, 100 Hz log without push_id the event figures are computed (one push per run of labelled
    samples), the spread over arms of a single log is n/a, and no "nan" is printed."""
    path = tmp_path / "user.csv"
    user_log(log).to_csv(path, index=False)
    assert main(["evaluate", "--data", str(path), "--fit", "episode == 0", "--detector", "TR", "--detector", "GMM",
                 "--no-progress", "--out", str(tmp_path / "out")]) == 0
    printed = capsys.readouterr().out
    assert "nan" not in printed.lower()
    csv = pd.read_csv(tmp_path / "out" / "leaderboard.csv")
    for column in ("event_recall", "median_delay_ms", "event_recall_fp5"):
        assert csv[column].notna().all(), column
    assert csv.fp_at_tp90_std.isna().all()


def test_events_from_labelled_runs_match_push_ids(log):
    """On the simulator's log, whose pushes are apart, the events derived from the labels alone are the
    pushes' own."""
    from eval.scoring.events import events_of

    data = pd.read_parquet(log)
    alarm = (data.r2.abs() > 0.5).to_numpy()
    by_id, by_runs = events_of(data, alarm), events_of(data.drop(columns="push_id"), alarm)
    assert len(by_id) > 1
    pd.testing.assert_frame_equal(by_runs[["episode", "onset", "detected", "delay_ms"]],
                                  by_id[["episode", "onset", "detected", "delay_ms"]])


def test_cli_evaluate_empty_csv(tmp_path, capsys):
    """An empty CSV exits 2 with one line naming the file."""
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    assert main(["evaluate", "--data", str(empty), "--fit", "episode == 0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(empty) in err


def test_cli_evaluate_refuses_the_supervised_row(log, tmp_path, capsys):
    """A recorded log holds no labelled runs apart from its test part: `--detector GB-sup` exits 2 in one line."""
    assert main(["evaluate", "--data", str(log), "--fit", "episode == 0", "--detector", "GB-sup"]) == 2
    err = capsys.readouterr().err
    assert "GB-sup is a supervised detector" in err and len(err.strip().splitlines()) == 1
