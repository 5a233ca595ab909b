"""The paper suite through the benchmark: same numbers as ``wmr-server baseline``, the figures
of all eight cases, and CSV rows equal to the JSON's."""

from __future__ import annotations

import contextlib
import io
import json
import os
import struct
from pathlib import Path
from typing import Callable

import pytest

import wmr_gym
from wmr_gym.benchmark import cli
from wmr_gym.benchmark.records import COLUMNS, read_csv
from wmr_gym.registration import PAPER_CASES

#: The metrics both tools report, compared exactly: the env and the offline runner share the
#: same Rust episode code, so the same run definition gives bit-identical floats.
COMPARED = wmr_gym.METRIC_NAMES


#: The backend of the env tests (see conftest.py); read here because module-scoped fixtures
#: cannot use the function-scoped ``backend`` fixture.
BACKEND = os.environ["WMR_TEST_BACKEND"]


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """``wmr-benchmark --suite paper --policy pi --policy stc`` once: its output dir and stdout."""
    out = tmp_path_factory.mktemp("paper")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = cli.main(
            ["--suite", "paper", "--policy", "pi", "--policy", "stc", "--out", str(out), "--backend", BACKEND, "--no-progress"]
        )
    assert code == 0
    return out, printed.getvalue()


@pytest.fixture(scope="module")
def offline(offline_baseline: Callable[..., list[dict]]) -> list[dict]:
    """``wmr-server baseline --suite paper --controller both --reference paper --json``."""
    runs = offline_baseline("--reference", "paper")
    assert len(runs) == 16
    return runs


def test_paper_numbers_equal_the_offline_baseline(paper_run: tuple[Path, str], offline: list[dict]) -> None:
    out, _ = paper_run
    episodes = json.loads((out / "episodes.json").read_text())["episodes"]
    assert len(episodes) == 16
    by_key = {(e["name"], e["policy"]): e for e in episodes}
    for b in offline:
        e = by_key[(b["scenario"], b["controller"])]
        assert (e["reference"], e["direction"], e["trajectory"]) == (b["reference"], b["direction"], b["trajectory"])
        for k in COMPARED:
            assert e[k] == b[k], (b["scenario"], b["controller"], k, e[k], b[k])


def test_printed_table_shows_the_offline_numbers(paper_run: tuple[Path, str], offline: list[dict]) -> None:
    """The per-episode rows printed (and saved in table.txt) carry the offline numbers."""
    out, printed = paper_run
    table = (out / "table.txt").read_text()
    assert table.strip() in printed
    by_key = {(b["scenario"], b["controller"]): b for b in offline}
    rows = [line.split() for line in table.splitlines() if line.split()[:1] and line.split()[0] in PAPER_CASES]
    assert len(rows) == 16
    for r in rows:
        b = by_key[(r[0], r[1])]
        assert r[5] == f"{b['final_point_error_m'] * 100:.3f}"
        assert r[6] == f"{b['final_centre_error_m'] * 100:.3f}"
        assert r[7] == f"{b['final_orientation_error_deg']:.3f}"
        assert r[8] == f"{b['tracking_mse_m2'] * 1e4:.3f}"
        assert r[9] == f"{b['peak_v']:.3f}" and r[10] == f"{b['peak_w']:.3f}"


def _png_size(path: Path) -> tuple[int, int]:
    """Width and height from a PNG's IHDR chunk; fails on anything that is not a PNG."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.mark.parametrize("policy", ["pi", "stc"])
def test_pngs_of_the_eight_cases(paper_run: tuple[Path, str], policy: str) -> None:
    plots = paper_run[0] / "plots"
    expected = [plots / f"case-{c}-{policy}.png" for c in PAPER_CASES]
    expected += [plots / f"paper-fig4-{policy}.png", plots / f"paper-fig7-{policy}.png", plots / "summary-paper.png"]
    for p in expected:
        w, h = _png_size(p)
        assert w >= 400 and h >= 300, (p.name, w, h)
        assert p.stat().st_size > 20_000, p.name  # a drawn figure, not an empty canvas


def test_csv_rows_match_the_json(paper_run: tuple[Path, str]) -> None:
    out, _ = paper_run
    doc = json.loads((out / "episodes.json").read_text())
    rows = read_csv(out / "episodes.csv")
    assert rows == doc["episodes"]
    assert list(rows[0]) == list(COLUMNS)
    assert {(r["name"], r["policy"]) for r in rows} == {(c, p) for c in PAPER_CASES for p in ("pi", "stc")}
