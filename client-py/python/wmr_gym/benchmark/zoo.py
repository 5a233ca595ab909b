"""RL Baselines3 Zoo run folders as benchmark policies: ``--policy logs/sac/ENV_1``.

``python -m rl_zoo3.train --algo ALGO --env ID`` writes ``logs/ALGO/ENV_N/`` (``ENV`` the id
with ``/`` as ``-``): the final model ``ENV.zip``, with an evaluation ``best_model.zip``, and
``ENV/`` holding ``config.yml`` (the hyperparameters, ``env_kwargs`` and ``normalize``
included), ``args.yml`` (the command line: ``env``, ``algo`` ...) and, with ``normalize``,
``vecnormalize.pkl``. A run folder (or a model zip inside one) gives the model, its statistics
and the task config it trained in: the id's registered config with the run's ``env_kwargs``
over it (``config.yml``'s, then ``args.yml``'s from ``--env-kwargs``, as the zoo's ``enjoy``
reads them), so the benchmark runs it at its own control period, as a package model with its
record.

The zoo writes ``config.yml`` with Python tags (``collections.OrderedDict``); it is read here
with YAML's safe loader plus that one tag, so no code in the file runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The keys of a registered id's kwargs that are not session config.
_NOT_CONFIG = ("reset_options", "render_mode", "server_name", "spawn_server", "backend", "timeout_s", "request_timeout_s")


@dataclass
class ZooRun:
    """What an RL Zoo run folder holds."""

    folder: Path
    model: Path
    env_id: str
    #: ``config.yml`` as a dict (hyperparameters, ``env_kwargs``, ``normalize``).
    hyperparams: dict[str, Any]
    #: ``args.yml`` as a dict (the command line: ``env``, ``algo``, ``env_kwargs`` ...).
    args: dict[str, Any]
    #: ``ENV/``: config.yml, args.yml, vecnormalize.pkl.
    params: Path

    @property
    def stats(self) -> Path:
        """Where the run's VecNormalize statistics are (if it normalised)."""
        return self.params / "vecnormalize.pkl"

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The run's ``env_kwargs``: the hyperparameter file's, with the command line's
        (``--env-kwargs``, in ``args.yml``) over them, as the zoo's ``enjoy`` reads them."""
        return {**(self.hyperparams.get("env_kwargs") or {}), **(self.args.get("env_kwargs") or {})}

    def task_config(self) -> dict[str, Any]:
        """The session config the run trained in: the id's registered config, ``env_kwargs``
        over it, and the served default control period when neither sets one."""
        import gymnasium as gym

        from .. import _core

        try:
            kwargs = dict(gym.spec(self.env_id).kwargs)
        except gym.error.Error as e:
            raise ValueError(f"RL Zoo run {self.folder}: its env {self.env_id!r} is not registered ({e})") from e
        cfg = {k: v for k, v in {**kwargs, **self.env_kwargs}.items() if k not in _NOT_CONFIG}
        cfg.setdefault("control_period", float(_core.DEFAULT_SPEC["config"]["control_period"]))
        cfg.setdefault("tau", float(_core.DEFAULT_SPEC["config"]["tau"]))
        return cfg

    def record(self) -> dict[str, Any]:
        """The run as a training record of :mod:`wmr_gym.train` (what the benchmark reads)."""
        return {
            "source": "rl_zoo3",
            "env": self.env_id,
            "config": self.task_config(),
            "normalize": self.hyperparams.get("normalize", False),
            "hyper": {k: v for k, v in self.hyperparams.items() if k not in ("env_kwargs", "normalize")},
        }


def _loader() -> Any:
    import yaml

    class Loader(yaml.SafeLoader):
        """Safe YAML plus the ``OrderedDict`` tag RL Zoo writes its config with."""

    def ordered(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
        args = loader.construct_sequence(node, deep=True)  # type: ignore[arg-type]
        return dict(args[0]) if args else {}

    Loader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", ordered)
    return Loader


def _read_yaml(path: Path) -> Any:
    import yaml

    try:
        with path.open(encoding="utf-8") as f:
            return yaml.load(f, Loader=_loader())  # noqa: S506  (a safe loader with one tag)
    except OSError as e:
        raise ValueError(f"{path}: cannot read it ({e})") from e
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: not the YAML RL Zoo writes ({e})") from e


def _params_dir(folder: Path) -> Path | None:
    """The ``ENV/`` folder of a run: the one sub-folder with ``args.yml`` and ``config.yml``."""
    found = [d for d in sorted(folder.iterdir()) if d.is_dir() and (d / "args.yml").is_file() and (d / "config.yml").is_file()]
    return found[0] if len(found) == 1 else None


def find(path: Path) -> ZooRun | None:
    """The zoo run `path` is (a run folder) or is in (a model zip in one); None otherwise.

    A folder gives its final model ``ENV.zip``, else ``best_model.zip``. ``ValueError`` for a
    folder that is a run but has no model, or whose ``args.yml`` names no env.
    """
    folder = path if path.is_dir() else path.parent
    if not folder.is_dir():
        return None
    params = _params_dir(folder)
    if params is None:
        return None
    args = _read_yaml(params / "args.yml") or {}
    env_id = args.get("env") if isinstance(args, dict) else None
    if not isinstance(env_id, str):
        raise ValueError(f"RL Zoo run {folder}: {params / 'args.yml'} names no env")
    if path.is_dir():
        candidates = [folder / f"{params.name}.zip", folder / "best_model.zip"]
        model = next((c for c in candidates if c.is_file()), None)
        if model is None:
            raise ValueError(f"RL Zoo run {folder}: no model in it (looked for {', '.join(c.name for c in candidates)})")
    else:
        model = path
    hyper = _read_yaml(params / "config.yml") or {}
    if not isinstance(hyper, dict):
        raise ValueError(f"RL Zoo run {folder}: {params / 'config.yml'} is not a mapping")
    return ZooRun(folder, model, env_id.split(":", 1)[-1], hyper, args, params)
