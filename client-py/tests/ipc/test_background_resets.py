"""A big reset runs on the server's worker pool while the request loop answers the other
sessions: a one-env client beside a 4,095-env reset with per-env options (5.5 MB of JSON,
seconds of work) gets each of its steps answered within 50 ms (the test allows 250 ms, for loads of 20 and more;
``docs/reliability.md`` has the measured worst steps), where it used to wait for the
whole reset. And a reset run there gives what one answered in turn gives, bit for bit."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

TERM = {"amplitude": [0.01, 0.01], "frequency_hz": 0.5, "phase": 0.0}
HEAVY = {"kind": "sinusoids", "offset": [0.0, 0.0], "terms": [TERM] * 16}

#: Client B: resets 4,095 envs with per-env options, over and over, saying when each starts.
B_SCRIPT = """
import sys, numpy as np, gymnasium as gym, wmr_gym
name, heavy = sys.argv[1], __import__('json').loads(sys.argv[2])
v = gym.make_vec('WMR/PoseRegulation-v0', num_envs=4095, server_name=name, spawn_server=False, request_timeout_s=120)
opts = [{'disturbance': heavy, 'goal': [0.1 * (i % 7), 0.0, 0.0]} for i in range(4095)]
v.reset(seed=0)
import time
while True:
    print('resetting', flush=True)
    t0 = time.perf_counter()
    v.reset_each(list(range(4095)), opts)
    print('took', time.perf_counter() - t0, flush=True)
"""


def test_a_one_env_client_is_answered_within_50_ms_beside_a_4095_env_reset(
    start_server: Callable[..., subprocess.Popen[str]],
) -> None:
    name = f"pytest-bgreset-{os.getpid()}"
    server = start_server(name)
    b = None
    try:
        a = gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False)
        a.reset(seed=0)
        b = subprocess.Popen([sys.executable, "-c", B_SCRIPT, name, __import__("json").dumps(HEAVY)], stdout=subprocess.PIPE, text=True)
        assert b.stdout is not None
        # wait for B's second reset to start: its first one (in turn or not) is behind it
        lines = [b.stdout.readline().split() for _ in range(3)]
        assert [x[0] for x in lines] == ["resetting", "took", "resetting"], f"client B failed: {lines}"
        act = np.zeros(2, np.float32)
        worst, steps, t0 = 0.0, 0, time.monotonic()
        while time.monotonic() - t0 < 4.0:
            s = time.perf_counter()
            _, _, term, trunc, _ = a.step(act)
            worst = max(worst, time.perf_counter() - s)
            steps += 1
            if term or trunc:
                a.reset()
        assert b.poll() is None, "client B died"
        took = float(b.stdout.readline().split()[1])  # the reset A stepped beside
        print(f"worst step {worst * 1e3:.1f} ms of {steps} beside resets of {took:.2f} s")
        # 50 ms on a machine with cores to spare; 250 ms leaves room for a loaded one, and a
        # step that waited for the reset would wait for all of it
        assert worst < 0.250, f"a step waited {worst * 1e3:.1f} ms beside a reset of {took:.2f} s ({steps} steps)"
        assert took > 2 * worst, f"the reset ({took:.2f} s) is too short to hold anyone up: no test"
        a.close()
    finally:
        if b is not None:
            b.kill()
            b.communicate(timeout=30)
        server.terminate()
        _, err = server.communicate(timeout=30)
    assert server.returncode == 0 and "panic" not in err, err


def _resets(name: str) -> list[tuple[np.ndarray, list[dict]]]:
    """Resets of a 200-env session (big enough to run in the background) beside another open
    session: all envs with per-env options, then some envs by index, then a refused one."""
    other = gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False)
    other.reset(seed=1)
    v = gym.make_vec("WMR/PoseRegulation-v0", num_envs=200, server_name=name, spawn_server=False)
    out = []
    obs, info = v.reset_each(list(range(200)), [{"disturbance": HEAVY, "goal": [0.01 * i, 0.0, 0.0]} for i in range(200)])
    out.append((obs.copy(), info))
    out.append(v._session.reset(np.arange(0, 200, 3, dtype=np.uint32), np.arange(67, dtype=np.uint64), [None] * 67))
    try:
        v._session.reset(np.arange(200, dtype=np.uint32), np.arange(200, dtype=np.uint64), [{"no such key": 1}] * 200)
    except Exception as e:  # noqa: BLE001  (the refusal is compared, whatever its type)
        out.append((np.zeros(0), [{"refused": type(e).__name__, "message": str(e)}]))
    v.close()
    other.close()
    return out


def test_background_resets_equal_resets_answered_in_turn(start_server: Callable[..., subprocess.Popen[str]]) -> None:
    results = {}
    for label, us in (("background", 200), ("in turn", 0)):  # 0: nothing in the background
        name = f"pytest-bgr-{label.replace(' ', '')}-{os.getpid()}"
        server = start_server(name, "--background-min-step-us", str(us))
        try:
            results[label] = _resets(name)
        finally:
            server.terminate()
            _, err = server.communicate(timeout=20)
        assert server.returncode == 0 and "panic" not in err, err
    bg, seq = results["background"], results["in turn"]
    assert len(bg) == len(seq) == 3 and "refused" in bg[2][1][0], bg[2]
    for (obs_a, info_a), (obs_b, info_b) in zip(bg, seq):
        np.testing.assert_array_equal(obs_a, obs_b)
        assert repr(info_a) == repr(info_b)  # floats print exactly: bit for bit
