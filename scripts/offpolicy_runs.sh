#!/usr/bin/env bash
# The off-policy comparison's runs (not the paper's), one at a time, each resumable:
#   scripts/offpolicy_runs.sh METHOD ENV SEEDS [EXTRA FLAGS...]
# METHOD is dagger, dac or sqil; runs go to results/offpolicy/ENV/METHOD/seedK, from 50 greedy
# demonstrations of the committed expert (results/demos/ENV.npz, recorded with seed 0 if missing;
# regenerated, not committed). DAgger labels with the committed expert and runs 20 rounds of
# 5000 steps; DAC and SQIL take STEPS (default 500000) environment steps. A run that has a
# checkpoint is resumed; a finished one is left alone. Then results/offpolicy/ENV/summary.{csv,md}
# (scripts/summarize_runs.py) are rebuilt.
set -euo pipefail
cd "$(dirname "$0")/.."
method=$1 env=$2 seeds=$3
shift 3
bin=${IMITATE_BIN:-target/release/imitate}
steps=${STEPS:-500000}
demos=results/demos/$env.npz
if [ ! -f "$demos" ]; then
  "$bin" demos --expert "experts/$env" --episodes 50 --seed 0 --out "$demos"
fi
for seed in ${seeds//,/ }; do
  out=results/offpolicy/$env/$method/seed$seed
  if [ -f "$out/policy.json" ] && [ ! -f "$out/checkpoint.safetensors" ]; then
    echo "$out: finished"; continue
  fi
  case $method in
    dagger) args=(--algo dagger --expert "experts/$env" --rounds 20 --round-steps 5000 --round-eval-episodes 3 --eval-episodes 10) ;;
    dac|sqil) args=(--algo "$method" --steps "$steps" --eval-episodes 10 --checkpoint-every 10) ;;
    *) echo "unknown method $method" >&2; exit 2 ;;
  esac
  if [ -f "$out/checkpoint.safetensors" ] && [ -f "$out/config.json" ]; then
    "$bin" train --resume "$out" --eval-episodes 10
  else
    "$bin" train "${args[@]}" --env "$env" --demos "$demos" --seed "$seed" --out "$out" "$@"
  fi
  git rev-parse --short HEAD > "$out/COMMIT" 2>/dev/null || true
done
python3 scripts/summarize_runs.py "$env" "results/offpolicy/$env" "Off-policy comparison on $env"
