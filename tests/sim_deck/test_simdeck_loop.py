"""deck_sim in the simulated Crazyflie's rate loop, lock step: the SNN flies, the patch falls back on a
silent, garbled or late deck within its bound and recovers after recoverN good replies."""

from __future__ import annotations

import hashlib
import struct

import pytest
from simdeck_helpers import periods_until, take_off_on_the_snn, to_period_boundary

from crazyflie_sim.deck.bridge import DeckInTheLoop, Fault, WireTiming, default_weights
from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.patch import rate_to_wire
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.patch_c.link_state import LinkStatus
from neurocf_common.protocols.appstream import StreamReceiver
from neurocf_common.protocols.uart import STATUS_DEFAULT_WTS, STATUS_RUNNING


def log(cf, name):
    return cf.variables.find_log(name).get()


def test_the_snn_on_deck_sim_hovers_the_crazyflie(deck_cf):
    cf, deck = deck_cf
    take_off_on_the_snn(cf, 3.0)
    state = cf.true_state()
    assert log(cf, "snn_link.active") == 0b011  # roll and pitch on the SNN, yaw on the PID
    assert log(cf, "snn_link.status") == LinkStatus.OK
    assert 0.85 < state.position[2] < 1.2 and abs(state.position[0]) < 0.1 and abs(state.position[1]) < 0.1
    # the round trip of the wire model at 460 800 baud: 391 us + the deck's compute + 521 us
    timing = WireTiming()
    assert log(cf, "snn_link.rtt") == int(timing.request_us + timing.compute_latency_us + timing.reply_us)
    assert log(cf, "snn_link.tauRoll") == log(cf, "pid_rate.roll_output_snn")
    assert log(cf, "snn_link.tauYaw") == log(cf, "pid_rate.yaw_output")
    assert all(log(cf, f"snn_link.{n}") == 0 for n in ("timeouts", "stale", "badFrames", "rejected"))
    uploaded = default_weights() is not None
    assert log(cf, "snn_pid.status") & (STATUS_RUNNING | STATUS_DEFAULT_WTS) == (
        STATUS_RUNNING if uploaded else STATUS_RUNNING | STATUS_DEFAULT_WTS
    )
    assert deck.port.requests == deck.port.replies + 1  # pipelined: the newest reply is read next period


def test_a_silent_deck_loses_authority_within_4_ms_and_the_pid_keeps_flying(deck_cf):
    cf, deck = deck_cf
    take_off_on_the_snn(cf)
    to_period_boundary(cf)
    t_silent = cf.time_s  # the deck answers no request from now on
    before = cf.true_state().position
    deck.port.fault = Fault.SILENCE
    periods = periods_until(cf, lambda: log(cf, "snn_link.active") == 0, 10)
    assert periods is not None
    t_fallback = cf.time_s - 0.002  # the period that applied the PID's torques
    last_reply_s = cf.patch.last_reply_us / 1e6  # the deck's last reply, to the request before t_silent
    assert t_silent - 0.002 < last_reply_s < t_silent
    assert t_fallback - t_silent <= 0.004 + 1e-9
    assert t_fallback - last_reply_s <= 0.004 + 1e-9
    cf.advance(1.5)
    after = cf.true_state()
    assert log(cf, "snn_link.status") == LinkStatus.TIMEOUT and log(cf, "snn_link.active") == 0
    assert log(cf, "snn_link.fallbacks") == 1 and log(cf, "snn_link.timeouts") > 700
    assert not after.on_ground and abs(after.position[2] - before[2]) < 0.15
    assert abs(after.position[0] - before[0]) < 0.1 and abs(after.position[1] - before[1]) < 0.1


def test_the_snn_drives_again_after_recover_n_good_replies(deck_cf):
    cf, deck = deck_cf
    take_off_on_the_snn(cf)
    cf.variables.find_param("snn_ctl.recoverN").set(6)
    deck.port.fault = Fault.SILENCE
    cf.advance(0.1)
    assert log(cf, "snn_link.active") == 0
    to_period_boundary(cf)
    deck.port.fault = Fault.NONE
    statuses = []
    periods = periods_until(
        cf, lambda: statuses.append(log(cf, "snn_link.status")) or log(cf, "snn_link.active") == 3, 50
    )
    # the first period's reply arrives within it; six usable periods follow, the sixth drives
    assert periods == 6 + 1
    assert LinkStatus.RECOVERING in statuses and statuses[-1] == LinkStatus.OK


