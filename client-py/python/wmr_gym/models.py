"""Saved Stable-Baselines3 and SBX models: which algorithm saved a zip, loading it to predict,
and where its training record lives.

One place for the benchmark (:mod:`wmr_gym.benchmark.policies`), the trainer
(:mod:`wmr_gym.train`) and the shipped models (:mod:`wmr_gym.pretrained`), so none of them
imports another to read a model.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any

#: Algorithms a model file may be loaded with, by the name used in ``ALGO:PATH``.
#: The ``sbx-`` ones are SBX's JAX versions (the ``sbx`` extra), saved in SB3's zip format.
ALGORITHMS = ("sac", "td3", "ddpg", "ppo", "a2c", "sbx-sac", "sbx-tqc", "sbx-crossq")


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


#: What an off-policy model is loaded with to predict: no saved replay-buffer class (HER's
#: needs the training env, which a benchmark does not have) and a one-entry buffer.
_PREDICT_ONLY = {"replay_buffer_class": None, "replay_buffer_kwargs": {}, "buffer_size": 1}


def load_model(algo: str, path: Path) -> Any:
    """Loads a saved model with the SB3 (or SBX) class of `algo` on the CPU, to predict with."""
    if algo.startswith("sbx-"):
        from ._sbx import import_sbx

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
