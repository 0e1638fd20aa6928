import numpy as np
import pytest
import torch

from neurocf_common.errors import UserFacingError
from training.windows import FlightSeries, StreamSampler, WindowSampler, split_by_flight, window_starts


def _series(name="f", n=1000, run_start=100, score_start=300, score_stop=900, gaps=()):
    return FlightSeries(
        name=name,
        source=None,
        setpoint=np.arange(n, dtype=np.float32)[:, None].repeat(2, 1),
        measured=np.zeros((n, 2), np.float32),
        target=np.zeros((n, 2, 3), np.float32),
        run_start=run_start,
        score_start=score_start,
        score_stop=score_stop,
        gaps=gaps,
    )


def test_window_starts_respect_lift_off_scoring_and_gaps():
    s = _series()
    starts = window_starts(s, window=100, warmup=250, stride=50)
    assert starts[0] == 350 and starts[-1] == 800  # warm-up from lift-off; loss inside the scored window
    gapped = window_starts(_series(gaps=(500,)), window=100, warmup=250, stride=50)
    assert all(not (st - 250 < 500 < st + 100) for st in gapped)
    assert len(gapped) < len(starts)


def test_sampler_slices_warmup_then_window():
    sampler = WindowSampler([_series()], window=100, warmup=50, stride=10)
    batch = sampler.batch(np.array([[0, 400]]))
    assert batch.warm_setpoint[:, 0, 0].tolist() == list(range(350, 400))
    assert batch.setpoint[:, 0, 0].tolist() == list(range(400, 500))
    assert tuple(batch.target.shape) == (100, 1, 2, 3)
    drawn = sampler.sample(6, torch.Generator().manual_seed(0))
    assert tuple(drawn.setpoint.shape) == (100, 6, 2)


def test_sampler_refuses_flights_too_short():
    with pytest.raises(UserFacingError, match="no training window"):
        WindowSampler([_series(score_stop=320)], window=100, warmup=50, stride=10)


def test_split_is_by_flight():
    flights = [_series(name=f"f{i}") for i in range(8)]
    train, val = split_by_flight(flights, 0.25, (), torch.Generator().manual_seed(0))
    assert len(val) == 2 and len(train) == 6
    assert {f.name for f in train}.isdisjoint({f.name for f in val})
    train, val = split_by_flight(flights, 0.25, ("f3",), torch.Generator())
    assert [f.name for f in val] == ["f3"]
    with pytest.raises(UserFacingError, match="at least 2"):
        split_by_flight(flights[:1], 0.25, (), torch.Generator())


def test_streams_walk_whole_flights_and_restart():
    flights = [_series(name="a", n=1000, run_start=100, score_start=300, score_stop=700)]
    sampler = StreamSampler(flights, window=100, batch_size=2, generator=torch.Generator().manual_seed(0))
    first = sampler.next_batch()
    assert first.restarted.tolist() == [True, True]
    assert first.setpoint[:, 0, 0].tolist() == list(range(100, 200))  # from lift-off
    assert not first.scored.any()  # before the scoring window: no loss
    batches = [sampler.next_batch() for _ in range(6)]
    assert not batches[0].restarted.any()
    assert batches[0].setpoint[0, 0, 0].item() == 200  # consecutive windows
    assert batches[1].scored[:, 0].all()  # 300...399 is scored
    assert batches[-2].setpoint[-1, 0, 0].item() == 699 and not batches[-2].restarted.any()
    assert batches[-1].restarted.all()  # 700 reached: a new stream from lift-off
    assert batches[-1].setpoint[0, 0, 0].item() == 100
