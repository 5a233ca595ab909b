"""A whole benchmark: every policy on every suite, then the table, the files and the plots.

Each policy runs a suite in its own session config (:meth:`Policy.session_config`: the suite's
for the baselines, a model's training config at its control period), on the suite's episodes;
policies with the same config share one vector env. The report says each policy's control
period and marks which returns compare (:mod:`.table`).
"""

from __future__ import annotations

import contextlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__, _core
from . import records as rec
from .policies import Policy
from .records import EpisodeResult
from .runner import EpisodeVectorEnv, run_policy
from .suites import Suite
from .table import episode_table, legend, return_groups, suite_header, summary_table

#: Velocity limits of the benchmark sessions, read from the default task's spec (the baselines
#: stay far below them on the paper's cases, so those runs match the unsaturated offline
#: baseline).
LIMITS: dict[str, float] = {k: float(_core.DEFAULT_SPEC["config"][k]) for k in ("v_max", "w_max")}
#: Suites with at most this many episodes also get a per-episode table.
EPISODE_TABLE_MAX = 16


@dataclass
class Benchmark:
    """Results of :func:`run_benchmark`: records in (suite, policy, episode) order."""

    suites: list[Suite]
    policies: list[Policy]
    tolerance_cm: float
    tolerance_deg: float
    seed: int
    results: dict[tuple[str, str], list[EpisodeResult]] = field(default_factory=dict)
    records: list[dict[str, Any]] = field(default_factory=list)
    #: (suite, policy) -> the control period and the served reward and success config it ran
    #: in: returns compare only between equal keys.
    run_keys: dict[tuple[str, str], tuple[float, str]] = field(default_factory=dict)

    def records_of(self, suite: str, policy: str | None = None) -> list[dict[str, Any]]:
        """The records of one suite (and policy)."""
        return [r for r in self.records if r["suite"] == suite and (policy is None or r["policy"] == policy)]

    def summaries(self) -> list[dict[str, Any]]:
        """One :func:`records.summarise` entry per (suite, policy), with their names."""
        return [
            {"suite": s.name, "policy": p.name, **rec.summarise(self.records_of(s.name, p.name))}
            for s in self.suites
            for p in self.policies
        ]

    def meta(self) -> dict[str, Any]:
        """What defines the run (no timings, so the files are reproducible)."""
        return {
            "wmr_gym": __version__,
            "seed": self.seed,
            "tolerance_cm": self.tolerance_cm,
            "tolerance_deg": self.tolerance_deg,
            **LIMITS,
            "success": "final centre error < tolerance_cm and |final orientation error| < tolerance_deg, arena not left",
            "success_point": "the same with the final virtual point error instead of the centre error",
            "suites": [
                {
                    "name": s.name,
                    "description": s.description,
                    "episodes": len(s.episodes),
                    "reference": s.reference,
                    "control_period_s": s.control_period,
                    "tau_s": s.tau,
                }
                for s in self.suites
            ],
            "policies": [
                {"name": p.name, "kind": p.kind, "source": p.source, "control_period_s": p.control_period}
                for p in self.policies
            ],
            "returns_compare": "only between runs of one control period and reward config (the success bonus is paid per step)",
        }

    def report(self) -> str:
        """The terminal table: per suite a header, the summary and (small suites) every episode."""
        parts = []
        for s in self.suites:
            keys = {p.name: self.run_keys.get((s.name, p.name), (s.control_period, "")) for p in self.policies}
            periods = {name: k[0] for name, k in keys.items()}
            groups = return_groups(keys)
            parts.append(suite_header(s, self.tolerance_cm, self.tolerance_deg, periods))
            parts.append(
                summary_table(
                    [(p.name, rec.summarise(self.records_of(s.name, p.name))) for p in self.policies], periods, groups
                )
            )
            if len(s.episodes) <= EPISODE_TABLE_MAX:
                rows = [r for e in s.episodes for r in self.records_of(s.name) if r["episode"] == e.index]
                parts.append(episode_table(rows, groups))
            parts.append(legend(groups))
            parts.append("")
        return "\n".join(parts)


def run_benchmark(
    suites: list[Suite],
    policies: list[Policy],
    *,
    tolerance_cm: float = 5.0,
    tolerance_deg: float = 5.0,
    seed: int = 0,
    num_envs: int = 64,
    backend: str = "server",
    server_name: str | None = None,
    trace_episodes: int = 8,
    progress: bool = True,
) -> Benchmark:
    """Runs every policy on every suite; each suite uses one vector env of its own.

    The first `trace_episodes` episodes of each suite (all eight of ``paper``) are traced for
    the plots. A tqdm bar counts env steps when `progress` and the run takes over a second.
    """
    from tqdm import tqdm

    bench = Benchmark(suites, policies, tolerance_cm, tolerance_deg, seed)
    configs = {(s.name, p.name): p.session_config({**LIMITS, **s.config}) for s in suites for p in policies}
    total = sum(_steps(s, configs[(s.name, p.name)]) for s in suites for p in policies)
    bar = tqdm(total=total, unit="step", unit_scale=True, delay=1.0, disable=not progress, dynamic_ncols=True)
    # Every env stays open until the end, so a server started for the first keeps serving.
    with bar, contextlib.ExitStack() as envs:
        for s in suites:
            k = max(1, min(num_envs, len(s.episodes)))
            venvs: dict[str, EpisodeVectorEnv] = {}
            for p in policies:
                config = configs[(s.name, p.name)]
                key = json.dumps(config, sort_keys=True)
                if key not in venvs:
                    venvs[key] = EpisodeVectorEnv(k, backend=backend, server_name=server_name, **config)
                    envs.callback(venvs[key].close)
                bar.set_description(f"{s.name}/{p.name}")
                res = run_policy(
                    p, s, venvs[key], v_max=float(config["v_max"]), w_max=float(config["w_max"]),
                    trace_episodes=max(trace_episodes, len(s.episodes) if s.name == "paper" else 0),
                    on_steps=bar.update,
                )
                bench.results[(s.name, p.name)] = res
                served = venvs[key].task_spec["config"]
                reward = json.dumps({"reward": served.get("reward"), "success": served.get("success")}, sort_keys=True)
                bench.run_keys[(s.name, p.name)] = (float(config["control_period"]), reward)
                bench.records.extend(rec.make_record(s.name, p.name, r, tolerance_cm, tolerance_deg) for r in res)
    return bench


def _steps(suite: Suite, config: dict[str, Any]) -> int:
    """Env steps of `suite` at the control period of `config` (sizes the progress bar)."""
    return len(suite.episodes) * max(1, round(suite.tau / float(config["control_period"])))


def write_outputs(bench: Benchmark, out: Path, *, plots: bool = True) -> list[Path]:
    """Writes ``episodes.csv``, ``episodes.json``, ``table.txt`` and (with `plots`) the PNGs."""
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "episodes.csv", out / "episodes.json", out / "table.txt"]
    rec.write_csv(written[0], bench.records)
    rec.write_json(written[1], bench.meta(), bench.records, bench.summaries())
    written[2].write_text(bench.report() + "\n", encoding="utf-8")
    if plots:
        from .figures import write_figures

        written.extend(write_figures(bench, out / "plots"))
    return written


def load_json(path: Path) -> dict[str, Any]:
    """Reads an ``episodes.json`` written by :func:`write_outputs`."""
    return json.loads(path.read_text(encoding="utf-8"))
