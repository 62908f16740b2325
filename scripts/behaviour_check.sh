#!/usr/bin/env bash
# Behaviour check for refactors: records short seeded runs with one build of `imitate` and
# compares the `metrics.csv` of two recordings, every column but the clocks (`wall_seconds`,
# `cpu_seconds`), exactly.
#
#   scripts/behaviour_check.sh record IMITATE_BIN DIR   # run the short runs with that binary into DIR
#   scripts/behaviour_check.sh compare DIR_A DIR_B      # exit 1 and name the run if any row differs
#
# Typical use (before and after a change, on the same machine):
#   git worktree add /tmp/before <old-commit> && (cd /tmp/before && cargo build --release -p imitate-cli --features mujoco)
#   scripts/behaviour_check.sh record /tmp/before/target/release/imitate /tmp/rec-before
#   cargo build --release -p imitate-cli --features mujoco
#   scripts/behaviour_check.sh record target/release/imitate /tmp/rec-after
#   scripts/behaviour_check.sh compare /tmp/rec-before /tmp/rec-after
#
# Runs: CartPole-v1 PPO, BC, GAIL and GAIL-norm; LunarLander-v3 GAIL; and, when the binary has
# MuJoCo, HalfCheetah-v5 SAC and GAIL. Both recordings must use the same kernel path
# (IMITATE_KERNELS, default native) on the same kind of CPU: native kernels sum in a CPU-dependent
# order (README, "Reproducibility across CPUs").
#
# One change moved numbers on purpose: 68ac67b (acting's log-probabilities from the formula
# training uses, `crates/imitate/src/distributions/`) changes the PPO and GAIL runs by rounding;
# BC and SAC stay. Compare a refactor against a build at or after it, or before it, not across it.
set -euo pipefail
cd "$(dirname "$0")/.."

record() {
  local bin=$1 out=$2
  mkdir -p "$out"
  export IMITATE_NO_PROGRESS=1 IMITATE_CACHE_DIR="$out/cache" RAYON_NUM_THREADS=1
  "$bin" --version > "$out/VERSION"
  "$bin" demos --expert experts/CartPole-v1 --episodes 10 --seed 0 --out "$out/cartpole.npz" > /dev/null
  "$bin" expert --env CartPole-v1 --steps 20480 --seed 1 --eval-episodes 5 --out "$out/cartpole-ppo" > /dev/null
  "$bin" train --algo bc --env CartPole-v1 --demos "$out/cartpole.npz" --seed 1 --eval-episodes 5 --out "$out/cartpole-bc" > /dev/null
  for algo in gail gail-norm; do
    "$bin" train --algo "$algo" --env CartPole-v1 --demos "$out/cartpole.npz" --steps 20480 --seed 1 \
      --eval-episodes 5 --out "$out/cartpole-$algo" > /dev/null
  done
  "$bin" demos --expert experts/LunarLander-v3 --episodes 5 --seed 0 --out "$out/lunar.npz" > /dev/null
  "$bin" train --algo gail --env LunarLander-v3 --demos "$out/lunar.npz" --preset lunar --steps 16384 --seed 1 \
    --eval-episodes 3 --out "$out/lunar-gail" > /dev/null
  if "$bin" demos --expert experts/HalfCheetah-v5 --episodes 2 --seed 0 --out "$out/cheetah.npz" > /dev/null 2>&1; then
    "$bin" expert --env HalfCheetah-v5 --algo sac --steps 6000 --seed 1 --eval-episodes 1 --out "$out/cheetah-sac" > /dev/null
    # --obs-norm true: the learner's observation normalization, explicit (the mujoco preset's
    # value, which `--algo gail` took before the method registry; now the method decides).
    "$bin" train --algo gail --env HalfCheetah-v5 --demos "$out/cheetah.npz" --preset mujoco --steps 16384 --seed 1 \
      --obs-norm true --eval-episodes 1 --out "$out/cheetah-gail" > /dev/null
  else
    echo "(no MuJoCo in $bin: HalfCheetah runs skipped)"
  fi
  echo "recorded $(ls -d "$out"/*/ | grep -vc cache) runs in $out"
}

# metrics.csv without its clock columns (a recording before cpu_seconds was logged has none).
strip_wall() {
  python3 -c '
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
drop = {j for j, h in enumerate(rows[0]) if h in ("wall_seconds", "cpu_seconds")}
for r in rows:
    print(",".join(c for j, c in enumerate(r) if j not in drop))
' "$1"
}

compare() {
  local a=$1 b=$2 bad=0 n=0
  for m in "$a"/*/metrics.csv; do
    local run
    run=$(basename "$(dirname "$m")")
    [ "$run" = cache ] && continue
    n=$((n + 1))
    if [ ! -f "$b/$run/metrics.csv" ]; then
      echo "MISSING $run in $b"; bad=1; continue
    fi
    if diff <(strip_wall "$m") <(strip_wall "$b/$run/metrics.csv") > /dev/null; then
      echo "same    $run ($(($(wc -l < "$m") - 1)) rows)"
    else
      echo "DIFFERS $run"; bad=1
    fi
  done
  [ "$n" -gt 0 ] || { echo "no runs in $a"; exit 1; }
  exit $bad
}

case "${1:-}" in
  record) [ $# -eq 3 ] || { echo "usage: $0 record IMITATE_BIN DIR" >&2; exit 2; }; record "$2" "$3" ;;
  compare) [ $# -eq 3 ] || { echo "usage: $0 compare DIR_A DIR_B" >&2; exit 2; }; compare "$2" "$3" ;;
  *) sed -n '2,8p' "$0" >&2; exit 2 ;;
esac
