"""The policies a benchmark can run, behind one small interface, resolved from ``--policy``.

``pi`` and ``stc`` are the paper's controllers, run server-side (:mod:`wmr_gym.baselines`),
on the measured pose; ``pi+ekf`` and ``stc+ekf`` run them on the pose of the server's
extended Kalman filter (task config ``estimator="ekf"``), and ``pi+ekf+ff``, ``stc+ekf+ff``
also cancel its estimated disturbance (``feedforward=True``);
``random`` draws uniform actions from a generator seeded per episode (so an episode's actions
do not depend on the batch it runs in); ``zero`` commands nothing (the disturbance alone moves
the robot); ``pretrained:NAME`` is a model shipped in :mod:`wmr_gym.pretrained`;
``rllib:DIR`` an RLlib policy saved by :func:`wmr_gym.rllib.save_policy` (needs the ``rllib``
extra); anything else is a saved Stable-Baselines3 model: ``ALGO:PATH`` or a bare ``PATH``,
whose algorithm is read from the zip (see :func:`wmr_gym.models.detect_algorithm`), or an RL Zoo run folder
(``logs/sac/ENV_1``, or a model zip in one; see :mod:`.zoo`).

Fairness to learned models: a model runs in the session config it was trained in (its record
``NAME.json`` beside the zip: reward, observation entries, residual mode ...) and at the control
period it was trained at; the suite fixes only the episodes (starts, goals, disturbances, noise,
tau). A model without a record needs the period given (``--control-period``), see
:func:`assign_control_periods`. A model trained behind VecNormalize acts on observations
normalised with its saved statistics (:mod:`.normalization`); one that needs them and has none
is refused. And fairness between policies: by default the baselines run at the learned models'
control period, so every row of a table is at one period (or each period gets its own rows).
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..baselines import PI, STC, ServerBaseline
from ..models import ALGORITHMS, detect_algorithm, load_model, meta_path
from . import normalization, zoo
from .observations import Adapter, adapter
from .suites import Episode

BUILTIN = ("pi", "stc", "random", "zero")
#: Estimators a baseline can run on, as a name's ``+`` modifier (``stc+ekf``, ``stc+ekf+ff``).
ESTIMATORS = ("ekf",)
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
    #: Task-config entries a baseline runs with beside the suite's (its estimator).
    config: dict[str, Any] = field(default_factory=dict)
    #: The frozen VecNormalize whose statistics normalise what a learned model observes.
    normalizer: Any = None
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
        """The session config this policy runs a suite in: the suite's for the baselines (at
        this policy's control period when it has one); for a model its training config, at its
        control period, with the suite's tau."""
        if not self.learned:
            cfg = {**suite_config, **self.config}
            if self.control_period is not None:
                cfg["control_period"] = self.control_period
            return cfg
        if self.control_period is None:
            raise ValueError(
                f"policy {self.name}: no control period for this model (it has no training record "
                f"to take it from); pass --control-period SECONDS, the period it was trained at"
            )
        cfg = {**suite_config, **self.trained_config}
        cfg.update(tau=suite_config["tau"], control_period=self.control_period)
        return cfg

    def options(self) -> dict[str, Any]:
        """Reset options this policy changes in every episode: its control period (when it
        has its own) and the reference a model observed in training."""
        out: dict[str, Any] = {}
        if self.control_period is not None:
            out["control_period"] = self.control_period
            if self.learned and "reference" in self.trained_config:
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
        seen = self._adapt(obs) if self._adapt else obs
        if self.normalizer is not None:
            seen = self.normalizer.normalize_obs(seen)
        action, _ = self.predictor.predict(seen, deterministic=True)
        if isinstance(self.predictor, ServerBaseline):
            return action
        return np.asarray(action, dtype=np.float32)


def _model_path(text: str) -> Path:
    p = Path(text)
    if not p.exists() and p.with_suffix(".zip").exists():
        p = p.with_suffix(".zip")
    if not p.exists():
        raise ValueError(f"no policy named {text!r} (built-in: {', '.join(BUILTIN)}) and no model file there")
    return p


def resolve(spec: str, *, seed: int = 0) -> Policy:
    """The policy `spec` names: a built-in, ``pretrained:NAME``, ``ALGO:PATH`` or a model ``PATH``."""
    low = spec.lower()
    if low.split("+")[0] in ("pi", "stc"):
        return _baseline(low)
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
        algo = ""
    run = zoo.find(path)
    if run is not None:
        return _zoo_policy(run, algo or detect_algorithm(run.model), seed)
    if path.is_dir():
        raise ValueError(f"{path}: a folder, but not an RL Zoo run (no ENV/ sub-folder with args.yml and config.yml)")
    return _model_policy(path.stem, algo or detect_algorithm(path), path, seed)


