"""Closed loop on the real simulator: a person with the human profile, decoded exactly."""

from __future__ import annotations

from vbc_human.bench import format_table, run, run_clip


def test_person_at_4m_in_dim_light() -> None:
    rec = run_clip([2, 1, 3], distance=4.0, lighting="dim", seed=21)
    assert rec["message_ok"], rec
    assert rec["shifts_right"] == rec["shifts"] == 3
    assert all(abs(r - k) < 0.45 for r, k in zip(rec["raw"], [2, 1, 3], strict=True))


def test_bench_reports_per_distance(capsys) -> None:
    result = run(messages=[("X", [1, 2], "")], quick=True, distances=(5.0,), progress=False)
    assert set(result["by_distance"]) == {"5"}
    assert result["message_accuracy"] == 1.0 and result["clip_count"] == 1
    assert "message acc" in capsys.readouterr().out
    assert "5 m" in format_table(result)
