"""The native session takes and returns Python objects, not JSON text: the config and reset
options as dicts (NumPy values accepted), the spec, reset info and metrics as dicts; the reset
info comes in the reset reply. Bad values are refused naming where they are."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wmr_gym
from wmr_gym._session import Session

SHORT = {"tau": 1.0, "control_period": 0.1}  # 10-step episodes
ONE = np.zeros(1, dtype=np.uint32)


def _session(backend: str, config: dict | None = None) -> Session:
    return Session(1, config, backend=backend)


def test_spec_is_a_dict_with_the_resolved_config(backend: str) -> None:
    s = _session(backend, {**SHORT, "reward": {"heading": 3.0}})
    try:
        spec = s._native.spec
        assert spec is s._native.spec  # converted once
        assert (spec["config"]["tau"], spec["config"]["reward"]["heading"]) == (1.0, 3.0)
        assert isinstance(spec["episode_steps"], int) and spec["episode_steps"] == 10
        assert [e["name"] for e in spec["observation"]][:2] == ["x_goal", "y_goal"]
    finally:
        s.close()


def test_reset_info_comes_in_the_reset_reply_and_numpy_options_work(backend: str) -> None:
    s = _session(backend, SHORT)
    try:
        start = {"start": [1.0, -2.0, 30.0], "goal": [0.5, 0.5, 90.0], "disturbance": [0.1, -0.2]}
        obs, infos = s.reset(ONE, np.array([3], dtype=np.uint64), [start])
        assert len(infos) == 1 and isinstance(infos[0], dict)
        assert infos[0]["start"] == [1.0, -2.0, math.radians(30.0)]
        assert infos[0]["disturbance_at_start"] == [0.1, -0.2]
        assert infos[0]["episode_steps"] == 10
        as_numpy = {"start": np.array([1.0, -2.0, 30.0]), "goal": np.array([0.5, 0.5, 90.0]), "disturbance": np.array([0.1, -0.2])}
        obs2, none = s.reset(ONE, np.array([3], dtype=np.uint64), [as_numpy], with_info=False)
        assert none == []
        np.testing.assert_array_equal(obs, obs2)
    finally:
        s.close()


def test_metrics_are_dicts_once_the_episode_ended(backend: str) -> None:
    s = _session(backend, SHORT)
    try:
        s.reset(ONE, np.zeros(1, dtype=np.uint64), [None], with_info=False)
        assert s.metrics(0) is None and s.metrics_many(ONE) == [None]
        for _ in range(10):
            _, _, term, _, _, _ = s.step(np.zeros((1, 2), dtype=np.float32))
        assert term[0]
        m = s.metrics(0)
        assert isinstance(m, dict) and m["steps"] == 10 and isinstance(m["left_arena"], bool)
        assert s.metrics_many(ONE) == [m]
    finally:
        s.close()


@pytest.mark.parametrize(
    ("options", "named"),
    [
        ({"start": [float("nan"), 0.0, 0.0]}, "options[0].start[0] is not finite"),
        ({"start": [1.0, 0.0, 0.0], 3: 1}, "options[0] has a key that is not a str"),
        ({"start": object()}, "options[0].start must be None"),
        ({"bogus_option": 1}, "bogus_option"),
    ],
)
def test_bad_options_are_refused_by_name_and_the_env_needs_a_reset(backend: str, options: dict, named: str) -> None:
    s = _session(backend, SHORT)
    try:
        s.reset(ONE, np.zeros(1, dtype=np.uint64), [None], with_info=False)
        with pytest.raises(wmr_gym.RequestError) as e:
            s.reset(ONE, np.zeros(1, dtype=np.uint64), [options])
        assert named in str(e.value), str(e.value)
        s.reset(ONE, np.zeros(1, dtype=np.uint64), [None])
        s.step(np.zeros((1, 2), dtype=np.float32))
    finally:
        s.close()


def test_a_reset_the_engine_refuses_stops_the_old_episode(backend: str) -> None:
    # options of the right fields whose values the engine refuses: the batch may have been
    # half applied, so none of its envs goes on
    s = _session(backend, SHORT)
    try:
        s.reset(ONE, np.zeros(1, dtype=np.uint64), [None])
        with pytest.raises(wmr_gym.RequestError, match="tau"):
            s.reset(ONE, np.zeros(1, dtype=np.uint64), [{"tau": -1.0}])
        with pytest.raises(wmr_gym.RequestError, match="refused"):
            s.step(np.zeros((1, 2), dtype=np.float32))
    finally:
        s.close()


def test_a_reset_refused_before_it_is_sent_leaves_the_episode_as_it_was(backend: str) -> None:
    # an unknown field is refused by the client, before anything reaches the engine
    s, twin = _session(backend, SHORT), _session(backend, SHORT)
    try:
        for x in (s, twin):
            x.reset(ONE, np.zeros(1, dtype=np.uint64), [None])
        with pytest.raises(wmr_gym.RequestError, match="bogus_option"):
            s.reset(ONE, np.zeros(1, dtype=np.uint64), [{"bogus_option": 1}])
        a = np.full((1, 2), 0.3, dtype=np.float32)
        np.testing.assert_array_equal(s.step(a)[0], twin.step(a)[0])
    finally:
        s.close()
        twin.close()


def test_bad_configs_are_refused_by_name(backend: str) -> None:
    with pytest.raises(wmr_gym.RequestError, match="no_such_field"):
        _session(backend, {"no_such_field": 1})
    with pytest.raises(wmr_gym.RequestError, match=r"config\.tau is not finite"):
        _session(backend, {"tau": float("inf")})
