"""Copies, pickles and rendering: an env pickles as its arguments and server and is rebuilt on
unpickle; the vector and SB3 envs render env 0; the path is recorded from reset on."""

from __future__ import annotations

import copy
import pickle
import sys
import types

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym.sb3 import SB3VecEnv

SHORT = {"tau": 1.0, "control_period": 0.1}  # 10-step episodes
A = np.array([0.4, -0.3], dtype=np.float32)


def _same_episode(a: gym.Env, b: gym.Env, seed: int = 5) -> None:
    """Both envs give the same first observation and the same step from the same seed."""
    oa, _ = a.reset(seed=seed)
    ob, _ = b.reset(seed=seed)
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(a.step(A)[0], b.step(A)[0])


@pytest.mark.parametrize("how", ["pickle", "cloudpickle", "deepcopy"])
def test_single_env_is_rebuilt_with_its_config(backend: str, how: str) -> None:
    env = gym.make("WMR/PoseRegulation-v0", backend=backend, tau=2.0, include_reference=False)
    env.reset(seed=1)
    env.step(A)
    copied = {
        "pickle": lambda e: pickle.loads(pickle.dumps(e)),
        "cloudpickle": lambda e: cloudpickle.loads(cloudpickle.dumps(e)),
        "deepcopy": copy.deepcopy,
    }[how](env)
    try:
        inner = copied.unwrapped
        assert inner._session is not env.unwrapped._session
        assert inner.task_spec["config"] == env.unwrapped.task_spec["config"]
        assert inner.task_spec["config"]["tau"] == 2.0
        assert inner._init_arguments == env.unwrapped._init_arguments
        with pytest.raises(wmr_gym.RequestError, match="reset"):
            copied.step(A)  # a copy starts unreset
        _same_episode(env, copied)
    finally:
        copied.close()
        env.close()


def test_pickle_names_the_server(backend: str) -> None:
    env = wmr_gym.PoseRegulationEnv(backend=backend)
    try:
        args = pickle.loads(pickle.dumps(env))._init_arguments
        if backend == "server":
            assert args["server_name"] == wmr_gym._launcher.default_name()
        assert args["backend"] == backend
    finally:
        env.close()


def test_unpickle_without_a_server_says_why() -> None:
    env = wmr_gym.PoseRegulationEnv(backend="local")
    state = env.__getstate__()
    env.close()
    state["wmr_gym_init"].update(backend="server", server_name="wmr-no-such-server", spawn_server=False,
                                 timeout_s=0.2)
    blob = pickle.dumps(state)
    restored = wmr_gym.PoseRegulationEnv.__new__(wmr_gym.PoseRegulationEnv)
    with pytest.raises(Exception) as e:
        restored.__setstate__(pickle.loads(blob))
    assert "wmr-no-such-server" in "\n".join(getattr(e.value, "__notes__", []))


def test_goal_env_and_vector_env_copy(backend: str) -> None:
    goal = gym.make("WMR/PoseRegulationGoal-v0", backend=backend, **SHORT)
    g2 = copy.deepcopy(goal)
    venv = wmr_gym.PoseRegulationVectorEnv(3, backend=backend, **SHORT)
    v2 = pickle.loads(pickle.dumps(venv))
    try:
        assert g2.observation_space == goal.observation_space
        oa, _ = goal.reset(seed=3)
        ob, _ = g2.reset(seed=3)
        for k in oa:
            np.testing.assert_array_equal(oa[k], ob[k])
        assert v2.num_envs == 3 and v2._session is not venv._session
        np.testing.assert_array_equal(venv.reset(seed=4)[0], v2.reset(seed=4)[0])
        acts = np.tile(A, (3, 1))
        np.testing.assert_array_equal(venv.step(acts)[0], v2.step(acts)[0])
    finally:
        for e in (goal, g2, venv, v2):
            e.close()