def test_garbage_on_the_line_counts_bad_frames_and_falls_back(deck_cf):
    cf, deck = deck_cf
    take_off_on_the_snn(cf)
    to_period_boundary(cf)
    deck.port.fault = Fault.GARBAGE
    frames_before = cf.patch.parser.frames_ok
    assert periods_until(cf, lambda: log(cf, "snn_link.active") == 0, 2) is not None
    cf.advance(0.5)
    # random bytes make a frame error only where a 0xA5 (sync) byte starts a candidate: ~9 % of replies
    assert log(cf, "snn_link.badFrames") > 5
    assert cf.patch.parser.frames_ok == frames_before + 1  # only the reply sent before the noise began
    assert log(cf, "snn_link.active") == 0 and not cf.true_state().on_ground


def test_a_deck_one_period_late_never_drives(deck_sim_binary):
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=1)
    with DeckInTheLoop.start(cf, weights=default_weights()) as deck:
        deck.port.fault = Fault.LATE
        take_off_on_the_snn(cf, 0.5)
        seen = set()
        for _ in range(500):
            cf.advance(0.002)
            seen.add(log(cf, "snn_link.active"))
        assert seen == {0}
        assert log(cf, "snn_link.stale") > 400
        assert cf.true_state().position[2] > 0.3  # the PID flew the take-off


def _flight_digest(seed: int, mode: str = "lockstep") -> str:
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=seed)
    digest = hashlib.sha256()
    with DeckInTheLoop.start(cf, mode=mode, weights=default_weights()):
        take_off_on_the_snn(cf, 0.0)
        for _ in range(750):
            cf.advance(0.002)
            out = cf.controller.last_rate
            digest.update(struct.pack("<3h3hB", *out.torque, *cf.patch.snn_out, cf.patch.active_mask))
        digest.update(struct.pack("<3d", *cf.true_state().position))
        assert cf.patch.active_mask == 3
    return digest.hexdigest()


def test_lock_step_is_reproducible_bit_for_bit(deck_sim_binary):
    assert _flight_digest(5) == _flight_digest(5)
    assert _flight_digest(5) != _flight_digest(6)


def test_the_app_channel_stream_has_no_gaps_at_500_hz(deck_cf):
    cf, _deck = deck_cf
    packets = []
    cf.appchannel_sink = packets.append
    take_off_on_the_snn(cf, 2.0)
    cf.variables.find_param("snn_ctl.stream").set(1)
    cf.advance(0.0101)  # the stream starts with the next period
    packets.clear()
    receiver = StreamReceiver()
    ctl, inputs = cf.controller, {}
    to_period_boundary(cf)
    for _ in range(1000):
        cf.step()  # a rate-loop tick: record what the rate loop was given
        gyro = cf.gyro
        rates = (ctl.rate_roll, ctl.rate_pitch, ctl.rate_yaw, gyro[0], -gyro[1], gyro[2])
        inputs[(cf.patch.sample_index - 1) & 0xFFFF] = tuple(rate_to_wire(v) for v in rates)
        cf.step()
    samples = [s for p in packets for s in receiver.feed(p)]
    assert receiver.lost_samples == 0 and receiver.bad_packets == 0
    assert len(samples) in (999, 1000, 1001)  # 500 Hz, two per packet (a period may wait for its pair)
    assert [s.index for s in samples] == list(range(samples[0].index, samples[0].index + len(samples)))
    assert all(s.armed and s.snn_axes == 0b011 for s in samples)
    recorded = [s for s in samples if s.index & 0xFFFF in inputs]
    assert len(recorded) >= len(samples) - 1  # the first may come from the period before the recording
    assert all(s.setpoint_raw + s.measured_raw == inputs[s.index & 0xFFFF] for s in recorded)
    cf.variables.find_param("snn_ctl.stream").set(0)
    cf.advance(0.1)
    count = len(packets)
    cf.advance(0.1)
    assert len(packets) == count


def test_the_in_process_deck_flies_the_same_bits_as_deck_sim(deck_sim_binary):
    assert _flight_digest(5, "inproc") == _flight_digest(5, "lockstep")


def test_the_in_process_deck_takes_weights_over_its_usb_line_and_has_the_faults(deck_sim_binary):
    weights = default_weights()
    if weights is None:
        pytest.skip("models/default/weights.snnw is absent")
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=0)
    with DeckInTheLoop.start(cf, mode="inproc", weights=weights) as deck:
        take_off_on_the_snn(cf, 2.0)
        status = log(cf, "snn_pid.status")
        assert status & STATUS_RUNNING and not status & STATUS_DEFAULT_WTS  # flying the uploaded blob
        to_period_boundary(cf)
        deck.port.fault = Fault.SILENCE
        assert periods_until(cf, lambda: log(cf, "snn_link.active") == 0, 2) == 2
