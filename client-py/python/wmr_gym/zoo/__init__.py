"""RL Baselines3 Zoo hyperparameter files for the wmr-gym ids, shipped in the package.

One file per algorithm (``sac.yml``, ``ppo.yml``, ``td3.yml``), in the zoo's own format: a
mapping from env id to the hyperparameters, with ``n_envs``, ``normalize`` (VecNormalize) and
``monitor_kwargs`` recording ``is_success``. Every training id has an entry: the task
(``WMR/PoseRegulation-v0``), each variant of :mod:`wmr_gym.variants`, and for SAC the goal env
with HER. Train and benchmark::

    python -m rl_zoo3.train --algo sac --env WMR/PoseRegulation-sinusoids-v0 \\
        --gym-packages wmr_gym --conf-file "$(python -c 'import wmr_gym.zoo as z; print(z.conf_file("sac"))')"
    wmr-benchmark --suite sinusoids --policy logs/sac/WMR-PoseRegulation-sinusoids-v0_1 --policy pi --policy stc

The benchmark reads the run's ``config.yml`` (``env_kwargs``, hence the task config and
control period) and applies its ``vecnormalize.pkl`` (see :mod:`wmr_gym.benchmark.zoo`).
"""

from __future__ import annotations

from pathlib import Path

#: The directory the files are shipped in (package data).
DIRECTORY = Path(__file__).parent


def algorithms() -> list[str]:
    """The algorithms a file is shipped for, sorted."""
    return sorted(p.stem for p in DIRECTORY.glob("*.yml"))


def conf_file(algo: str) -> Path:
    """The hyperparameter file of `algo`, for ``rl_zoo3.train --conf-file``; ``ValueError``
    listing the shipped ones otherwise."""
    p = DIRECTORY / f"{algo}.yml"
    if not algo or "/" in algo or not p.is_file():
        raise ValueError(f"no RL Zoo hyperparameter file for {algo!r} (shipped: {', '.join(algorithms())})")
    return p
