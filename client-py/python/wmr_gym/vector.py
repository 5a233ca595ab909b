"""A native Gymnasium vector env: N environments stepped by the server in one round trip."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from . import _core, _metrics, modes, spaces
from ._copy import RebuiltOnUnpickle, init_arguments
from ._session import Session


#: Episode seeds drawn per env at a time (see ``PoseRegulationVectorEnv._seeds``).
_SEED_BLOCK = 16


class PoseRegulationVectorEnv(RebuiltOnUnpickle, VectorEnv[NDArray[np.float32], NDArray[np.float32], NDArray[Any]]):
    """N copies of :class:`wmr_gym.PoseRegulationEnv` in one server session.

    Each ``step`` is one request for the whole batch, whether or not episodes end: the server
    resets the envs whose episode ended, with the seeds the request carries, as
    ``metadata["autoreset_mode"]`` says (`autoreset_mode`, one of):

    - ``SAME_STEP`` (the default): the envs that ended are reset within the same step, so the
      next batch steps all of them again. As Gymnasium's ``SyncVectorEnv`` lays them out, the
      last observations are in ``infos["final_obs"]`` (a (num_envs, D) float32 array whose
      rows of the ended envs hold values) and the final infos in ``infos["final_info"]``, a
      dict of arrays: ``metrics`` (one array per metric, ``METRIC_COLUMNS``),
      ``applied_action`` and ``is_success``; each is masked by its ``_name`` entry
      (``infos["_final_obs"]`` for the final observations).
    - ``NEXT_STEP`` (Gymnasium's ``SyncVectorEnv`` default, and what RLlib's env runners
      expect): a step that ends an episode returns its last observation, with ``metrics`` in
      ``infos`` (masked by ``infos["_metrics"]``); the next step ignores that env's action and
      returns its reset observation, reward 0, not terminated. The episodes are the same as
      with ``SAME_STEP`` (same seeds, same dynamics). The reset info of these episodes is not
      in the infos (it would cost a round trip): :meth:`episode_info` reads it.

    Episode seeds after the first reset come from each env's own generator, seeded from the
    reset seed, so a seeded run is reproducible. Arguments as for the single env, plus
    `num_envs` and `autoreset_mode` (an ``AutoresetMode`` or its value, e.g. ``"NextStep"``).
    Planning is the single env's (its docs, "Planning"): with ``include_reference=False`` and
    no residual or tracking reward, no env plans unless a baseline steps it or :meth:`state` is
    read, and the plan's metrics of such episodes are None.

    With ``render_mode="rgb_array"``, ``render()`` draws env 0 as the single env draws itself,
    its path recorded from each of its resets on (one more round trip per step). Copies and
    pickles rebuild the vector env from its arguments, as for the single env.
    """

    metadata: dict[str, Any] = {
        "autoreset_mode": AutoresetMode.SAME_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": 20,
    }

    def __init__(
        self,
        num_envs: int = 1,
        *,
        server_name: str | None = None,
        spawn_server: bool = True,
        backend: str = "server",
        timeout_s: float = 1.0,
        request_timeout_s: float | None = None,
        reset_options: dict[str, Any] | None = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        **config: Any,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"the vector env renders env 0 as 'rgb_array' only, got {render_mode!r}")
        self._init_arguments = init_arguments(
            backend,
            server_name,
            num_envs=num_envs,
            spawn_server=spawn_server,
            timeout_s=timeout_s,
            request_timeout_s=request_timeout_s,
            reset_options=reset_options,
            render_mode=render_mode,
            autoreset_mode=autoreset_mode,
            **config,
        )
        mode = _autoreset_mode(autoreset_mode)
        self._session = Session(
            num_envs,
            config,
            server_name=server_name,
            spawn_server=spawn_server,
            timeout_s=timeout_s,
            request_timeout_s=request_timeout_s,
            backend=backend,
            reset_options=dict(reset_options) if reset_options else None,
        )
        self.num_envs = self._session.num_envs
        self.task_spec: dict[str, Any] = self._session.spec
        self.single_observation_space = spaces.observation_space(self.task_spec)
        self.single_action_space = spaces.action_space(self.task_spec)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self._renderer: Any = None
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self._next_step = mode == AutoresetMode.NEXT_STEP
        self._autoreset = 2 if self._next_step else 1  # the server's code of the mode
        #: NEXT_STEP: the envs whose episode ended on the last step, which the server resets
        #: at this one.
        self._pending = np.zeros(0, dtype=np.intp)
        self._default_options = dict(reset_options or {})
        self._rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        #: the next seeds of each env's generator, drawn _SEED_BLOCK at a time, and how many
        #: of each row are used (a full row: draw again)
        self._seed_rows = np.zeros((self.num_envs, _SEED_BLOCK), dtype=np.uint64)
        self._seeds_used = np.full(self.num_envs, _SEED_BLOCK)
        self._all = np.arange(self.num_envs, dtype=np.uint32)
        #: the seed of each env's next episode, sent with every step for the server's
        #: autoreset: drawn from the env's generator when its episode starts (when
        #: `_drawn_ahead`; a reset without a new seed then starts that episode)
        self._next_seeds = np.zeros(self.num_envs, dtype=np.uint64)
        self._drawn_ahead = np.zeros(self.num_envs, dtype=bool)

    def _reseed(self, i: int, seed: int) -> None:
        """Env i's episode seeds from now on come from a generator seeded with `seed`."""
        self._rngs[i] = np.random.default_rng(seed)
        self._seeds_used[i] = _SEED_BLOCK
        self._drawn_ahead[i] = False

    def _seeds(self, idx: NDArray[np.uint32]) -> NDArray[np.uint64]:
        """The next episode seed of each env of `idx` (unique), from its own generator.

        Drawn in blocks: a generator's block of n draws is the same stream as n single draws
        (NumPy's bounded integers; tested), so the seeds are exactly those of one draw per
        episode, at a fraction of the cost when thousands of envs end together.
        """
        idx = np.asarray(idx, dtype=np.intp)
        for i in idx[self._seeds_used[idx] >= _SEED_BLOCK]:
            self._seed_rows[i] = self._rngs[i].integers(0, _core.SEED_BOUND, size=_SEED_BLOCK)
            self._seeds_used[i] = 0
        out = self._seed_rows[idx, self._seeds_used[idx]]
        self._seeds_used[idx] += 1
        return out

    def _start_seeds(self) -> NDArray[np.uint64]:
        """The seeds of the episodes a reset of every env starts, each env's next (the one
        drawn ahead for its autoreset, if any), and the next ones drawn ahead. A NEXT_STEP env
        whose episode ended at the last step has had its autoreset's seed: its episode is the
        one after."""
        self._drawn_ahead[self._pending] = False
        self._pending = np.zeros(0, dtype=np.intp)
        seeds = self._next_seeds.copy()
        fresh = np.flatnonzero(~self._drawn_ahead)
        if fresh.size:
            seeds[fresh] = self._seeds(fresh)
        self._next_seeds = self._seeds(self._all)
        self._drawn_ahead[:] = True
        return seeds

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Resets every env; an int seed s seeds env i with s + i, a list seeds each env."""
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else seed
            if len(seeds) != self.num_envs:
                raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
            for i, s in enumerate(seeds):
                if s is not None:
                    self._reseed(i, s)
        merged = {**self._default_options, **(options or {})} or None
        obs, infos = self._session.reset(self._all, self._start_seeds(), [merged] * self.num_envs)
        if self.render_mode is not None:
            self._renderer_now().reset(infos[0], self._session.state()[0])
        return obs, self._batch_infos(infos, self._all)

    def reset_each(
        self, seeds: list[int | None], options: list[dict[str, Any]]
    ) -> tuple[NDArray[np.float32], list[dict[str, Any]]]:
        """Resets env i with its own seed ``seeds[i]`` (as :meth:`reset` seeds it; later
        autoresets of env i draw from the same generator) and its own options ``options[i]``
        over the defaults, in one round trip. Returns the observations and one reset-info dict
        per env."""
        if len(seeds) != self.num_envs or len(options) != self.num_envs:
            raise ValueError(f"need {self.num_envs} seeds and options, got {len(seeds)} and {len(options)}")
        for i, s in enumerate(seeds):
            if s is not None:
                self._reseed(i, s)
        merged = [{**self._default_options, **o} for o in options]
        return self._session.reset(self._all, self._start_seeds(), merged)

    def state(self) -> NDArray[np.float64]:
        """True state of every env, (num_envs, len(STATE_COLUMNS)) float64, world frame, SI
        units (columns ``_core.STATE_COLUMNS``); one extra round trip."""
        return self._session.state()

    def step(
        self, actions: Any
    ) -> tuple[
        NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]
    ]:
        """Steps all envs in one round trip; the server resets those whose episode ended (see
        the class docs for the two autoreset modes). Rewards are the task's own float32,
        unconverted."""
        pending = self._pending
        obs, rew, term, trunc, applied, success, final_obs, rows = self.advance(actions)
        ended = term | trunc
        infos: dict[str, Any] = {"applied_action": applied, "is_success": success}
        if self._next_step:
            shown = np.ones(self.num_envs, bool)
            shown[pending] = False
            infos.update(_applied_action=shown, _is_success=shown.copy())
            if ended.any():
                infos.update(metrics=_metrics.batched(rows, ended), _metrics=ended)
            return obs, rew, term, trunc, infos
        every = np.ones(self.num_envs, bool)
        infos.update(_applied_action=every, _is_success=every.copy())
        if ended.any():
            final_info = {
                "metrics": _metrics.batched(rows, ended),
                "_metrics": ended,
                "applied_action": applied,
                "_applied_action": ended,
                "is_success": success,
                "_is_success": ended,
            }
            infos.update(final_obs=final_obs, _final_obs=ended, final_info=final_info, _final_info=ended)
        return obs, rew, term, trunc, infos

    def advance(self, actions: Any) -> tuple[Any, ...]:
        """The step without its infos: (obs, reward, terminated, truncated, applied_action,
        is_success, final_obs, metrics), the last two as the server answers them (final_obs
        (num_envs, D) or None for ``NEXT_STEP``; metrics rows (num_envs, ``METRIC_COLUMNS``),
        see :mod:`wmr_gym._metrics`), each meaningful in the rows of the envs that ended. For
        wrappers that lay out their own infos (the SB3 VecEnv)."""
        batch, mode_arr = modes.split(actions, self.num_envs)
        out = self._session.step_autoreset(batch, mode_arr, self._next_seeds, self._autoreset)
        done = np.flatnonzero(out[2] | out[3])
        # the envs reset in this step start their next episode: draw the one after it
        reset = self._pending if self._next_step else done
        if reset.size:
            self._next_seeds[reset] = self._seeds(reset)
        if self._next_step:
            self._pending = done
        if self._renderer is not None:
            self._render_step(reset)
        return out

    def _render_step(self, reset: NDArray[np.intp]) -> None:
        """Records env 0's state after a step, or starts its new episode's picture when the
        server reset it in this step (two more round trips, only with a render mode)."""
        if reset.size and reset[0] == 0:
            self._renderer.reset(self._session.info(np.zeros(1, np.uint32))[0], self._session.state()[0])
        else:
            self._renderer.add(self._session.state()[0])

    def episode_info(self, index: int) -> dict[str, Any] | None:
        """What env `index`'s current episode drew and planned at its reset (start, goal,
        realised disturbance, plan): the reset info, for an episode an autoreset started; one
        round trip."""
        return self._session.info(np.array([index], dtype=np.uint32))[0]

    def render(self) -> NDArray[np.uint8] | None:
        """``rgb_array``: an image of env 0's episode so far (robot, path, reference, goal).
        Without a render mode: None with a warning."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        return self._renderer_now().draw()

    def _renderer_now(self) -> Any:
        """The renderer of env 0, made on first use (matplotlib only with a render mode)."""
        if self._renderer is None:
            from .render import Renderer

            self._renderer = Renderer("rgb_array", self.metadata["render_fps"])
        return self._renderer

    def _batch_infos(self, infos: list[dict[str, Any]], idx: NDArray[np.uint32]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for j, i in enumerate(idx):
            out = self._add_info(out, infos[j], int(i))
        return out

    def metrics(self, index: int) -> dict[str, Any] | None:
        """Metrics of env `index`'s last finished episode."""
        return self._session.metrics(index)

    @property
    def server_pid(self) -> int | None:
        """Process id of the server the envs run on (None for the local backend or once
        closed): envs of one node that share a server report the same pid."""
        return self._session.server_pid

    def close_extras(self, **kwargs: Any) -> None:
        """Closes the session (a server it started exits after its idle grace period). Safe on
        an env whose constructor failed, which Gymnasium 1.2's ``__del__`` closes too."""
        renderer = getattr(self, "_renderer", None)
        if renderer is not None:
            renderer.close()
            self._renderer = None
        session = getattr(self, "_session", None)
        if session is not None:
            session.close()


def final_metrics(infos: dict[str, Any], index: int) -> dict[str, Any] | None:
    """The metrics dict of env `index`'s episode that ended in the step whose `infos` these
    are (``infos["final_info"]["metrics"]`` with ``SAME_STEP``, ``infos["metrics"]`` with
    ``NEXT_STEP``), as the single env's ``info["metrics"]`` holds them; None when it did not
    end there."""
    metrics = infos.get("final_info", infos).get("metrics")
    return None if metrics is None else _metrics.of_env(metrics, index)


def _autoreset_mode(value: AutoresetMode | str) -> AutoresetMode:
    """The autoreset mode named by `value`; ``SAME_STEP`` and ``NEXT_STEP`` are supported."""
    try:
        mode = AutoresetMode(value)
    except ValueError:
        mode = None
    if mode not in (AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP):
        raise ValueError(
            f"autoreset_mode must be AutoresetMode.SAME_STEP or NEXT_STEP (or 'SameStep', "
            f"'NextStep'), got {value!r}"
        )
    return mode