def test_sb3_vecenv_copies_and_subproc_vec_env_runs(backend: str) -> None:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = SB3VecEnv(2, backend=backend, **SHORT)
    v2 = cloudpickle.loads(cloudpickle.dumps(venv))
    try:
        assert v2.num_envs == 2 and v2.venv._session is not venv.venv._session
    finally:
        venv.close()
        v2.close()
    # SubprocVecEnv cloudpickles the env functions and builds the envs in its workers
    # the "wmr_gym:" prefix imports the package (and so registers the id) in each worker
    sub = SubprocVecEnv([lambda: gym.make("wmr_gym:WMR/PoseRegulation-v0", backend=backend, **SHORT)] * 2)
    try:
        obs = sub.reset()
        assert obs.shape == (2, 13)
        for _ in range(12):  # past an episode end: the workers reset by themselves
            obs, rew, done, infos = sub.step(np.tile(A, (2, 1)))
        assert obs.shape == (2, 13) and rew.shape == (2,)
    finally:
        sub.close()


def _pixels_differ(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.any(a != b))


def test_single_env_draws_the_path_from_reset_on(backend: str) -> None:
    env = wmr_gym.PoseRegulationEnv(backend=backend, render_mode="rgb_array", **SHORT)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.array([1.0, 1.0], dtype=np.float32))
    try:
        # render() first called only now, yet the five steps are in the drawing
        assert len(env._renderer._rows) == 6
        img = env.render()
        assert img.shape[2] == 3 and img.dtype == np.uint8
    finally:
        env.close()


def test_vector_env_renders_env_0(backend: str) -> None:
    venv = gym.make_vec("WMR/PoseRegulation-v0", num_envs=3, backend=backend, render_mode="rgb_array", **SHORT)
    try:
        assert venv.render_mode == "rgb_array"
        venv.reset(seed=2)
        first = venv.render()
        assert first.ndim == 3 and first.shape[2] == 3 and first.dtype == np.uint8
        rows = []
        for _ in range(12):  # env 0 ends at step 10 and starts again
            venv.step(np.tile(A, (3, 1)))
            rows.append(len(venv.unwrapped._renderer._rows))
        later = venv.render()
        assert later.shape == first.shape and _pixels_differ(first, later)
        # one row per step of env 0's episode, from its reset on; a fresh path after its autoreset
        assert rows[:9] == list(range(2, 11))
        assert rows[10] == 2
    finally:
        venv.close()
    with pytest.raises(ValueError, match="rgb_array"):
        wmr_gym.PoseRegulationVectorEnv(2, backend=backend, render_mode="human")


def test_sb3_vecenv_render_contract_and_video_recorder(backend: str, tmp_path, monkeypatch) -> None:
    """SB3's VecVideoRecorder records env 0's frames: the recorder's own code runs, with a
    stand-in for moviepy's clip writer (no video encoder is installed or downloaded)."""
    from stable_baselines3.common.vec_env import VecVideoRecorder

    written: list[tuple[int, tuple[int, ...], float]] = []

    class Clip:
        def __init__(self, frames, fps):
            written.append((len(frames), np.asarray(frames[0]).shape, fps))

        def write_videofile(self, path):
            open(path, "wb").close()

    moviepy = types.ModuleType("moviepy")
    clip_mod = types.ModuleType("moviepy.video.io.ImageSequenceClip")
    clip_mod.ImageSequenceClip = Clip
    for name, mod in {
        "moviepy": moviepy,
        "moviepy.video": types.ModuleType("moviepy.video"),
        "moviepy.video.io": types.ModuleType("moviepy.video.io"),
        "moviepy.video.io.ImageSequenceClip": clip_mod,
    }.items():
        monkeypatch.setitem(sys.modules, name, mod)

    venv = SB3VecEnv(2, backend=backend, render_mode="rgb_array", **SHORT)
    assert venv.render_mode == "rgb_array"
    venv.reset()
    images = venv.get_images()
    assert len(images) == 1 and images[0].ndim == 3 and images[0].shape[2] == 3
    assert venv.render().shape == images[0].shape
    rec = VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda step: step == 0, video_length=5)
    rec.reset()
    for _ in range(6):
        rec.step(np.tile(A, (2, 1)))
    rec.close()
    assert written == [(6, images[0].shape, 20)]
    assert list(tmp_path.glob("*.mp4"))