def _baseline(name: str) -> Policy:
    """``pi`` or ``stc``, with the modifiers ``+ESTIMATOR`` then ``+ff`` (see the module doc)."""
    base, *mods = name.split("+")
    config: dict[str, Any] = {}
    for m in mods:
        if m in ESTIMATORS and not config:
            config["estimator"] = m
        elif m == "ff" and "estimator" in config and "feedforward" not in config:
            config["feedforward"] = True
        else:
            raise ValueError(
                f"policy {name!r}: unknown or misplaced modifier {m!r} (a baseline takes an estimator, "
                f"then ff: {base}+ekf, {base}+ekf+ff)"
            )
    source = "server-side PI (6)" if base == "pi" else "server-side STC (13)"
    if config:
        source += f" on the {config['estimator'].upper()} estimate"
        source += ", estimated d fed forward" if config.get("feedforward") else ""
    return Policy(name, "baseline", PI() if base == "pi" else STC(), source=source, config=config)


def with_estimator(specs: list[str], estimator: str) -> list[str]:
    """`specs` with each plain baseline (``pi``, ``stc``) followed by its twins on `estimator`,
    without and with feed-forward (``--estimator``): side by side on the same episodes."""
    if estimator not in ESTIMATORS:
        raise ValueError(f"unknown estimator {estimator!r} (known: {', '.join(ESTIMATORS)})")
    out: list[str] = []
    for s in specs:
        out.append(s)
        if s.lower() in ("pi", "stc"):
            out.extend(f"{s}+{estimator}{ff}" for ff in ("", "+ff") if f"{s}+{estimator}{ff}" not in specs)
    return out


def _model_policy(name: str, algo: str, path: Path, seed: int) -> Policy:
    meta: dict[str, Any] = {}
    if meta_path(path).exists():
        meta = json.loads(meta_path(path).read_text())
    model = load_model(algo, path)
    stats = normalization.for_model(
        name, normalization.stats_path(path), meta.get("normalize"), f"its record {meta_path(path)}",
        getattr(model, "observation_space", None),
    )
    period = (meta.get("config") or {}).get("control_period")
    return Policy(
        name, algo, model, seed=seed, source=f"{algo.upper()} model {path}", meta=meta,
        control_period=None if period is None else float(period), path=path, normalizer=stats,
    )


def _zoo_policy(run: zoo.ZooRun, algo: str, seed: int) -> Policy:
    """A model of an RL Zoo run, with the run's statistics and task config."""
    number = run.folder.name.rpartition("_")[2]
    name = f"zoo-{algo}-{number}" + {run.params.name: "", "best_model": "-best"}.get(run.model.stem, f"-{run.model.stem}")
    model = load_model(algo, run.model)
    meta = run.record()
    stats = normalization.for_model(
        name, run.stats, meta["normalize"], f"its config {run.params / 'config.yml'}", getattr(model, "observation_space", None)
    )
    return Policy(
        name, algo, model, seed=seed, source=f"{algo.upper()} model {run.model} (RL Zoo run, env {run.env_id})",
        meta=meta, control_period=float(meta["config"]["control_period"]), path=run.model, normalizer=stats,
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


def assign_control_periods(policies: list[Policy], flag: float | None, extra: tuple[float, ...] = ()) -> list[Policy]:
    """Sets the control period of every policy and returns the policies to run.

    With `flag` (``--control-period``) every policy runs at it; a model whose record says
    otherwise warns (:class:`ControlPeriodWarning`). Without it each learned model runs at the
    period of its record (``ValueError`` naming the flag for a model without one), and the
    baselines, random and zero at the models' period, so a row of the table compares with every
    other. `extra` (``--baseline-period``) adds periods for those policies. When they have more
    than one period, each of them runs once per period, named ``pi@50ms`` and so on. With no
    model, no flag and no extra, all run at the suite's period.
    """
    for p in policies:
        if not p.learned:
            p.control_period = None if flag is None else float(flag)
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
    base = {float(flag)} if flag is not None else {p.control_period for p in policies if p.learned and p.control_period is not None}
    periods = sorted(base | {float(e) for e in extra})
    if len(periods) <= 1:
        for p in policies:
            if not p.learned and periods:
                p.control_period = periods[0]
        return policies
    out: list[Policy] = []
    for p in policies:
        if p.learned:
            out.append(p)
            continue
        out.extend(replace(p, name=f"{p.name}@{1e3 * cp:g}ms", control_period=cp) for cp in periods)
    return out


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
