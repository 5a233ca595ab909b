#!/usr/bin/env bash
# Produces the pretrained models shipped in client-py/python/wmr_gym/pretrained/ from their
# recipes: `bash scripts/pretrain.sh [RECIPE ...]` (default: sac sac-jax residual-stc residual-noise ppo sac-her, every shipped model).
# Each run is `wmr-train --recipe NAME --seed 0` (its time budget from the recipe); the model
# kept is the run's best on the evaluation suite (seed 1), with its training record (and its
# VecNormalize statistics, NAME.vecnormalize.pkl, for a recipe with normalize). The
# results in docs/results.md then come from `.venv/bin/python scripts/results.py` (seed 2026).
# On this 2-core machine each recipe trains for its time budget (about 20 minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/venv.sh >/dev/null
dest=client-py/python/wmr_gym/pretrained
recipes=("$@")
[ ${#recipes[@]} -gt 0 ] || recipes=(sac sac-jax residual-stc residual-noise ppo sac-her)
for r in "${recipes[@]}"; do
  out="out/pretrain/$r"
  rm -rf "$out"
  .venv/bin/wmr-train --recipe "$r" --seed 0 --out "$out" --no-benchmark --no-progress
  cp "$out/best_model.zip" "$dest/$r.zip"
  cp "$out/best_model.json" "$dest/$r.json"
  rm -f "$dest/$r.vecnormalize.pkl"
  if [ -f "$out/best_model.vecnormalize.pkl" ]; then
    cp "$out/best_model.vecnormalize.pkl" "$dest/$r.vecnormalize.pkl"
  fi
  cp "$out/evaluations.csv" "$dest/$r.evaluations.csv"  # the whole run's learning curve
  echo "pretrained:$r <- $out/best_model.zip"
done
