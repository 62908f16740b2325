#!/usr/bin/env bash
# Sets up the Python reference that `imitate bench --item python-reference` compares against:
# the virtual environment .venv-reference at the repository root with imitation 1.0.1 (which
# brings stable-baselines3 2.2.1 and torch) and gymnasium 0.29.1 with MuJoCo 3.1.6 (the
# HalfCheetah-v4 / Humanoid-v4 environments SB3's SAC is timed on).
#
#   scripts/python_reference/setup.sh
#
# Idempotent: re-running reuses what is already installed. Needs python3 >= 3.9 (3.11 known
# to work) with venv and access to PyPI. The install takes a few minutes and pulls a CUDA
# build of torch (about 3 GB; PyPI has no CPU-only wheels), which runs fine on a CPU.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
VENV="$ROOT/.venv-reference"
PY="${PYTHON:-python3}"
PINS=(
  "imitation==1.0.1"
  "stable-baselines3==2.2.1"
  "torch==2.15.0"
  "numpy==1.26.4"
  "pyarrow==21.0.0"
  "gymnasium[mujoco]==0.29.1"
  "mujoco==3.1.6"
)

if [[ ! -x "$VENV/bin/python" ]]; then
  echo "creating $VENV" >&2
  "$PY" -m venv "$VENV"
fi
VPY="$VENV/bin/python"

have() {
  "$VPY" - <<'PY' 2>/dev/null
import sys, importlib.metadata as m
want = {"imitation": "1.0.1", "stable_baselines3": "2.2.1", "torch": "2.15.0", "numpy": "1.26.4",
        "gymnasium": "0.29.1", "mujoco": "3.1.6"}
sys.exit(0 if all(m.version(k) == v for k, v in want.items()) else 1)
PY
}

if have; then
  echo "$VENV already has the pinned packages" >&2
else
  echo "installing ${PINS[*]} into $VENV" >&2
  "$VPY" -m pip install --upgrade pip >&2
  "$VPY" -m pip install "${PINS[@]}" >&2
fi
"$VPY" - <<'PY'
import importlib.metadata as m
for k in ["imitation", "stable_baselines3", "torch", "gymnasium", "mujoco", "numpy"]:
    print(f"{k} {m.version(k)}")
PY
