"""The floors: ``wmr-server bench``'s bare iceoryx2 request/response round trip and in-process
step, read from the binary's output.

Why: they bound what any client can reach (the target: raw one-env step p50 <= 1.5x the
round trip). The binary is looked for at ``$WMR_SERVER_BIN``, ``<repo>/target/release/wmr-server``
and on PATH. Its output is parsed line by line, so a change of wording degrades to "not parsed"
(the raw text is kept in the JSON): a line naming a round trip or an in-process step gives a
latency (the number after "p50" if there is one, else the first number with a time unit) and, if
present, a steps/s figure.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_UNIT = {"ns": 1e-3, "us": 1.0, "µs": 1.0, "μs": 1.0, "ms": 1e3, "s": 1e6}
_TIME = r"([0-9]+(?:\.[0-9]+)?(?:e[-+]?[0-9]+)?)\s*(ns|us|µs|μs|ms|s)\b"
_RATE = re.compile(r"([0-9]+(?:\.[0-9]+)?(?:e[-+]?[0-9]+)?)\s*(?:env[- ]?)?steps/s", re.I)
KINDS = {
    "round_trip": ("round trip", "round-trip", "roundtrip", "rtt", "bare iceoryx2 echo"),
    "in_process": ("in-process", "in process", "inprocess"),
    # the same echo on 4 client slots instead of the server's (for comparison, not a floor of
    # the server's transport: iceoryx2 scans every slot on each poll, loan and send)
    "round_trip_4_slots": ("echo with 4 client slots",),
}


def find_binary() -> str | None:
    """Path of the wmr-server binary, or None."""
    for cand in (os.environ.get("WMR_SERVER_BIN"), str(REPO / "target" / "release" / "wmr-server")):
        if cand and os.access(cand, os.X_OK):
            return cand
    return shutil.which("wmr-server")


def parse(text: str) -> dict[str, dict]:
    """Floors found in `text`: kind -> {"p50_us", "steps_per_s", "line"}."""
    found: dict[str, dict] = {}
    for line in text.splitlines():
        low = line.lower()
        for kind, words in KINDS.items():
            if kind in found or not any(w in low for w in words):
                continue
            m = re.search(r"p50\D{0,12}" + _TIME, low) or re.search(_TIME, low)
            r = _RATE.search(low)
            if m:
                p50 = float(m.group(1)) * _UNIT[m.group(2)]
                rate = float(r.group(1)) if r else (1e6 / p50 if p50 > 0 else None)
            elif r and float(r.group(1)) > 0:
                rate = float(r.group(1))  # a batch rate only: the time per env-step is its inverse
                p50 = 1e6 / rate
            else:
                continue
            found[kind] = {"p50_us": p50, "steps_per_s": rate, "line": line.strip()}
    return found


def run(timeout_s: float = 240.0, quick: bool = False, echo_only: bool = False) -> dict:
    """Runs ``wmr-server bench`` (with ``echo_only``, its 1-env echo floors alone, ~0.4 s) and
    returns {"available", "binary", "floors", "output"|"reason"}."""
    binary = find_binary()
    if binary is None:
        return {"available": False, "reason": "wmr-server binary not found (build: cargo build --release)"}
    which = ["--echo-only"] if echo_only else []
    cmd = [binary, "bench"] + (["--quick"] if quick else []) + which
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        if proc.returncode != 0 and quick:  # the binary may not know --quick
            cmd = [binary, "bench"] + which
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except (OSError, subprocess.TimeoutExpired) as e:
        return {"available": False, "binary": binary, "reason": f"{type(e).__name__}: {e}"}
    out = proc.stdout + proc.stderr
    if proc.returncode != 0:
        return {"available": False, "binary": binary, "reason": f"exit {proc.returncode}: {out.strip()[-300:]}"}
    floors = parse(out)
    return {"available": bool(floors), "binary": binary, "command": cmd, "floors": floors, "output": out,
            **({} if floors else {"reason": "output not parsed"})}


def bracket(*runs: dict) -> dict:
    """The floors of ``run`` results taken around a measurement (before it, between its slices,
    after it), as one ``run``-like result: per kind, the mean of the runs' p50s (over the runs
    that have that kind). Why: these machines move between speeds from one second to the next,
    and a floor measured on every side of the row it bounds is the fairest reference for it."""
    found = [r.get("floors") or {} for r in runs]
    floors: dict[str, dict] = {}
    for kind in dict.fromkeys(k for f in found for k in f):
        got = [f[kind] for f in found if f.get(kind) and f[kind].get("p50_us")]
        if not got:
            continue
        p50 = sum(f["p50_us"] for f in got) / len(got)
        floors[kind] = {"p50_us": p50, "steps_per_s": 1e6 / p50, "line": " | ".join(f["line"] for f in got),
                        "p50s_us": [f["p50_us"] for f in got]}
    out = {"available": bool(floors), "floors": floors, "runs": list(runs)}
    if not floors:
        out["reason"] = next((r["reason"] for r in runs if r.get("reason")), "output not parsed")
    return out
