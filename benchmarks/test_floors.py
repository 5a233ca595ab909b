"""Tests that ``floors.parse`` reads the figures it is meant to from ``wmr-server bench``-like
output and ignores the rest (the real output's wording may change; the JSON keeps it raw)."""

from floors import parse


def test_reads_p50_in_any_unit_and_a_rate_when_given():
    out = parse(
        "wmr-server bench\n"
        "bare iceoryx2 round trip: p50 4.8 us  p99 12.1 us\n"
        "in-process step (N=1): 310 ns/step, 3.2e6 steps/s\n"
        "idle server cpu: 0.0 %\n"
    )
    assert out["round_trip"]["p50_us"] == 4.8
    assert abs(out["round_trip"]["steps_per_s"] - 1e6 / 4.8) < 1e-6
    assert abs(out["in_process"]["p50_us"] - 0.31) < 1e-12
    assert out["in_process"]["steps_per_s"] == 3.2e6


def test_lines_without_a_time_are_not_floors():
    assert parse("round trip: see docs/wait-strategy.md\nnothing here\n") == {}
