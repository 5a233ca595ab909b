"""The single-environment Gymnasium API of the pose-regulation task."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from . import _core, _metrics, modes, spaces
from ._copy import RebuiltOnUnpickle, init_arguments
from ._session import Session, check_actions
from .errors import RequestError

_F32 = np.dtype(np.float32)
#: The action sent with a baseline's step (the server ignores it).
_ZERO_ACTION = np.zeros(2, dtype=np.float32)


class PoseRegulationEnv(RebuiltOnUnpickle, gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """Fixed-time pose regulation of a perturbed differential-drive robot.

    ## Description
    A unicycle robot (Becerra, Colunga and Romero, *Robust trajectory tracking controllers for
    pose-regulation of wheeled mobile robots*, eq. 1) must bring the position of its centre and
    its heading to a goal pose exactly at t = tau, while an unknown matched disturbance
    d = (d1 on v, d2 on w) acts on its velocity inputs. The dynamics are simulated in Rust by a
    wmr-gym server (started automatically, shared memory transport); positions are in metres,
    angles in radians, time in seconds. The goal frame has its origin at the goal position and
    its x axis along the goal heading.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``, both entries scaled to the session's velocity limits and
    clipped; the disturbance adds after saturation, as in (1).

    | Num | Action | Unit |
    |-----|--------|------|
    | 0 | translational velocity v / v_max | 1 |
    | 1 | rotational velocity w / w_max | 1 |

    With ``residual="pi"`` or ``"stc"`` (config) the action is instead a correction added to
    that baseline's command, computed server-side each step: the applied command is
    ``clip(baseline + residual_scale * a * (v_max, w_max))`` (``residual_scale`` default 0.2),
    so the zero action is the baseline and a learner starts at its performance.

    Passing the action of :class:`wmr_gym.baselines.PI` or :class:`~wmr_gym.baselines.STC`
    makes the server apply that controller instead (see :mod:`wmr_gym.modes`).

    ## Observation Space
    ``Box(float32)`` with bounds served by the server (``env.spec_table`` lists them):

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0 | x of the robot centre in the goal frame | m |
    | 1 | y of the robot centre in the goal frame | m |
    | 2 | cos of the heading error theta - theta_goal | 1 |
    | 3 | sin of the heading error | 1 |
    | 4 | time to go (tau - t) / tau | 1 |
    | 5 | v applied over the last step / v_max | 1 |
    | 6 | w applied over the last step / w_max | 1 |
    | 7 | v measured over the last step (odometry: v + d1) / v_max, in [-2, 2] | 1 |
    | 8 | w measured over the last step (odometry: w + d2) / w_max, in [-2, 2] | 1 |
    | 9, 10 | baseline reference z^d(t) - z, goal frame (with ``include_reference``) | m |
    | 11, 12 | dz^d/dt, goal frame (with ``include_reference``) | m/s |
    | next 4 | estimated pose as entries 0-3 (with ``observe_estimate="beside"``) | m, 1 |
    | next 2 | estimated d1 / v_max, d2 / w_max, in [-2, 2] (with ``observe_estimate``) | 1 |
    | last 3 | the goal seen from the robot: its x ahead, y to the left, distance (with ``include_body_goal``) | m |

    The entries are numbered without gaps: without the reference the estimate entries follow
    entry 8. With ``observe_estimate="instead"`` entries 0-3, the body-frame goal and the
    reference entries' z read the estimated pose instead of the measured one.

    The measured velocity is the arc that joins the last two measured poses, so the difference
    of entries 7/8 and 5/6 is the disturbance acting now: a memoryless policy can reject an
    unknown constant d.

    ``include_body_goal=True`` (off by default, so the shipped models keep their observation)
    adds the goal in the robot's own frame. Driving toward the goal is then a linear function
    of the observation, where from entries 0-3 alone a network must learn a product of
    position and heading: it is what makes PPO learn this task in minutes (the ``ppo`` recipe
    sets it; ``docs/results.md`` has the curves).

    ## Rewards
    Potential-based shaping of the pose error (Ng, Harada and Russell 1999) plus a success
    bonus, in ``float32`` (``envs/src/task/reward.rs``). With p the centre's distance to the
    goal, h = |(cos e, sin e) - (1, 0)| = 2 |sin(e / 2)| the heading distance (about |e| in
    rad) and phi = -(p + w_head * h):

    | Term | Per step | Default |
    |------|----------|---------|
    | shaping | ``w_shape * (gamma * phi(s') - phi(s))`` | w_shape 10 per m, w_head 0.5 m, gamma 1 |
    | success | ``+w_success`` when s' is within the ``success`` tolerance | 1, at 5 cm / 5 deg |
    | effort | ``-w_effort * |a|^2``, a the normalised command applied | 0.01 |
    | exit | ``-w_exit`` on the step that leaves the arena | 10 |

    With gamma = 1 the shaping sums to the pose error removed over the episode (10 per metre),
    so an episode's return compares across policies; standing still earns nothing, arriving
    early and staying earns the bonus on every remaining step. Set ``reward={"gamma": 0.99}``
    (the learner's discount) for exactly policy-invariant shaping. ``reward={"form": "goal"}``
    gives the goal env's reward of goals alone. The paper's metrics (``info["metrics"]``) are
    kept apart from the reward.

    ## Starting State
    Seeded: the start uniform in goal + [-h, h]^2 with any heading, the goal heading uniform in
    [0, 2 pi), the disturbance drawn from the configured model. ``reset(options=...)`` fixes any
    of them: ``scenario`` (a paper case: fig4-theta0, fig4-theta150, fig4-theta220,
    fig4-theta315, fig7-p1 .. fig7-p4), ``start`` and ``goal`` ([x m, y m, theta deg]),
    ``disturbance`` ([d1, d2] or a model object), ``noise``, ``tau``, ``control_period``,
    ``reference`` ("paper" or "centre"). Unknown keys raise :class:`~wmr_gym.errors.RequestError`.

    ## Episode End
    Terminated at t = tau (time to go is observed) or when the centre leaves the arena disc.
    Never truncated by the env itself; wrap it in ``TimeLimit`` for that. Every step's
    ``info["is_success"]`` says whether the true pose is within the ``success`` tolerance
    (config, default ``{"position_m": 0.05, "heading_deg": 5.0}``), so on the final step it is
    the episode's success (SB3's Monitor and HER log it). On the final step ``info["metrics"]``
    holds the run's metrics exactly as ``wmr-server baseline`` computes them.

    ## Estimator
    ``estimator="ekf"`` runs an extended Kalman filter over (x, y, theta, d1, d2) beside the
    plant (``envs/src/estimator/``), its noise levels derived from the episode's ``noise`` and
    ``disturbance`` models unless ``estimator_params`` sets them. The server-side baselines
    (and a residual's baseline) then act on the estimated pose; ``feedforward=True`` makes them
    subtract the estimated d from their command. ``info["metrics"]`` then has the RMS errors of
    the estimate (``estimate_position_rms_m``, ``estimate_heading_rms_deg``,
    ``estimate_d1_rms``, ``estimate_d2_rms``; ``None`` without an estimator). The default,
    ``"none"``, is the paper's loop on the measured pose.

    ## Planning
    The baseline reference is planned only when something needs it: in every episode when the
    config reads it (``include_reference``, the default; ``residual``; a ``tracking`` reward
    weight), else at the first baseline step, or at a :meth:`state` read (a render mode reads
    one after every reset and step). The plan is the one a reset would make and changes nothing
    of the episode. An episode that never planned has ``None`` for what is defined against the
    plan: ``final_point_error_m``, ``tracking_mse_m2``, ``direction`` and ``trajectory`` in
    ``info["metrics"]``, and ``direction`` and ``trajectory`` in the reset info (which never
    plans by itself in such a config); one planned after its first step has all of them but
    ``tracking_mse_m2``.

    ## Arguments
    ``gym.make("WMR/PoseRegulation-v0", render_mode=None, server_name=None, spawn_server=True,
    backend="server", timeout_s=1.0, request_timeout_s=None, reset_options=None, **config)``
    where `config` is the
    session's task config (``tau``, ``control_period``, ``v_max``, ``w_max``,
    ``start_half_width``, ``goal_half_width``, ``arena_radius``, ``disturbance``, ``noise``,
    ``reference``, ``include_reference``, ``include_body_goal``, ``reward``, ``success``, ``residual``,
    ``residual_scale``, ``estimator``, ``estimator_params``, ``feedforward``,
    ``observe_estimate``) and `reset_options` are merged under the
    options of every reset. The env runs on a wmr-gym server (`server_name`, default the
    per-user name): one that answers there is attached to, else (with `spawn_server`) a shared
    one is started, which serves every process that attaches and exits by itself once no
    client has been connected for its idle grace period (30 s, ``$WMR_GYM_SERVER_GRACE_S``).
    ``backend="local"`` instead steps the same Rust task in this process, an explicit opt-in
    for debugging and for measuring the transport. `timeout_s` bounds the connect (finding the
    server and its hello: ``ServerUnavailable`` past it), `request_timeout_s` every later
    request (default 10 s or ``$WMR_GYM_REQUEST_TIMEOUT_S``: ``ServerTimeout`` past it, naming
    the server and its pid). Every number of the config and of the reset options has a physical
    range (``envs/src/limits.rs``); a value outside it is refused by name. A refused reset
    leaves the env needing a reset: ``step`` then says so.

    ## Rendering
    With a render mode the env records the true state after every step from each reset on (one
    more round trip per step), so ``render()`` draws the whole episode so far: the centre's
    path, the virtual point, the baseline reference and the goal.

    ## Copying
    ``pickle``, ``cloudpickle`` and ``copy.deepcopy`` give a new env built from the same
    arguments on the same server (its name resolved when the env was made): a new session,
    unreset; the episode in progress is not copied (see :mod:`wmr_gym._copy`).

    ## Version History
    * v0: initial release; the reward is potential-based shaping with a success bonus, the
      observation has the measured velocity (entries 7, 8), ``info["is_success"]``, residual
      mode.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 20}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        server_name: str | None = None,
        spawn_server: bool = True,
        backend: str = "server",
        timeout_s: float = 1.0,
        request_timeout_s: float | None = None,
        reset_options: dict[str, Any] | None = None,
        **config: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self._init_arguments = init_arguments(
            backend,
            server_name,
            render_mode=render_mode,
            spawn_server=spawn_server,
            timeout_s=timeout_s,
            request_timeout_s=request_timeout_s,
            reset_options=reset_options,
            **config,
        )
        self._session = Session(
            1,
            config,
            server_name=server_name,
            spawn_server=spawn_server,
            timeout_s=timeout_s,
            request_timeout_s=request_timeout_s,
            backend=backend,
        )
        self.task_spec: dict[str, Any] = self._session.spec
        self.observation_space = spaces.observation_space(self.task_spec)
        self.action_space = spaces.action_space(self.task_spec)
        self._default_options = dict(reset_options or {})
        self._renderer: Any = None
        self._done = True
        #: Why the env needs a reset before the next step, when its last reset was refused.
        self._refused: str | None = None
        self._reset_info: dict[str, Any] = {}
        self._agent = np.zeros(1, dtype=np.uint8)  # step mode of the agent's own actions
        self._step1 = self._session.step1  # the hot path's one native call, bound once

    @property
    def spec_table(self) -> list[dict[str, Any]]:
        """The served observation entries: name, unit, low, high, description."""
        return list(self.task_spec["observation"])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Starts an episode; the server seed is drawn from ``self.np_random``."""
        super().reset(seed=seed)
        merged = {**self._default_options, **(options or {})}
        server_seed = int(self.np_random.integers(0, _core.SEED_BOUND))
        # a refused reset ends the old episode too: the next step must follow a good reset
        self._done = True
        try:
            obs, infos = self._session.reset(
                np.zeros(1, dtype=np.uint32),
                np.array([server_seed], dtype=np.uint64),
                [merged or None],
            )
        except RequestError as e:
            self._refused = str(e)
            raise
        self._refused = None
        self._done = False
        self._reset_info = infos[0]
        if self.render_mode is not None:
            # the path is recorded from the reset on, whenever render() is first called
            self._renderer_now().reset(self._reset_info, self._session.state()[0])
        if self.render_mode == "human":
            self.render()
        return obs[0], dict(infos[0])

    def step(
        self, action: Any
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        """Applies `action` (or the baseline it stands for) over one control period."""
        if self._done:
            if self._refused is not None:
                raise RequestError(
                    f"step after a refused reset ({self._refused}): call reset() with valid options"
                )
            raise RequestError("step after the episode ended (or before reset): call reset()")
        if type(action) is np.ndarray and action.dtype is _F32 and action.shape == (2,):
            # the common case, kept lean: one native call returning what step returns;
            # finiteness is checked there (naming the problem)
            obs, reward, terminated, truncated, applied, success, metrics = self._step1(action)
        else:
            obs, reward, terminated, truncated, applied, success, metrics = self._step_other(action)
        info: dict[str, Any] = {"applied_action": applied, "is_success": success}
        if metrics is not None:
            self._done = True
            info["metrics"] = _metrics.as_dict(metrics)
        if self.render_mode is not None:  # one check on the hot path for both
            self._renderer_now().add(self._session.state()[0])
            if self.render_mode == "human":
                self.render()
        return obs, reward, terminated, truncated, info

    def _step_other(self, action: Any) -> tuple[Any, ...]:
        """Every action but a float32 (2,) ndarray: a baseline, another dtype (converted or
        refused by name by the session), another shape (refused); the one-env step of the
        common case after that."""
        if isinstance(action, modes.BaselineAction):
            return self._step1(_ZERO_ACTION, int(action.mode))
        a = np.asarray(action)
        if a.shape != (2,):
            raise RequestError(f"action shape must be (2,), got {a.shape}")
        return self._step1(np.ascontiguousarray(check_actions(a.reshape(1, 2), 1)[0]))

    def state(self) -> dict[str, float]:
        """True state in float64 (``t``, ``x``, ``y``, ``theta``, virtual point ``z_*`` and
        reference ``zd_*``, world frame), for checks and plots; one extra round trip."""
        row = self._session.state()[0]
        return {c: float(v) for c, v in zip(_core.STATE_COLUMNS, row)}

    def render(self) -> NDArray[np.uint8] | None:
        """``rgb_array``: an image of the robot, its path, the reference and the goal;
        ``human``: the same in a window. Without a render mode: None with a warning."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        return self._renderer_now().draw()

    def _renderer_now(self) -> Any:
        """The renderer, made on first use (matplotlib is imported only with a render mode)."""
        if self._renderer is None:
            from .render import Renderer

            self._renderer = Renderer(self.render_mode or "rgb_array", self.metadata["render_fps"])
        return self._renderer

    def close(self) -> None:
        """Closes the session; idempotent. A server the env started exits by itself after its
        idle grace period once no client is left."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._session.close()
        super().close()
