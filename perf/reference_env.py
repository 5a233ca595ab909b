"""Pure-Python reference of the served pose-regulation task, as a user would write it.

Why: the performance comparison needs the env a user would write *instead* of
wmr-gym. It follows the served task (``envs/src/task``) entry for entry, so that a step of it
does the same work as a step on the server:

* unicycle (1) with a constant disturbance d added after saturation, integrated exactly along
  the arc over one control period (``robot.rs::integrate_arc``);
* action ``(v / v_max, w / w_max)`` clipped to [-1, 1]; dt = 0.05 s, tau = 30 s (600 steps);
* the 13-entry observation of ``spec.rs`` with the same bounds and clipping (goal-frame pose,
  cos/sin heading error, time to go, applied command, measured velocity (odometry: the body
  velocity of the arc from the previous pose to the new one, ``task/mod.rs::odometry``, / v_max
  and w_max, clipped to +-2, 0 at reset), reference z^d - z and dz^d in the goal frame);
* the reward of ``reward.rs::step_reward``: potential-based shaping
  ``W_SHAPING * (GAMMA * phi(s') - phi(s))`` with ``phi = -(p + W_HEADING * h)`` (p the centre
  distance, h = |(cos e, sin e) - (1, 0)|, of the true pose in the goal frame), plus
  ``W_SUCCESS`` on each step that ends within 5 cm / 5 deg, minus ``W_EFFORT * |a|^2``, minus
  ``W_EXIT`` on leaving the arena; ``info["is_success"]`` as the served env reports it;
* termination at t = tau or on leaving the arena disc.

The server computes the reward in ``f32`` from the ``f32`` goal-frame pose; this reference
computes the same formula in ``float`` (f64), so rewards agree to f32 rounding (~1e-5), not bit
for bit, and the success test compares against the tolerances rounded to ``f32`` as the server's.

One simplification, which favours this reference: the ``centre`` reference is one quintic
Hermite curve per episode (the direction from the sign of the goal's bearing, both end-tangent
gains 0.8) instead of the server's grid search over ~360 candidates at reset. Per step the
work is the same (one quintic and one cosine-law evaluation).

Scalar maths uses :mod:`math`, not NumPy: for one env that is what is fast in CPython.
Reset draws use ``self.np_random`` as Gymnasium envs do. Reset options (radians, metres):
``{"start": (x, y, theta), "goal": (x, y, theta), "disturbance": (d1, d2)}``; any may be omitted.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

#: Registered id: ``gym.make(ENV_ID)`` builds this env; ``gym.make_vec(ENV_ID, N,
#: vectorization_mode="vector_entry_point")`` builds :class:`numpy_vector_env.NumpyVectorEnv`.
ENV_ID = "WMRRef/PoseRegulation-v0"

# Task defaults of envs/src/task/config.rs and scenario.rs.
TAU = 30.0
DT = 0.05
L = 0.1
V_MAX = 1.0
W_MAX = 3.0
START_HALF_WIDTH = 5.0
ARENA_RADIUS = 15.0
DISTURBANCE_BOUND = 0.15
# Reward weights of config.rs (RewardWeights, shaped form) and the success tolerance.
W_SHAPING, W_HEADING, GAMMA, W_SUCCESS, W_EFFORT, W_EXIT = 10.0, 0.5, 1.0, 1.0, 0.01, 10.0
SUCCESS_POSITION_M, SUCCESS_HEADING_DEG = 0.05, 5.0
#: The tolerances as the server compares them (``reward.rs::within``, in f32): the centre
#: distance, and the heading distance 2 sin(tol / 2) of the heading tolerance.
SUCCESS_POSITION = float(np.float32(SUCCESS_POSITION_M))
SUCCESS_HEADING_DISTANCE = float(np.float32(2.0 * math.sin(0.5 * math.radians(SUCCESS_HEADING_DEG))))
EPISODE_STEPS = max(1, round(TAU / DT))
# Observation bounds of spec.rs.
POSITION_BOUND = 2.0 * ARENA_RADIUS
REF_SPEED_BOUND = 10.0
ODOMETRY_BOUND = 2.0
#: Observation entries in the order of ``spec.rs::space_spec`` (``spec.rs::index``).
OBS_NAMES = (
    "x_goal", "y_goal", "cos_heading_error", "sin_heading_error", "time_to_go",
    "v_applied", "w_applied", "v_measured", "w_measured",
    "ref_dx_goal", "ref_dy_goal", "ref_vx_goal", "ref_vy_goal",
)
OBS_DIM = len(OBS_NAMES)
V_MEASURED, W_MEASURED = OBS_NAMES.index("v_measured"), OBS_NAMES.index("w_measured")
#: Entries 0 .. BASE_LEN - 1 follow the served task exactly; the reference entries after them
#: come from the simpler planner (see above).
BASE_LEN = OBS_NAMES.index("ref_dx_goal")
#: End-tangent length of the quintic centre path, as a fraction of max(distance, 1 m).
TANGENT_GAIN = 0.8
#: Floor of |c'(u)|^2 so that a (measure-zero) cusp cannot divide by zero.
MIN_TANGENT_SQ = 1e-12


def observation_bounds() -> tuple[np.ndarray, np.ndarray]:
    """Low and high of the 13 observation entries (:data:`OBS_NAMES`), in the order of ``spec.rs``."""
    p, r, o = POSITION_BOUND, REF_SPEED_BOUND, ODOMETRY_BOUND
    low = np.array([-p, -p, -1, -1, 0, -1, -1, -o, -o, -p, -p, -r, -r], dtype=np.float32)
    high = np.array([p, p, 1, 1, 1, 1, 1, o, o, p, p, r, r], dtype=np.float32)
    return low, high


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def plan_quintic(x0: float, y0: float, th0: float, gx: float, gy: float, gth: float) -> tuple[float, list[float], list[float]]:
    """Direction sign (+1 forward, -1 backward) and the monomial coefficients (x, y) of the
    quintic Hermite centre path from the start pose to the goal pose (``centre_path.rs``)."""
    dx, dy = gx - x0, gy - y0
    dist = math.hypot(dx, dy)
    sign = 1.0 if math.cos(math.atan2(dy, dx) - th0) >= 0.0 else -1.0
    beta = 0.0 if sign > 0 else math.pi
    reach = TANGENT_GAIN * max(dist, 1.0)
    a0, a1 = th0 + beta, gth + beta
    coefs = []
    for p0, d, v0, v1 in ((x0, dx, reach * math.cos(a0), reach * math.cos(a1)),
                          (y0, dy, reach * math.sin(a0), reach * math.sin(a1))):
        coefs.append([p0, v0, 0.0, 10 * d - 6 * v0 - 4 * v1, -15 * d + 8 * v0 + 7 * v1, 6 * d - 3 * v0 - 3 * v1])
    return sign, coefs[0], coefs[1]


def reference_at(cx: list[float], cy: list[float], t: float) -> tuple[float, float, float, float]:
    """z^d(t) and dz^d/dt of the path under the cosine time law over [0, tau]."""
    if t >= TAU:
        u, du = 1.0, 0.0
    elif t <= 0.0:
        u, du = 0.0, 0.0
    else:
        a = math.pi * t / TAU
        u, du = 0.5 * (1.0 - math.cos(a)), 0.5 * math.pi / TAU * math.sin(a)
    px = cx[0] + u * (cx[1] + u * (cx[2] + u * (cx[3] + u * (cx[4] + u * cx[5]))))
    py = cy[0] + u * (cy[1] + u * (cy[2] + u * (cy[3] + u * (cy[4] + u * cy[5]))))
    d1x = cx[1] + u * (2 * cx[2] + u * (3 * cx[3] + u * (4 * cx[4] + u * 5 * cx[5])))
    d1y = cy[1] + u * (2 * cy[2] + u * (3 * cy[3] + u * (4 * cy[4] + u * 5 * cy[5])))
    d2x = 2 * cx[2] + u * (6 * cx[3] + u * (12 * cx[4] + u * 20 * cx[5]))
    d2y = 2 * cy[2] + u * (6 * cy[3] + u * (12 * cy[4] + u * 20 * cy[5]))
    n2 = max(d1x * d1x + d1y * d1y, MIN_TANGENT_SQ)
    n = math.sqrt(n2)
    tx, ty = d1x / n, d1y / n
    k = L * (d1x * d2y - d1y * d2x) / n2
    return px + L * tx, py + L * ty, du * (d1x - k * ty), du * (d1y + k * tx)


def integrate_arc(x: float, y: float, th: float, v: float, w: float, dt: float) -> tuple[float, float, float]:
    """Exact solution of (1) over dt with (v, w) held: a circular arc (``robot.rs``)."""
    dth = w * dt
    half = 0.5 * dth
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    dist = v * dt * sinc
    return x + dist * math.cos(th + half), y + dist * math.sin(th + half), th + dth


def odometry(x0: float, y0: float, th0: float, x1: float, y1: float, th1: float, dt: float) -> tuple[float, float]:
    """The body velocity (v, w) that moves pose 0 to pose 1 in dt along a circular arc: the
    inverse of :func:`integrate_arc` (``task/mod.rs::odometry``)."""
    dth = th1 - th0
    half = 0.5 * dth
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    mid = th0 + half
    along = (x1 - x0) * math.cos(mid) + (y1 - y0) * math.sin(mid)
    return along / (dt * sinc), dth / dt


def potential(xg: float, yg: float, cos_e: float, sin_e: float) -> float:
    """``phi = -(p + W_HEADING * h)`` of a goal-frame pose (``reward.rs::potential``)."""
    return -(math.hypot(xg, yg) + W_HEADING * math.hypot(cos_e - 1.0, sin_e))


def within_tolerance(xg: float, yg: float, cos_e: float, sin_e: float) -> bool:
    """The goal-frame pose is within the success tolerance (``reward.rs::within``)."""
    return math.hypot(xg, yg) <= SUCCESS_POSITION and math.hypot(cos_e - 1.0, sin_e) <= SUCCESS_HEADING_DISTANCE


class ReferenceEnv(gym.Env):
    """The pose-regulation task in pure Python: one robot, one goal, one constant disturbance."""

    metadata = {"render_modes": []}

    def __init__(self) -> None:
        low, high = observation_bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._k = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        opts = options or {}
        rng = self.np_random
        gth = float(rng.uniform(0.0, 2.0 * math.pi))
        sx, sy = (float(v) for v in rng.uniform(-START_HALF_WIDTH, START_HALF_WIDTH, 2))
        th0 = float(rng.uniform(-math.pi, math.pi))
        d = rng.uniform(-DISTURBANCE_BOUND, DISTURBANCE_BOUND, 2)
        self.goal = tuple(float(v) for v in opts.get("goal", (0.0, 0.0, gth)))
        start = tuple(float(v) for v in opts.get("start", (self.goal[0] + sx, self.goal[1] + sy, th0)))
        self.d = tuple(float(v) for v in opts.get("disturbance", d))
        self.x, self.y, self.th = start
        self.sign, self.cx, self.cy = plan_quintic(*start, *self.goal)
        self._k = 0
        self.applied = (0.0, 0.0)
        self.measured = (0.0, 0.0)
        pose = self._goal_frame()
        self.phi = potential(*pose)
        return self._obs(pose), {}

    def step(self, action):
        a0 = _clip(float(action[0]), -1.0, 1.0)
        a1 = _clip(float(action[1]), -1.0, 1.0)
        v, w = a0 * V_MAX, a1 * W_MAX
        x0, y0, th0 = self.x, self.y, self.th
        self.x, self.y, self.th = integrate_arc(x0, y0, th0, v + self.d[0], w + self.d[1], DT)
        self.measured = odometry(x0, y0, th0, self.x, self.y, self.th, DT)
        self._k += 1
        self.applied = (a0, a1)
        gx, gy, _ = self.goal
        left = math.hypot(self.x - gx, self.y - gy) > ARENA_RADIUS
        terminated = left or self._k >= EPISODE_STEPS
        pose = self._goal_frame()
        phi, self.phi = self.phi, potential(*pose)
        success = within_tolerance(*pose)
        reward = (
            W_SHAPING * (GAMMA * self.phi - phi)
            + (W_SUCCESS if success else 0.0)
            - W_EFFORT * (a0 * a0 + a1 * a1)
            - (W_EXIT if left else 0.0)
        )
        return self._obs(pose), reward, terminated, False, {"is_success": success}

    def _goal_frame(self) -> tuple[float, float, float, float]:
        """The pose in the goal frame as the observation holds it: x, y (clipped), cos e, sin e."""
        gx, gy, gth = self.goal
        s, c = math.sin(gth), math.cos(gth)
        dx, dy = self.x - gx, self.y - gy
        e = self.th - gth
        p = POSITION_BOUND
        return _clip(c * dx + s * dy, -p, p), _clip(-s * dx + c * dy, -p, p), math.cos(e), math.sin(e)

    def _obs(self, pose: tuple[float, float, float, float]) -> np.ndarray:
        gth = self.goal[2]
        s, c = math.sin(gth), math.cos(gth)
        t = self._k * DT
        zx = self.x + self.sign * L * math.cos(self.th)
        zy = self.y + self.sign * L * math.sin(self.th)
        rx, ry, vx, vy = reference_at(self.cx, self.cy, t)
        rx, ry = rx - zx, ry - zy
        p, r, o = POSITION_BOUND, REF_SPEED_BOUND, ODOMETRY_BOUND
        return np.array(
            [
                *pose,
                _clip((TAU - t) / TAU, 0.0, 1.0),
                self.applied[0],
                self.applied[1],
                _clip(self.measured[0] / V_MAX, -o, o),
                _clip(self.measured[1] / W_MAX, -o, o),
                _clip(c * rx + s * ry, -p, p),
                _clip(-s * rx + c * ry, -p, p),
                _clip(c * vx + s * vy, -r, r),
                _clip(-s * vx + c * vy, -r, r),
            ],
            dtype=np.float32,
        )


def register() -> None:
    """Registers :data:`ENV_ID` (idempotent), with the NumPy batch as its vector entry point."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point=ReferenceEnv,
            vector_entry_point="numpy_vector_env:NumpyVectorEnv",
        )


register()
