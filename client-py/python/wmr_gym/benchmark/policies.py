"""The policies a benchmark can run, behind one small interface, resolved from ``--policy``.

``pi`` and ``stc`` are the paper's controllers, run server-side (:mod:`wmr_gym.baselines`);
``random`` draws uniform actions from a generator seeded per episode (so an episode's actions
do not depend on the batch it runs in); ``zero`` commands nothing (the disturbance alone moves
the robot); ``pretrained:NAME`` is a model shipped in :mod:`wmr_gym.pretrained`;
``rllib:DIR`` an RLlib policy saved by :func:`wmr_gym.rllib.save_policy` (needs the ``rllib``
extra); anything else is a saved Stable-Baselines3 model: ``ALGO:PATH`` or a bare ``PATH``,
whose algorithm is read from the zip (see :func:`detect_algorithm`).

Fairness to learned models: a model runs in the session config it was trained in (its record
``NAME.json`` beside the zip: reward, observation entries, residual mode ...) and at the control
period it was trained at; the suite fixes only the episodes (starts, goals, disturbances, noise,
tau). A model without a record needs the period given (``--control-period``), see
:func:`assign_control_periods`.
"""

from __future__ import annotations

import io
import json
import math
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..baselines import PI, STC, ServerBaseline
from .observations import Adapter, adapter
from .suites import Episode

#: Algorithms a model file may be loaded with, by the name used in ``ALGO:PATH``.
#: The ``sbx-`` ones are SBX's JAX versions (the ``sbx`` extra), saved in SB3's zip format.
ALGORITHMS = ("sac", "td3", "ddpg", "ppo", "a2c", "sbx-sac", "sbx-tqc", "sbx-crossq")
BUILTIN = ("pi", "stc", "random", "zero")
#: Prefix of the models shipped in the package (``pretrained:sac``).
PRETRAINED = "pretrained:"
#: Prefix of RLlib policies saved by :func:`wmr_gym.rllib.save_policy` (``rllib:DIR``).
RLLIB = "rllib:"


class ControlPeriodWarning(UserWarning):
    """A model runs at another control period than its record says it was trained at."""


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
    #: The control period a learned model runs at (see :func:`assign_control_periods`); None
    #: for the others, which run at the suite's.
    control_period: float | None = None
    #: The model file, for learned models.
    path: Path | None = None
    _rngs: list[np.random.Generator] = field(default_factory=list, repr=False)
    _adapt: Adapter | None = field(default=None, repr=False)

    @property
    def learned(self) -> bool:
        """Whether this is a learned model (not a baseline, random or zero)."""
        return self.predictor is not None and not isinstance(self.predictor, ServerBaseline)

    @property
    def trained_config(self) -> dict[str, Any]:
        """The task config of the model's training env, from its record ({} without one)."""
        return dict(self.meta.get("config") or {})

    def session_config(self, suite_config: dict[str, Any]) -> dict[str, Any]:
        """The session config this policy runs a suite in: the suite's for the baselines; for a
        model its training config, at its control period, with the suite's tau."""
        if not self.learned:
            return dict(suite_config)
        if self.control_period is None:
            raise ValueError(
                f"policy {self.name}: no control period for this model (it has no training record "
                f"to take it from); pass --control-period SECONDS, the period it was trained at"
            )
        cfg = {**suite_config, **self.trained_config}
        cfg.update(tau=suite_config["tau"], control_period=self.control_period)
        return cfg

    def options(self) -> dict[str, Any]:
        """Reset options this policy changes in every episode: a model's control period and
        the reference it observed in training."""
        out: dict[str, Any] = {}
        if self.learned and self.control_period is not None:
            out["control_period"] = self.control_period
            if "reference" in self.trained_config:
                out["reference"] = self.trained_config["reference"]
        return out

    def begin(self, episodes: list[Episode]) -> None:
        """Called when a batch starts: per-episode generators for ``random``."""
        if self.kind == "random":
            self._rngs = [np.random.default_rng([self.seed, e.seed]) for e in episodes]

    def bind(self, spec: dict[str, Any]) -> None:
        """Prepares a learned model for the env whose served `spec` is given (Dict observations
        for a goal-env model); ``ValueError`` naming both shapes when it does not fit."""
        space = getattr(self.predictor, "observation_space", None)
        self._adapt = adapter(self.name, space, spec) if self.learned and space is not None else None

    def act(self, obs: NDArray[np.float32]) -> Any:
        """The batch of actions for `obs` (deterministic for learned models)."""
        k = obs.shape[0]
        if self.kind == "zero":
            return np.zeros((k, 2), dtype=np.float32)
        if self.kind == "random":
            return np.stack([r.uniform(-1.0, 1.0, 2) for r in self._rngs]).astype(np.float32)
        if self.predictor is None:
            raise ValueError(f"policy {self.name} ({self.kind}) has nothing to act with")
        action, _ = self.predictor.predict(self._adapt(obs) if self._adapt else obs, deterministic=True)
        if isinstance(self.predictor, ServerBaseline):
            return action
        return np.asarray(action, dtype=np.float32)


