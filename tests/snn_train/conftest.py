from __future__ import annotations

import pytest

from training.data.segments import flight_window
from training.data.synthetic import synthetic_flight
from training.train import TrainingData
from training.windows import flight_series


def synthetic_data(
    n_flights: int = 3, duration_s: float = 10.0, seed: int = 11, axes=(0, 1, 2)
) -> TrainingData:
    data = TrainingData([])
    for index in range(n_flights):
        flight = synthetic_flight([seed, index], duration_s)
        data.flights.append(flight_series(flight, axes, flight_window(flight)))
    return data


@pytest.fixture(scope="module")
def small_data() -> TrainingData:
    return synthetic_data()
