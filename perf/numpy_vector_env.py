"""NumPy-batched Gymnasium ``VectorEnv`` of :mod:`reference_env`: the fastest thing a user
would write in Python for N robots.

Why: the performance comparison puts wmr-gym's batched step beside with what a NumPy user would do. Every quantity
is an array of shape (N,) and one ``step`` is a fixed number of NumPy calls whatever N is.
The formulas are written again here (not shared with the scalar env), so that the agreement
test of ``test_reference_env.py`` checks two independent implementations. Observation (13
entries, with the odometry ``v_measured``, ``w_measured``), reward (potential-based shaping, success
bonus, effort and exit penalties, in float64) and termination are those of :mod:`reference_env`;
``infos["is_success"]`` (with its ``_is_success`` mask) is each env's served ``info["is_success"]``.

Autoreset follows Gymnasium's default ``NEXT_STEP`` mode: the step after an env terminated
resets it, ignores its action and returns its first observation with reward 0 (and
``is_success`` False). Reset options
take arrays with one row per env: ``{"start": (N, 3), "goal": (N, 3), "disturbance": (N, 2)}``
(radians, metres), broadcast from a single row.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

import reference_env as ref

try:  # Gymnasium >= 1.1 names the mode; 1.0 has only this behaviour
    from gymnasium.vector import AutoresetMode

    _AUTORESET = {"autoreset_mode": AutoresetMode.NEXT_STEP}
except ImportError:  # pragma: no cover - old Gymnasium
    _AUTORESET = {}


class NumpyVectorEnv(gym.vector.VectorEnv):
    """N copies of the reference task stepped by array operations."""

    metadata = {"render_modes": [], **_AUTORESET}

    def __init__(self, num_envs: int, include_reference: bool = True, **kwargs: Any) -> None:
        self.num_envs = int(num_envs)
        #: Without the reference entries (9-12) nothing is planned nor evaluated for them: the
        #: NumPy counterpart of a wmr-gym config with ``include_reference=False``.
        self.include_reference = bool(include_reference)
        low, high = ref.observation_bounds()
        if not self.include_reference:
            low, high = low[: ref.BASE_LEN], high[: ref.BASE_LEN]
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        n = self.num_envs
        self.pose = np.zeros((n, 3))
        self.goal = np.zeros((n, 3))
        self.goal_sin, self.goal_cos = np.zeros(n), np.ones(n)
        self.d = np.zeros((n, 2))
        self.sign = np.ones(n)
        # [env, row, power]: rows c_x, c_y, c'_x, c'_y, c''_x, c''_y of the path polynomial
        self.poly = np.zeros((n, 6, 6))
        self.k = np.zeros(n, dtype=np.int64)
        self.applied = np.zeros((n, 2))
        self.measured = np.zeros((n, 2))  # odometry over the last step, m/s and rad/s
        self.phi = np.zeros(n)  # potential of the current pose (the reward's s)
        self.needs_reset = np.zeros(n, dtype=bool)
        self._low, self._high = low.astype(np.float64), high.astype(np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._reset_envs(np.ones(self.num_envs, dtype=bool), options or {})
        return self._obs(), {}

    def _reset_envs(self, mask: np.ndarray, opts: dict[str, Any]) -> None:
        """Draws new episodes for the envs in `mask` (options override the draws)."""
        m = int(mask.sum())
        if m == 0:
            return
        rng = self.np_random
        gth = rng.uniform(0.0, 2.0 * np.pi, m)
        sxy = rng.uniform(-ref.START_HALF_WIDTH, ref.START_HALF_WIDTH, (m, 2))
        th0 = rng.uniform(-np.pi, np.pi, m)
        d = rng.uniform(-ref.DISTURBANCE_BOUND, ref.DISTURBANCE_BOUND, (m, 2))
        goal = np.column_stack([np.zeros(m), np.zeros(m), gth])
        if "goal" in opts:
            goal = np.broadcast_to(np.asarray(opts["goal"], dtype=np.float64), (self.num_envs, 3))[mask]
        start = np.column_stack([goal[:, 0] + sxy[:, 0], goal[:, 1] + sxy[:, 1], th0])
        if "start" in opts:
            start = np.broadcast_to(np.asarray(opts["start"], dtype=np.float64), (self.num_envs, 3))[mask]
        if "disturbance" in opts:
            d = np.broadcast_to(np.asarray(opts["disturbance"], dtype=np.float64), (self.num_envs, 2))[mask]
        self.pose[mask] = start
        self.goal[mask] = goal
        self.goal_sin[mask], self.goal_cos[mask] = np.sin(goal[:, 2]), np.cos(goal[:, 2])
        self.d[mask] = d
        if self.include_reference:
            self.sign[mask], self.poly[mask] = _plan(start, goal)
        self.k[mask] = 0
        self.applied[mask] = 0.0
        self.measured[mask] = 0.0
        xg, yg, ce, se = _goal_frame(start, goal, self.goal_sin[mask], self.goal_cos[mask])
        self.phi[mask] = _potential(xg, yg, ce, se)
        self.needs_reset[mask] = False

    def step(self, actions):
        resetting = self.needs_reset.copy()
        a = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 2), -1.0, 1.0)
        v = a[:, 0] * ref.V_MAX + self.d[:, 0]
        w = a[:, 1] * ref.W_MAX + self.d[:, 1]
        # Every env advances; those being reset are overwritten by _reset_envs, and their
        # reward and termination are masked out.
        before = self.pose
        self.pose = np.column_stack(_integrate_arc(before[:, 0], before[:, 1], before[:, 2], v, w, ref.DT))
        self.measured = np.column_stack(_odometry(before, self.pose, ref.DT))
        self.applied = a
        self.k += 1
        self._reset_envs(resetting, {})
        obs, dist, (xg, yg, cos_e, sin_e) = self._observe()
        left = dist > ref.ARENA_RADIUS
        terminated = (left | (self.k >= ref.EPISODE_STEPS)) & ~resetting
        phi = _potential(xg, yg, cos_e, sin_e)
        success = (np.hypot(xg, yg) <= ref.SUCCESS_POSITION) & (np.hypot(cos_e - 1.0, sin_e) <= ref.SUCCESS_HEADING_DISTANCE)
        success &= ~resetting
        reward = ref.W_SHAPING * (ref.GAMMA * phi - self.phi) + ref.W_SUCCESS * success
        reward -= ref.W_EFFORT * (a * a).sum(axis=1) + ref.W_EXIT * left
        reward[resetting] = 0.0
        self.phi = phi
        self.needs_reset = terminated
        infos = {"is_success": success, "_is_success": np.ones(self.num_envs, dtype=bool)}
        return obs, reward, terminated, np.zeros(self.num_envs, dtype=bool), infos

    def _obs(self) -> np.ndarray:
        return self._observe()[0]

    def _observe(self) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
        """The float32 observations, and (float64) each centre's distance to its goal and the
        goal-frame pose (x, y clipped, cos e, sin e), which the reward reuses."""
        x, y, th = self.pose[:, 0], self.pose[:, 1], self.pose[:, 2]
        s, c = self.goal_sin, self.goal_cos
        dx, dy = x - self.goal[:, 0], y - self.goal[:, 1]
        pose = _goal_frame(self.pose, self.goal, s, c)
        t = self.k * ref.DT
        base = [
            *pose, (ref.TAU - t) / ref.TAU,
            self.applied[:, 0], self.applied[:, 1],
            self.measured[:, 0] / ref.V_MAX, self.measured[:, 1] / ref.W_MAX,
        ]
        if self.include_reference:
            zx = x + self.sign * ref.L * np.cos(th)
            zy = y + self.sign * ref.L * np.sin(th)
            rx, ry, vx, vy = _reference(self.poly, t)
            rx, ry = rx - zx, ry - zy
            base += [c * rx + s * ry, -s * rx + c * ry, c * vx + s * vy, -s * vx + c * vy]
        obs = np.column_stack(base)
        return np.clip(obs, self._low, self._high).astype(np.float32), np.hypot(dx, dy), pose

    def close_extras(self, **kwargs: Any) -> None:
        pass


def _integrate_arc(x, y, th, v, w, dt):
    """Exact arc of (1) over dt, elementwise (small-angle series where |w dt / 2| < 1e-4)."""
    half = 0.5 * w * dt
    small = np.abs(half) < 1e-4
    safe = np.where(small, 1.0, half)
    sinc = np.where(small, 1.0 - half * half / 6.0, np.sin(safe) / safe)
    dist = v * dt * sinc
    mid = th + half
    return x + dist * np.cos(mid), y + dist * np.sin(mid), th + 2.0 * half


def _odometry(before: np.ndarray, after: np.ndarray, dt: float):
    """Body velocities (v, w) of the arcs from the (M, 3) poses `before` to `after` in dt: the
    inverse of :func:`_integrate_arc`, elementwise."""
    dth = after[:, 2] - before[:, 2]
    half = 0.5 * dth
    small = np.abs(half) < 1e-4
    safe = np.where(small, 1.0, half)
    sinc = np.where(small, 1.0 - half * half / 6.0, np.sin(safe) / safe)
    mid = before[:, 2] + half
    along = (after[:, 0] - before[:, 0]) * np.cos(mid) + (after[:, 1] - before[:, 1]) * np.sin(mid)
    return along / (dt * sinc), dth / dt


def _goal_frame(pose: np.ndarray, goal: np.ndarray, goal_sin: np.ndarray, goal_cos: np.ndarray):
    """x, y (clipped to the position bound), cos e, sin e of the (M, 3) poses in their goal frames."""
    dx, dy = pose[:, 0] - goal[:, 0], pose[:, 1] - goal[:, 1]
    e = pose[:, 2] - goal[:, 2]
    b = ref.POSITION_BOUND
    xg = np.clip(goal_cos * dx + goal_sin * dy, -b, b)
    yg = np.clip(-goal_sin * dx + goal_cos * dy, -b, b)
    return xg, yg, np.cos(e), np.sin(e)


def _potential(xg, yg, cos_e, sin_e):
    """``phi = -(p + W_HEADING * h)`` of goal-frame poses (``reward.rs::potential``)."""
    return -(np.hypot(xg, yg) + ref.W_HEADING * np.hypot(cos_e - 1.0, sin_e))


def _plan(start: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Direction signs (M,) and quintic coefficients (M, 2, 6) of the centre paths."""
    d = goal[:, :2] - start[:, :2]
    dist = np.hypot(d[:, 0], d[:, 1])
    sign = np.where(np.cos(np.arctan2(d[:, 1], d[:, 0]) - start[:, 2]) >= 0.0, 1.0, -1.0)
    beta = np.where(sign > 0, 0.0, np.pi)
    reach = (ref.TANGENT_GAIN * np.maximum(dist, 1.0))[:, None]
    a0, a1 = start[:, 2] + beta, goal[:, 2] + beta
    v0 = reach * np.column_stack([np.cos(a0), np.sin(a0)])
    v1 = reach * np.column_stack([np.cos(a1), np.sin(a1)])
    coef = np.stack(
        [start[:, :2], v0, np.zeros_like(v0), 10 * d - 6 * v0 - 4 * v1, -15 * d + 8 * v0 + 7 * v1, 6 * d - 3 * v0 - 3 * v1],
        axis=-1,
    )  # (M, 2, 6): monomial coefficients of c(u) per axis
    poly = np.zeros((len(start), 6, 6))
    poly[:, 0:2] = coef
    poly[:, 2:4, :5] = coef[:, :, 1:] * np.arange(1, 6)  # c'(u)
    poly[:, 4:6, :4] = coef[:, :, 2:] * (np.arange(2, 6) * np.arange(1, 5))  # c''(u)
    return sign, poly


def _reference(poly: np.ndarray, t: np.ndarray):
    """z^d(t) and dz^d/dt for every env: cosine law u(t), then c, c', c'' in one batched
    product of the (N, 6, 6) polynomial rows with the powers of u."""
    a = np.pi * np.clip(t, 0.0, ref.TAU) / ref.TAU
    u = 0.5 * (1.0 - np.cos(a))
    du = np.where((t > 0.0) & (t < ref.TAU), 0.5 * np.pi / ref.TAU * np.sin(a), 0.0)
    powers = u[:, None] ** np.arange(6)
    px, py, d1x, d1y, d2x, d2y = np.einsum("nrk,nk->rn", poly, powers)
    n2 = np.maximum(d1x * d1x + d1y * d1y, ref.MIN_TANGENT_SQ)
    n = np.sqrt(n2)
    tx, ty = d1x / n, d1y / n
    k = ref.L * (d1x * d2y - d1y * d2x) / n2
    return px + ref.L * tx, py + ref.L * ty, du * (d1x - k * ty), du * (d1y + k * tx)
