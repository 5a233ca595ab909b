"""Tests that ``floors.parse`` reads the figures it is meant to from ``wmr-server bench``-like
output and ignores the rest (the real output's wording may change; the JSON keeps it raw)."""

from floors import bracket, parse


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


def test_reads_the_real_bench_wording():
    out = parse(
        "wait strategy: adaptive spin up to 200 us, then block on iceoryx2 events\n"
        "bare iceoryx2 echo, 1-env payload (9 B -> 58 B): p50 2.7 us  p99 7.0 us\n"
        "bare iceoryx2 echo, 1024-env payload (9216 B -> 59392 B): p50 3.8 us  p99 8.6 us\n"
        "server step, 1 env: p50 4.4 us  p99 12.7 us  (p50 = 1.64x bare echo; target <= 1.5x)\n"
        "in-process step, 1024 envs (no IPC): 1.514e6 env-steps/s; IPC/in-process = 0.99x (target >= 0.6x)\n"
    )
    assert out["round_trip"]["p50_us"] == 2.7, "the first (one-env) echo is the floor"
    assert out["in_process"]["steps_per_s"] == 1.514e6
    assert abs(out["in_process"]["p50_us"] - 1e6 / 1.514e6) < 1e-12


def test_the_four_slot_echo_is_read_apart_from_the_floor():
    out = parse(
        "bare iceoryx2 echo, 1-env payload (9 B -> 67 B): p50 2.50 us  p99 3.7 us\n"
        "server step, 1 env: p50 2.63 us  p99 3.8 us  (p50 = 1.05x bare echo; target <= 1.5x)\n"
        "in-process step, 1 env (no IPC): p50 138 ns  p99 173 ns\n"
        "the 1-env echo with 4 client slots instead of the server's 128: p50 2.37 us  p99 3.4 us"
        " (server step = 1.11x that)\n"
    )
    assert out["round_trip"]["p50_us"] == 2.5
    assert out["round_trip_4_slots"]["p50_us"] == 2.37


def test_a_bracket_is_the_mean_of_the_floors_on_both_sides():
    before = {"floors": {"round_trip": {"p50_us": 2.0, "steps_per_s": 5e5, "line": "a"},
                         "in_process": {"p50_us": 0.3, "steps_per_s": 3e6, "line": "b"}}}
    after = {"floors": {"round_trip": {"p50_us": 4.0, "steps_per_s": 2.5e5, "line": "c"}}}
    fl = bracket(before, after)["floors"]
    assert fl["round_trip"]["p50_us"] == 3.0 and fl["round_trip"]["p50s_us"] == [2.0, 4.0]
    assert abs(fl["round_trip"]["steps_per_s"] - 1e6 / 3.0) < 1e-6
    assert fl["in_process"]["p50_us"] == 0.3, "a kind on one side only is that side's"


def test_a_bracket_of_two_failed_runs_says_why():
    out = bracket({"available": False, "reason": "wmr-server binary not found"}, {"available": False})
    assert out["floors"] == {} and not out["available"]
    assert out["reason"] == "wmr-server binary not found"
