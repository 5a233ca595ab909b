"""The policies a benchmark can run, behind one small interface, resolved from ``--policy``.

``pi`` and ``stc`` are the paper's controllers, run server-side (:mod:`wmr_gym.baselines`);
``random`` draws uniform actions from a generator seeded per episode (so an episode's actions
do not depend on the batch it runs in); ``zero`` commands nothing (the disturbance alone moves
the robot); anything else is a saved Stable-Baselines3 model: ``ALGO:PATH`` or a bare ``PATH``,
whose algorithm is read from the zip (see :func:`detect_algorithm`).
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..baselines import PI, STC, ServerBaseline
from .suites import Episode

#: Algorithms a model file may be loaded with, by the name used in ``ALGO:PATH``.
ALGORITHMS = ("sac", "td3", "ddpg", "ppo", "a2c")
BUILTIN = ("pi", "stc", "random", "zero")


class Predictor(Protocol):
    """Anything with SB3's ``predict`` (a model, or a baseline of :mod:`wmr_gym.baselines`)."""

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[Any, Any]: ...


@dataclass
class Policy:
    """A named policy; ``act(obs)`` maps a batch of observations (K, D) to a batch of actions."""

    name: str
    kind: str
    predictor: Predictor | None = None
    seed: int = 0
    source: str = ""
    #: The training record saved beside a model by :mod:`wmr_gym.train` (env config etc.), if any.
    meta: dict[str, Any] = field(default_factory=dict)
    _rngs: list[np.random.Generator] = field(default_factory=list, repr=False)

    def begin(self, episodes: list[Episode]) -> None:
        """Called when a batch starts: per-episode generators for ``random``."""
        if self.kind == "random":
            self._rngs = [np.random.default_rng([self.seed, e.seed]) for e in episodes]

    def check(self, observation_space: Any) -> None:
        """Raises ``ValueError`` when a learned model expects another observation shape than
        the env serves (e.g. trained with ``include_reference=False``)."""
        space = getattr(self.predictor, "observation_space", None)
        if space is not None and not isinstance(self.predictor, ServerBaseline):
            if tuple(space.shape) != tuple(observation_space.shape):
                raise ValueError(
                    f"policy {self.name}: the model takes observations of shape {tuple(space.shape)}, "
                    f"the benchmark env serves {tuple(observation_space.shape)} (its training config differs)"
                )

    def act(self, obs: NDArray[np.float32]) -> Any:
        """The batch of actions for `obs` (deterministic for learned models)."""
        k = obs.shape[0]
        if self.kind == "zero":
            return np.zeros((k, 2), dtype=np.float32)
        if self.kind == "random":
            return np.stack([r.uniform(-1.0, 1.0, 2) for r in self._rngs]).astype(np.float32)
        assert self.predictor is not None
        action, _ = self.predictor.predict(obs, deterministic=True)
        if isinstance(self.predictor, ServerBaseline):
            return action
        return np.asarray(action, dtype=np.float32)


def detect_algorithm(path: Path) -> str:
    """The SB3 algorithm that saved the model zip at `path`, from its ``data`` entry.

    SAC and TD3 have their own policy modules; DDPG is saved as a TD3 policy with
    ``policy_delay == 1`` and no target noise; PPO and A2C share ``ActorCriticPolicy`` and are
    told apart by PPO's ``clip_range``. Raises ``ValueError`` when the file is not such a model.
    """
    try:
        with zipfile.ZipFile(path) as z:
            data = json.load(io.TextIOWrapper(z.open("data"), encoding="utf-8"))
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a Stable-Baselines3 model zip ({e}); use ALGO:PATH") from e
    module = str(data.get("policy_class", {}).get("__module__", ""))
    if ".sac." in module:
        return "sac"
    if ".td3." in module:
        return "ddpg" if data.get("policy_delay") == 1 and data.get("target_policy_noise") == 0.1 and data.get("target_noise_clip") == 0.0 else "td3"
    if module.endswith("common.policies"):
        return "ppo" if "clip_range" in data else "a2c"
    raise ValueError(f"{path}: cannot tell the algorithm from policy module {module!r}; use ALGO:PATH")


def _model_path(text: str) -> Path:
    p = Path(text)
    if not p.exists() and p.with_suffix(".zip").exists():
        p = p.with_suffix(".zip")
    if not p.exists():
        raise ValueError(f"no policy named {text!r} (built-in: {', '.join(BUILTIN)}) and no model file there")
    return p


def load_model(algo: str, path: Path) -> Any:
    """Loads a saved model with the SB3 class of `algo` on the CPU."""
    import stable_baselines3 as sb3

    cls = {"sac": sb3.SAC, "td3": sb3.TD3, "ddpg": sb3.DDPG, "ppo": sb3.PPO, "a2c": sb3.A2C}[algo]
    return cls.load(str(path), device="cpu")


def meta_path(model_path: Path) -> Path:
    """Where :mod:`wmr_gym.train` writes the training record of a model: ``NAME.json``."""
    return model_path.with_suffix(".json")


def resolve(spec: str, *, seed: int = 0) -> Policy:
    """The policy `spec` names: a built-in, ``ALGO:PATH`` or a model ``PATH``."""
    low = spec.lower()
    if low == "pi":
        return Policy("pi", "baseline", PI(), source="server-side PI (6)")
    if low == "stc":
        return Policy("stc", "baseline", STC(), source="server-side STC (13)")
    if low in ("random", "zero"):
        return Policy(low, low, seed=seed, source=f"{low} actions")
    algo, sep, rest = spec.partition(":")
    if sep and algo.lower() in ALGORITHMS:
        algo, path = algo.lower(), _model_path(rest)
    else:
        path = _model_path(spec)
        algo = detect_algorithm(path)
    meta: dict[str, Any] = {}
    if meta_path(path).exists():
        meta = json.loads(meta_path(path).read_text())
    return Policy(path.stem, algo, load_model(algo, path), seed=seed, source=f"{algo.upper()} model {path}", meta=meta)


def resolve_all(specs: list[str], *, seed: int = 0) -> list[Policy]:
    """Resolves every spec; names are made unique (``name``, ``name-2`` ...) in order."""
    out: list[Policy] = []
    for s in specs:
        p = resolve(s, seed=seed)
        base, n = p.name, 2
        while any(q.name == p.name for q in out):
            p.name, n = f"{base}-{n}", n + 1
        out.append(p)
    return out