def detect_algorithm(path: Path) -> str:
    """The SB3 or SBX algorithm that saved the model zip at `path`, from its ``data`` entry.

    SBX's policies live in ``sbx.<algo>.policies`` (``sbx-sac``, ``sbx-tqc``, ``sbx-crossq``); SAC and TD3 have their own policy modules; DDPG is saved as a TD3 policy with
    ``policy_delay == 1`` and no target noise; PPO and A2C share ``ActorCriticPolicy`` and are
    told apart by PPO's ``clip_range``. Raises ``ValueError`` when the file is not such a model.
    """
    try:
        with zipfile.ZipFile(path) as z:
            data = json.load(io.TextIOWrapper(z.open("data"), encoding="utf-8"))
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a Stable-Baselines3 model zip ({e}); use ALGO:PATH") from e
    module = str(data.get("policy_class", {}).get("__module__", ""))
    if module.startswith("sbx."):
        algo = f"sbx-{module.split('.')[1]}"
        if algo not in ALGORITHMS:
            raise ValueError(f"{path}: an SBX model of {module!r}, which the benchmark does not run (it runs {', '.join(ALGORITHMS)})")
        return algo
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


#: What an off-policy model is loaded with to predict: no saved replay-buffer class (HER's
#: needs the training env, which a benchmark does not have) and a one-entry buffer.
_PREDICT_ONLY = {"replay_buffer_class": None, "replay_buffer_kwargs": {}, "buffer_size": 1}


def load_model(algo: str, path: Path) -> Any:
    """Loads a saved model with the SB3 (or SBX) class of `algo` on the CPU, to predict with."""
    if algo.startswith("sbx-"):
        from .._sbx import import_sbx

        sbx = import_sbx(f"{path}, an {algo} model,")
        sbx_cls = {"sbx-sac": sbx.SAC, "sbx-tqc": sbx.TQC, "sbx-crossq": sbx.CrossQ}[algo]
        return sbx_cls.load(str(path), device="cpu", custom_objects=dict(_PREDICT_ONLY))
    import stable_baselines3 as sb3

    cls = {"sac": sb3.SAC, "td3": sb3.TD3, "ddpg": sb3.DDPG, "ppo": sb3.PPO, "a2c": sb3.A2C}[algo]
    off_policy = algo in ("sac", "td3", "ddpg")
    return cls.load(str(path), device="cpu", custom_objects=dict(_PREDICT_ONLY) if off_policy else None)


def meta_path(model_path: Path) -> Path:
    """Where :mod:`wmr_gym.train` writes the training record of a model: ``NAME.json``."""
    return model_path.with_suffix(".json")


def resolve(spec: str, *, seed: int = 0) -> Policy:
    """The policy `spec` names: a built-in, ``pretrained:NAME``, ``ALGO:PATH`` or a model ``PATH``."""
    low = spec.lower()
    if low == "pi":
        return Policy("pi", "baseline", PI(), source="server-side PI (6)")
    if low == "stc":
        return Policy("stc", "baseline", STC(), source="server-side STC (13)")
    if low in ("random", "zero"):
        return Policy(low, low, seed=seed, source=f"{low} actions")
    if low.startswith(PRETRAINED):
        from .. import pretrained

        name = spec[len(PRETRAINED):]
        return _model_policy(f"pretrained-{name}", detect_algorithm(pretrained.path(name)), pretrained.path(name), seed)
    if low.startswith(RLLIB):
        return _rllib_policy(Path(spec[len(RLLIB):]), seed)
    algo, sep, rest = spec.partition(":")
    if sep and algo.lower() in ALGORITHMS:
        algo, path = algo.lower(), _model_path(rest)
    else:
        path = _model_path(spec)
        algo = detect_algorithm(path)
    return _model_policy(path.stem, algo, path, seed)


def _model_policy(name: str, algo: str, path: Path, seed: int) -> Policy:
    meta: dict[str, Any] = {}
    if meta_path(path).exists():
        meta = json.loads(meta_path(path).read_text())
    period = (meta.get("config") or {}).get("control_period")
    return Policy(
        name, algo, load_model(algo, path), seed=seed, source=f"{algo.upper()} model {path}", meta=meta,
        control_period=None if period is None else float(period), path=path,
    )


def _rllib_policy(path: Path, seed: int) -> Policy:
    from ..rllib import load_policy

    predictor, meta = load_policy(path)
    period = (meta.get("config") or {}).get("control_period")
    return Policy(
        f"rllib-{path.resolve().name}", "rllib", predictor, seed=seed,
        source=f"RLlib {meta.get('algorithm', '')} policy {path}", meta=meta,
        control_period=None if period is None else float(period),
    )


def assign_control_periods(policies: list[Policy], flag: float | None) -> None:
    """Sets the control period each learned model runs at: `flag` (``--control-period``) when
    given, else the period of its record. Warns (:class:`ControlPeriodWarning`) when the flag
    differs from a record; ``ValueError`` naming the flag for a model with neither."""
    for p in policies:
        if not p.learned:
            continue
        trained = p.trained_config.get("control_period")
        if flag is None:
            if trained is None:
                raise ValueError(
                    f"policy {p.name}: {p.source} has no training record"
                    f"{f' ({meta_path(p.path).name} beside it)' if p.path else ''} "
                    f"to take its control period from; pass --control-period SECONDS, the period it was trained at"
                )
            p.control_period = float(trained)
            continue
        if trained is not None and not math.isclose(float(trained), flag):
            warnings.warn(
                f"policy {p.name} was trained at control period {float(trained):g} s (its record); "
                f"running it at --control-period {flag:g} s",
                ControlPeriodWarning,
                stacklevel=2,
            )
        p.control_period = float(flag)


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
