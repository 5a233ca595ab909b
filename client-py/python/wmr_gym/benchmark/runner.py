"""Runs one policy over the episodes of a suite, in batches on the package's vector env.

Each batch of up to ``num_envs`` episodes is reset with its own seeds and options and then
stepped together, one server round trip per step for the whole batch (plus one per step for
the true state when the batch is traced). Baselines stay server-side: their ``predict``
returns a :class:`~wmr_gym.modes.BaselineAction` the env turns into the PI/STC step mode.
Metrics are the metrics the env reports at episode end (``info["final_info"]["metrics"]``), i.e.
exactly what ``wmr-server baseline`` computes for the same run; the return is the sum of the
rewards the env served over the episode (so it is the reward of the session's config).
A policy may change some options of every episode (a model runs at the control period it was
trained at, see :meth:`Policy.options`); the results then hold the episodes as they ran.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from .. import _metrics
from ..vector import PoseRegulationVectorEnv
from .policies import Policy
from .records import EpisodeResult
from .suites import Episode, Suite

class EpisodeVectorEnv(PoseRegulationVectorEnv):
    """The package's vector env, with per-env reset options and the true state of the batch.

    :class:`PoseRegulationVectorEnv` resets every env with the same options; a benchmark
    batch needs a different start, goal and seed per env. Stepping, autoreset and metrics are
    the parent's, unchanged.
    """

    def reset_episodes(self, episodes: list[Episode]) -> tuple[NDArray[np.float32], list[dict[str, Any]]]:
        """Resets env i with ``episodes[i]`` (all envs: ``len(episodes) == num_envs``).

        The server seed of each env is drawn from its reset seed as the single env does, so
        the episode is the one ``PoseRegulationEnv.reset(seed=e.seed, options=e.options)`` runs;
        later autoresets of env i draw from the same generator.
        """
        if len(episodes) != self.num_envs:
            raise ValueError(f"need {self.num_envs} episodes, got {len(episodes)}")
        out = self.reset_each([e.seed for e in episodes], [e.options for e in episodes])
        # every policy gets every metric: a config that reads no plan (a model trained without
        # the reference entries) would not plan, and its point error, tracking MSE, direction
        # and trajectory would be absent. A state read plans every env now, at t = 0, which
        # changes nothing of the episodes (the plan is the one a reset makes).
        self.state()
        return out

    def true_state(self) -> NDArray[np.float64]:
        """True state of every env, (num_envs, len(STATE_COLUMNS)), world frame."""
        return self.state()


def _batches(episodes: tuple[Episode, ...], size: int) -> list[list[Episode]]:
    return [list(episodes[i : i + size]) for i in range(0, len(episodes), size)]


def run_policy(
    policy: Policy,
    suite: Suite,
    venv: EpisodeVectorEnv,
    *,
    v_max: float,
    w_max: float,
    trace_episodes: int = 0,
    on_steps: Callable[[int], None] | None = None,
) -> list[EpisodeResult]:
    """Runs `policy` on every episode of `suite` using `venv`; results in episode order.

    The first `trace_episodes` episodes get a trace (one extra round trip per step of the
    batches they are in). `on_steps(n)` is called with the number of env steps of real
    episodes done at each step (for a progress bar). `v_max`/`w_max` turn the applied,
    normalised command back into m/s and rad/s for traces.
    """
    policy.bind(venv.task_spec)
    k = venv.num_envs
    results: list[EpisodeResult] = []
    changes = policy.options()
    episodes = tuple(replace(e, options={**e.options, **changes}) for e in suite.episodes)
    for batch in _batches(episodes, k):
        m = len(batch)
        padded = batch + [batch[-1]] * (k - m)  # repeats keep every env in a live episode
        results.extend(
            _run_batch(policy, venv, padded, m, v_max, w_max, trace_episodes - len(results), on_steps)
        )
    return results


def _run_batch(
    policy: Policy,
    venv: EpisodeVectorEnv,
    episodes: list[Episode],
    m: int,
    v_max: float,
    w_max: float,
    n_trace: int,
    on_steps: Callable[[int], None] | None,
) -> list[EpisodeResult]:
    obs, infos = venv.reset_episodes(episodes)
    policy.begin(episodes)
    traced = list(range(min(m, max(n_trace, 0))))
    rows: dict[int, list[NDArray[np.float64]]] = {i: [] for i in traced}
    metrics: dict[int, dict[str, Any]] = {}
    returns = np.zeros(venv.num_envs, dtype=np.float64)
    ended = np.zeros(venv.num_envs, dtype=bool)
    scale = np.array([v_max, w_max])
    while len(metrics) < m:
        state = venv.true_state() if any(i not in metrics for i in traced) else None
        action = policy.act(obs)
        obs, reward, term, trunc, applied_action, _, _, metric_rows = venv.advance(action)
        returns += np.where(ended, 0.0, reward)  # an ended env's autoreset episode is not counted
        live = m - len(metrics)
        if state is not None:
            applied = np.asarray(applied_action, dtype=np.float64) * scale
            for i in traced:
                if i not in metrics:
                    rows[i].append(np.concatenate([state[i], applied[i]]))
        for i in np.flatnonzero(term | trunc):
            if i < m and i not in metrics:
                metrics[int(i)] = _metrics.as_dict(metric_rows[i])
        ended |= term | trunc
        if on_steps is not None:
            on_steps(live)
    return [
        EpisodeResult(
            episodes[i], infos[i], metrics[i], np.array(rows[i]) if i in rows else None, float(returns[i])
        )
        for i in range(m)
    ]
