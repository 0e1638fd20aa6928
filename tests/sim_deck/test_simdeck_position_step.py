"""The paper's position step flown headless in lock step with the stock PID and with the SNN on deck_sim,
and the fallback in flight (flightlab.flights: the ground station's FlightRunner on the YAML preset)."""

from __future__ import annotations

import pytest

from crazyflie_sim.deck.bridge import default_weights
from flightlab.flights import fallback_flight, fly


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["pid", "snn"])
def test_the_position_step_is_flown(deck_sim_binary, controller):
    result = fly(controller, "paper-step", seed=0, weights=default_weights(), deck_mode="lockstep")
    assert not result["failed"], result["failure"]
    assert 1.2 < result["rise_s"] < 2.5
    assert 0.0 <= result["overshoot_mm"] < 100.0
    assert result["hold_rms_mm"]["x"] < 20.0 and result["hold_rms_mm"]["y"] < 20.0
    assert result["landed_at"][-1] < 0.05
    if controller == "snn":
        assert result["snn_share_airborne"] > 0.97
        assert result["link"]["timeouts"] == 0 and result["link"]["stale_replies"] == 0
    else:
        assert result["snn_share_airborne"] == 0.0


def test_the_fallback_in_flight(deck_sim_binary):
    result = fallback_flight(seed=0, weights=default_weights(), silence_s=1.0, deck_mode="lockstep")
    assert result["periods_to_fallback"] <= 2
    assert result["ms_silence_to_fallback"] <= 4.0 and result["ms_last_reply_to_fallback"] <= 4.0
    assert result["still_flying"]
    assert (
        result["max_z_deviation_mm_while_silent"] < 100 and result["max_xy_deviation_mm_while_silent"] < 100
    )
    assert result["periods_to_recover"] == result["recover_n"] + 1
