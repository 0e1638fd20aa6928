"""``training.train_bench``: the thread setting applies to both sides and is restored; the runs alternate."""

from __future__ import annotations

import torch

from training import train_bench as bench


def test_train_fused_bench_sets_threads_for_the_run_and_restores_them(monkeypatch):
    monkeypatch.setattr(bench, "snntorch_available", lambda: False)
    before = torch.get_num_threads()
    result = bench.bench_train(steps=4, batch=2, repeats=1, threads=1)
    assert result.threads == 1 and result.snntorch_steps_per_s is None and result.ours_steps_per_s > 0
    assert result.to_json()["threads"] == 1
    assert torch.get_num_threads() == before


def test_train_fused_bench_alternates_the_timed_calls():
    calls = []
    times = bench._best_times([lambda: calls.append("a"), lambda: calls.append("b")], repeats=3)
    assert calls == ["a", "b"] * 4  # one warm-up each, then three rounds
    assert len(times) == 2 and all(t >= 0 for t in times)
