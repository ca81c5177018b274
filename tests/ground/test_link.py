"""Radio link emulator: closed-form timing, outages, and loss/BER statistics.

References: serialisation time = bits / bandwidth (9600 bit/s → 1/1200 s per byte);
FIFO queueing (a frame starts when the previous one ends); binomial statistics for
independent losses and bit flips (bounds at > 5 sigma, so the tests cannot flake).
"""

import math

import pytest
from pydantic import ValidationError

from ground.link import LinkConfig, RadioChannel, RadioLink


def test_serialisation_and_latency_closed_form():
    """120 B at 9600 bit/s = 0.1 s on air; + 0.25 s latency → arrives at t0 + 0.35 s."""
    ch = RadioChannel(LinkConfig(latency_s=0.25))
    ch.send(1.0, bytes(120))
    assert ch.poll(1.3499) == []
    (d,) = ch.poll(1.3501)
    assert math.isclose(d.t_s, 1.35, abs_tol=1e-12)


def test_back_to_back_frames_queue_fifo():
    """Three 120 B frames sent at once leave 0.1 s apart (one transmitter, no overlap)."""
    ch = RadioChannel(LinkConfig())
    for i in range(3):
        ch.send(0.0, bytes([i]) * 120)
    got = ch.poll(10.0)
    assert [d.frame[0] for d in got] == [0, 1, 2]
    assert [round(d.t_s, 12) for d in got] == [0.1, 0.2, 0.3]


def test_outage_loses_frames_overlapping_it():
    ch = RadioChannel(LinkConfig(outages=[(10.0, 20.0)]))
    ch.send(9.95, bytes(120))  # on air 9.95..10.05: overlaps → lost
    ch.send(15.0, bytes(10))
    ch.send(20.0, bytes(10))  # window is [10, 20): after it
    got = ch.poll(30.0)
    assert len(got) == 1 and ch.stats.lost_outage == 2


def test_loss_rate_matches_probability():
    """Lost fraction of 4000 frames at p = 0.2 is within 5 sigma of 0.2 (binomial)."""
    p, n = 0.2, 4000
    ch = RadioChannel(LinkConfig(loss_probability=p, bandwidth_bps=1e9), seed=3)
    for i in range(n):
        ch.send(i * 1e-3, b"x")
    lost = ch.stats.lost_random
    assert abs(lost - n * p) < 5 * math.sqrt(n * p * (1 - p))
    assert len(ch.poll(1e6)) == n - lost


def test_bit_errors_match_rate_and_flip_exactly_those_bits():
    """Flipped bits per frame equal the Hamming distance to the sent frame; total within
    5 sigma of n_bits * BER."""
    ber, frames = 1e-3, 400
    ch = RadioChannel(LinkConfig(bit_error_rate=ber, bandwidth_bps=1e9), seed=11)
    sent = bytes(range(100))
    for i in range(frames):
        ch.send(float(i), sent)
    total = 0
    for d in ch.poll(1e9):
        hamming = sum(bin(a ^ b).count("1") for a, b in zip(d.frame, sent, strict=True))
        assert hamming == d.bits_flipped
        total += hamming
    n_bits = frames * 800
    assert abs(total - n_bits * ber) < 5 * math.sqrt(n_bits * ber)


def test_same_seed_same_outcome_and_modules_independent():
    cfg = LinkConfig(loss_probability=0.3, bit_error_rate=1e-2)

    def run(link):
        for i in range(50):
            link.downlink.send(float(i), bytes(40))
        return [(d.frame_id, d.frame) for d in link.downlink.poll(1e3)]

    assert run(RadioLink.create(1, downlink=cfg, seed=5)) == run(
        RadioLink.create(1, downlink=cfg, seed=5)
    )
    assert run(RadioLink.create(1, downlink=cfg, seed=5)) != run(
        RadioLink.create(2, downlink=cfg, seed=5)
    )


def test_bad_configuration_and_time_going_backwards_are_refused():
    with pytest.raises(ValidationError, match="outages"):
        LinkConfig(outages=[(5.0, 1.0)])
    with pytest.raises(ValidationError, match="loss_probability"):
        LinkConfig(loss_probability=1.5)
    ch = RadioChannel()
    ch.poll(5.0)
    with pytest.raises(ValueError, match="before the previous call"):
        ch.send(4.0, b"x")
