#!/usr/bin/env bash
# The tuned-GAIL sweep: a grid of the discriminator choices the literature found to matter
# (reward form, absorbing states, gradient penalty, discriminator updates per iteration), each
# trained with `imitate train` on seeds the reported runs do not use (100 and up; the reports use
# 0-4), then summarised as normalized scores in OUT/summary.csv (one row per run) and
# OUT/summary.md (the mean per configuration, best first).
#
#   scripts/sweep_tuned_gail.sh ENV STEPS OUT [SEEDS] [CONFIG...]
#
# ENV: a Gymnasium id with committed demonstrations in results/demos; STEPS: env steps per run;
# SEEDS: comma separated (default 100); CONFIG: names of the grid below to run (default all).
# A run already finished (its policy.json exists) is not redone. IMITATE_BIN names the binary
# (default: the release build), JOBS the parallel runs (default 2). The grid's axes can be
# narrowed or widened with GP, FORMS, ABSORBING and UPDATES (space separated values); ALGO
# names the method the flags apply to (default gail; another's names start with it, e.g.
# `gail-norm-gp0-logit-absfalse-u32`); EXTRA adds flags to every run and TAG names them (its
# names then start with TAG, e.g. TAG=robust EXTRA="--state-norm robust").
set -euo pipefail
cd "$(dirname "$0")/.."

env_id=${1:?ENV}
steps=${2:?STEPS}
out=${3:?OUT}
seeds=${4:-100}
shift $(( $# < 4 ? $# : 4 ))
bin=${IMITATE_BIN:-target/release/imitate}
algo=${ALGO:-gail}
prefix=""
[ "$algo" = gail ] || prefix="$algo-"
[ -z "${TAG:-}" ] || prefix="$prefix$TAG-"
jobs=${JOBS:-2}
demos=results/demos/$env_id.npz
case "$env_id" in
  LunarLander*) preset=lunar ;;
  HalfCheetah* | Humanoid*) preset=mujoco ;;
  *) preset=default ;;
esac

# name: flags. The paper's GAIL (gp0-...-minus-log-d-u1) is in the grid.
declare -A grid
for gp in ${GP:-0 10}; do
  for form in ${FORMS:-minus-log-d logit log-one-minus-d}; do
    for abs in ${ABSORBING:-false true}; do
      for upd in ${UPDATES:-1 8}; do
        name="${prefix}gp$gp-$form-abs$abs-u$upd"
        grid[$name]="--grad-penalty $gp --reward-form $form --absorbing $abs --disc-updates $upd"
      done
    done
  done
done
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
  mapfile -t names < <(printf '%s\n' "${!grid[@]}" | sort)
fi

mkdir -p "$out"
# The reports' demonstrations: 50 greedy episodes of the committed expert from seed 0.
if [ ! -f "$demos" ]; then
  mkdir -p results/demos
  "$bin" demos --expert "experts/$env_id" --episodes 50 --seed 0 --out "$demos"
fi
tasks=()
for name in "${names[@]}"; do
  flags=${grid[$name]:?unknown configuration $name}
  for seed in ${seeds//,/ }; do
    dir=$out/$name/seed$seed
    [ -f "$dir/policy.json" ] && continue
    tasks+=("$bin train --algo $algo --env $env_id --demos $demos --preset $preset --steps $steps --seed $seed --eval-episodes 50 --checkpoint-every 0 --force --out $dir $flags ${EXTRA:-}")
  done
done
echo "sweep: ${#tasks[@]} runs to do in $out (${jobs} at a time)" >&2
printf '%s\n' "${tasks[@]}" | xargs -r -P "$jobs" -I{} sh -c '{} > /dev/null 2>&1 || echo "failed: {}" >&2'

python3 scripts/summarize_runs.py "$env_id" "$out" "Sweep on $env_id"
