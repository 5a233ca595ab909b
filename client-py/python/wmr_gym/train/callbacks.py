"""Training callbacks: a tqdm progress bar, a wall-time budget, periodic evaluation on a fixed
benchmark suite, and SB3's checkpoints with the training record beside each.

SB3's own ``progress_bar=True`` needs ``rich``; this bar needs only tqdm. The evaluation runs
the benchmark runner (the same code and metrics as ``wmr-benchmark``) on a fixed seeded suite,
so evaluations are comparable over the run and with the final table, and keeps the best model.
A model trained under ``VecNormalize`` is evaluated on observations normalised by the training
statistics, and every model saved here has its statistics saved beside it (:mod:`.normalize`).
"""

from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import Any, Callable

from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from ..benchmark.policies import Policy
from ..benchmark.records import make_record, summarise
from ..benchmark.runner import EpisodeVectorEnv, run_policy
from ..benchmark.suites import Suite
from . import normalize
from . import record as records


class ProgressBar(BaseCallback):
    """A tqdm bar over the training timesteps; shows the last evaluation as its postfix."""

    def __init__(self, total: int, enabled: bool = True) -> None:
        super().__init__()
        self.total, self.enabled = total, enabled
        self.bar: Any = None

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, unit="step", unit_scale=True, disable=not self.enabled, dynamic_ncols=True)

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True

    def set_postfix(self, text: str) -> None:
        """Shows `text` beside the bar."""
        if self.bar is not None:
            self.bar.set_postfix_str(text)

    def _on_training_end(self) -> None:
        self.bar.close()


class TimeBudget(BaseCallback):
    """Stops training once `seconds` of wall time have passed since training started."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds
        self._t0 = time.perf_counter()

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self._t0 < self.seconds


class SuiteEval(BaseCallback):
    """Every `every` timesteps, runs the model on `suite` and logs success and errors.

    Rows go to `log_path` (CSV: timesteps, wall time, success rate, mean return, centre and
    orientation error statistics); the model with the best (success rate, -median centre
    error) is saved to `best_path` (then `on_best(zip path)` is called, e.g. to write its
    record). `venv` must match the training env's config. A resumed run
    passes the steps and wall time before it (`wall_offset`), and appends to the CSV.
    """

    FIELDS = (
        "timesteps", "wall_s", "success_rate", "mean_return", "centre_cm_mean", "centre_cm_median",
        "orient_deg_median", "left_arena",
    )

    def __init__(
        self,
        suite: Suite,
        venv: EpisodeVectorEnv,
        *,
        every: int,
        v_max: float,
        w_max: float,
        tolerance_cm: float,
        tolerance_deg: float,
        log_path: Path,
        best_path: Path,
        progress: ProgressBar | None = None,
        wall_offset: float = 0.0,
        on_best: Callable[[Path], None] | None = None,
    ) -> None:
        super().__init__()
        self.suite, self.venv, self.every = suite, venv, every
        self.v_max, self.w_max = v_max, w_max
        self.tol = (tolerance_cm, tolerance_deg)
        self.log_path, self.best_path, self.progress = log_path, best_path, progress
        self.rows: list[dict[str, Any]] = []
        self.best: tuple[float, float] | None = None
        self._next = every
        self._t0 = time.perf_counter()
        self.wall_offset = wall_offset
        self.on_best = on_best

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()
        self._next = (self.num_timesteps // self.every + 1) * self.every
        if not self.log_path.exists() or self.num_timesteps == 0:
            with self.log_path.open("w", newline="") as f:
                csv.writer(f).writerow(self.FIELDS)

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.every
            self.evaluate()
        return True

    def evaluate(self) -> dict[str, Any]:
        """Runs the evaluation now; returns and logs its row."""
        policy = Policy("model", "sb3", normalize.predictor(self.model))
        res = run_policy(policy, self.suite, self.venv, v_max=self.v_max, w_max=self.w_max)
        s = summarise([make_record(self.suite.name, "model", r, *self.tol) for r in res])
        row = {
            "timesteps": self.num_timesteps,
            "wall_s": round(self.wall_offset + time.perf_counter() - self._t0, 1),
            "success_rate": s["success_rate"],
            "mean_return": s["return"]["mean"],
            "centre_cm_mean": s["centre_cm"]["mean"],
            "centre_cm_median": s["centre_cm"]["median"],
            "orient_deg_median": s["orient_deg"]["median"],
            "left_arena": s["left_arena"],
        }
        self.rows.append(row)
        with self.log_path.open("a", newline="") as f:
            csv.writer(f).writerow([row[k] for k in self.FIELDS])
        score = (row["success_rate"], -row["centre_cm_median"])
        if self.best is None or score > self.best:
            self.best = score
            self.model.save(str(self.best_path))
            normalize.save(self.model, self.best_path.with_suffix(".zip"))
            if self.on_best is not None:
                self.on_best(self.best_path.with_suffix(".zip"))
        if self.progress is not None:
            self.progress.set_postfix(
                f"eval ok {100 * row['success_rate']:.0f}% centre med {row['centre_cm_median']:.1f} cm"
            )
        return row


class RecordedCheckpoint(CheckpointCallback):
    """SB3's ``CheckpointCallback`` (replay buffer included when asked) that also writes the
    training record beside each checkpoint zip, so a checkpoint benchmarks and resumes like a
    final model, and the ``VecNormalize`` statistics when training has them. `save_freq` is in env steps (divided by the number of envs, as RL Zoo does)."""

    def __init__(self, save_freq: int, num_envs: int, save_path: Path, make_record: Callable[[], dict[str, Any]], *, save_replay_buffer: bool) -> None:
        super().__init__(max(save_freq // num_envs, 1), str(save_path), name_prefix="rl_model", save_replay_buffer=save_replay_buffer)
        self.make_record = make_record

    def _on_step(self) -> bool:
        super()._on_step()
        if self.n_calls % self.save_freq == 0:
            path = Path(self._checkpoint_path(extension="zip"))
            records.write(path, self.make_record())
            normalize.save(self.model, path)
            print(self.size_line(), flush=True)
        return True

    def size_line(self) -> str:
        """What the last checkpoint weighs: the model zip, and the replay buffer with how much
        of it is filled (SB3 saves the whole pre-allocated buffer, filled or not)."""
        zip_path = Path(self._checkpoint_path(extension="zip"))
        line = f"checkpoint {zip_path.name}: model {zip_path.stat().st_size / 1e6:.1f} MB"
        buffer = Path(self._checkpoint_path("replay_buffer_", extension="pkl"))
        rb = getattr(self.model, "replay_buffer", None)
        if self.save_replay_buffer and buffer.is_file() and rb is not None:
            line += (
                f", replay buffer {buffer.stat().st_size / 1e6:.1f} MB "
                f"({rb.size() * rb.n_envs} of {rb.buffer_size * rb.n_envs} transitions filled)"
            )
        return line
