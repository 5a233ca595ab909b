"""The task variants: one table that defines both the benchmark suites and their env ids.

Each row is a disturbance (and sensor-noise) model over random starts and goals. The
benchmark (:mod:`wmr_gym.benchmark.suites`) merges a row's ``options`` into the reset options
of every episode of the suite of that name; :mod:`wmr_gym.registration` registers the row as
``WMR/PoseRegulation-<name>-v0``, its options then part of the session config, at the learning
settings (:data:`LEARNING`). A row with ``suite=False`` is an id only (its extra ``config``
changes what the action means, which is a property of a policy, not of the episodes).

Every id's ``max_episode_steps`` is ``round(tau / control_period)`` of its config (the env also
terminates itself at t = tau; the limit is there for tools that read it). Passing another
``tau`` or ``control_period`` to ``gym.make`` needs ``max_episode_steps`` passed too.

``reward_threshold`` is None for every id: a return does not say whether the task is solved.
The shaping sums to 10 per metre of pose error removed, so a return scales with the start's
distance, and the success bonus is paid per step, so it scales with the control period; the
measure of solving is the success rate (``info["is_success"]`` on the last step, the
benchmark's ``ok centre``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

#: The paper's constant disturbance (Sec. V), (d1 on v in m/s, d2 on w in rad/s).
PAPER_DISTURBANCE = (0.1, -0.1)

#: Session config every variant id is registered with: the task's learning defaults (a 50 ms
#: period keeps an episode at 600 steps), random starts in [-5, 5]^2 m as the benchmark's.
LEARNING: dict[str, Any] = {"tau": 30.0, "control_period": 0.05, "reference": "centre", "start_half_width": 5.0}


@dataclass(frozen=True)
class Variant:
    """One row of :data:`VARIANTS`."""

    name: str
    description: str
    #: Disturbance and noise: reset options of each suite episode, session config of the id.
    options: dict[str, Any]
    #: Session config of the id on top of :data:`LEARNING` and `options`.
    config: dict[str, Any] = field(default_factory=dict)
    #: Whether the row is also a benchmark suite (``wmr-benchmark --suite NAME``).
    suite: bool = True

    @property
    def env_id(self) -> str:
        """The registered id, ``WMR/PoseRegulation-<name>-v0``."""
        return f"WMR/PoseRegulation-{self.name}-v0"

    @property
    def env_config(self) -> dict[str, Any]:
        """The session config the id makes its env with (a constant d as the model object the
        session config takes; reset options also take the bare pair)."""
        options = dict(self.options)
        options["disturbance"] = disturbance_model(options["disturbance"])
        return {**LEARNING, **options, **self.config}

    @property
    def max_episode_steps(self) -> int:
        """Control periods in an episode of the id: round(tau / control_period)."""
        cfg = self.env_config
        return max(1, round(cfg["tau"] / cfg["control_period"]))


def disturbance_model(d: Any) -> Any:
    """A disturbance as a model object: ``[d1, d2]`` -> ``{"kind": "constant", "d": [d1, d2]}``."""
    return {"kind": "constant", "d": list(d)} if isinstance(d, (list, tuple)) else d


_SINUSOIDS = {
    "kind": "sinusoids",
    "offset": list(PAPER_DISTURBANCE),
    "terms": [
        {"amplitude": [0.1, 0.1], "frequency_hz": 0.2, "phase": 0.0},
        {"amplitude": [0.05, -0.05], "frequency_hz": 1.0, "phase": 1.0},
    ],
}

#: Every variant, in the order ``wmr-benchmark --suite all`` runs the suites among them.
VARIANTS: tuple[Variant, ...] = (
    Variant("random", "the paper's d = (0.1, -0.1), constant", {"disturbance": list(PAPER_DISTURBANCE)}),
    Variant("constant", "d = (0.2, -0.2), twice the paper's", {"disturbance": [0.2, -0.2]}),
    Variant("sinusoids", "the paper's d plus two sinusoids (0.2 and 1 Hz)", {"disturbance": _SINUSOIDS}),
    Variant(
        "random-constant", "d uniform in [-0.2, 0.2]^2, drawn per episode",
        {"disturbance": {"kind": "random_constant", "low": [-0.2, -0.2], "high": [0.2, 0.2]}},
    ),
    Variant(
        "noise", "the paper's d, Gaussian pose noise of 1 cm and 1 deg",
        {"disturbance": list(PAPER_DISTURBANCE), "noise": {"position_std": 0.01, "heading_std": math.radians(1.0)}},
    ),
    # the config of the residual-stc recipe: a correction of up to 0.3 of the limits on top of
    # STC, random sinusoidal d, a charge on STC's tracking error and success at 1 cm / 1 deg
    Variant(
        "residual-stc", "the action corrects STC's command (residual), random sinusoidal d per episode",
        {
            "disturbance": {
                "kind": "random_sinusoids", "low": [-0.15, -0.15], "high": [0.15, 0.15], "terms": 2,
                "amplitude": [0.1, 0.1], "frequency_hz": [0.1, 1.0],
            }
        },
        config={
            "residual": "stc", "residual_scale": 0.3, "success": {"position_m": 0.01, "heading_deg": 1.0},
            "reward": {"shaping": 0.0, "tracking": 10.0, "correction": 0.02},
        },
        suite=False,
    ),
)

#: The rows by name.
BY_NAME: dict[str, Variant] = {v.name: v for v in VARIANTS}


def listing() -> str:
    """One line per variant id: id, steps and what it is (for docs and ``help(wmr_gym)``)."""
    return "\n".join(
        f"- ``{v.env_id}`` ({v.max_episode_steps} steps): {v.description}" for v in VARIANTS
    )
