#!/usr/bin/env bash
# Creates (or reuses) .venv at the repo root with everything the Python client and its tests
# need, and builds + installs the client package (wmr_gym, with its native module) into it.
# Idempotent: a second run only rebuilds the package when its sources changed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
py="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
# uv installs from a cache in the repo (on the venvs' filesystem), by hard links: torch and its
# CUDA wheels (~5 GB) are stored once for .venv and .venv-rllib, and a reinstall takes seconds.
if [ ! -x "$venv/bin/uv" ]; then
  "$venv/bin/python" -m pip --disable-pip-version-check -q install "uv>=0.9"
fi
export UV_CACHE_DIR="$root/.uv-cache"
pip=("$venv/bin/uv" pip --quiet)

deps=(numpy "gymnasium>=1.1" "stable-baselines3>=2.4" pyyaml tensorboard "optuna>=4" "sbx-rl>=0.27" matplotlib pytest
  "maturin>=1.9.4,<2" "rl_zoo3>=2.9.2" tyro)
stamp="$venv/.wmr-deps"
want="$(printf '%s\n' "${deps[@]}")"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  "${pip[@]}" install --python "$venv/bin/python" "${deps[@]}"
  printf '%s' "$want" > "$stamp"
fi

# Rebuild the package only when a source file is newer than the last install.
built="$venv/.wmr-built"
srcs=("$root/client-py" "$root/server" "$root/envs" "$root/Cargo.toml" "$root/Cargo.lock")
if [ ! -f "$built" ] || [ -n "$(find "${srcs[@]}" -newer "$built" -type f \
      -not -path '*/__pycache__/*' -not -name '*.so' -print -quit)" ]; then
  (cd "$root/client-py" && VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" \
    "$venv/bin/maturin" develop --release --quiet)
  touch "$built"
fi
"$venv/bin/python" -c "import wmr_gym; print('wmr_gym', wmr_gym.__version__, 'protocol', wmr_gym.PROTOCOL_VERSION, 'in', '$venv')"
