#!/usr/bin/env bash
# Creates (or reuses) .venv-rllib at the repo root: the client's `rllib` and `test` extras
# (ray[rllib] 2.60, which pins gymnasium 1.2.2, torch, SB3, pytest...) from
# client-py/pyproject.toml, so the Ray tests run and the client's suite runs at the oldest
# gymnasium it supports. The client itself is the one scripts/venv.sh builds: its sources,
# native module included (maturin develop writes it beside them), are put on the path by a
# .pth file, so nothing is compiled twice. Run scripts/venv.sh first.
# Idempotent: uv runs again only when the extras' requirements change.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv-rllib"
py="${PYTHON:-python3}"

if ! ls "$root"/client-py/python/wmr_gym/_core*.so >/dev/null 2>&1 || [ ! -x "$root/.venv/bin/uv" ]; then
  echo "no native module in client-py/python/wmr_gym: run scripts/venv.sh first" >&2
  exit 1
fi
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi

# The requirements: the package's own, its rllib and test extras (one per line).
want="$("$venv/bin/python" - "$root/client-py/pyproject.toml" <<'EOF'
import sys, tomllib
with open(sys.argv[1], "rb") as f:
    project = tomllib.load(f)["project"]
extras = project["optional-dependencies"]
print("\n".join(project["dependencies"] + extras["rllib"] + extras["test"]))
EOF
)"
stamp="$venv/.wmr-deps"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  mapfile -t deps <<< "$want"
  # .venv's uv and cache (scripts/venv.sh): the packages both venvs share are hard links
  UV_CACHE_DIR="$root/.uv-cache" "$root/.venv/bin/uv" pip --quiet install \
    --python "$venv/bin/python" "${deps[@]}"
  printf '%s' "$want" > "$stamp"
fi

site="$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
rm -f "$site/wmr_gym.pth"  # a fresh file: never write through a hard link into another venv
printf "%s\n" "$root/client-py/python" > "$site/wmr_gym.pth"
"$venv/bin/python" -c "import gymnasium, ray, wmr_gym; print('wmr_gym', wmr_gym.__version__, 'gymnasium', gymnasium.__version__, 'ray', ray.__version__, 'in', '$venv')"
