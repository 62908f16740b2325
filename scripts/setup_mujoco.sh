#!/usr/bin/env bash
# Sets up MuJoCo 3.17.0 for imitate-envs' `mujoco` feature (HalfCheetah-v5, Humanoid-v5).
#
# Creates the virtual environment .venv-mujoco with the PyPI `mujoco==3.17.0` wheel (which ships
# libmujoco.so.3.17.0, the library mujoco-rs 7.0.0+mj-3.17.0 links against) and
# `gymnasium==1.4.0` (the model XMLs and the parity reference), makes the directory
# .venv-mujoco/mujoco-lib holding an unversioned libmujoco.so symlink, and prints the exports:
#
#   eval "$(scripts/setup_mujoco.sh --print-env)"   # after a first plain run, or all at once
#
# Idempotent: re-running reuses what is already installed. Needs python3 >= 3.9 with venv and
# access to PyPI.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv-mujoco"
LIBDIR="$VENV/mujoco-lib"
MUJOCO_VERSION="3.17.0"
GYMNASIUM_VERSION="1.4.0"
QUIET=0
[[ "${1:-}" == "--print-env" ]] && QUIET=1

log() { if [[ $QUIET == 0 ]]; then echo "$@" >&2; fi; }

PY="${PYTHON:-python3}"
if [[ ! -x "$VENV/bin/python" ]]; then
  log "creating $VENV"
  "$PY" -m venv "$VENV"
fi
VPY="$VENV/bin/python"

have() {
  "$VPY" - "$MUJOCO_VERSION" "$GYMNASIUM_VERSION" <<'PY' 2>/dev/null
import sys, importlib.metadata as m
ok = m.version("mujoco") == sys.argv[1] and m.version("gymnasium") == sys.argv[2]
sys.exit(0 if ok else 1)
PY
}
if ! have; then
  log "installing gymnasium[mujoco]==$GYMNASIUM_VERSION mujoco==$MUJOCO_VERSION into $VENV"
  if [[ $QUIET == 1 ]]; then
    "$VPY" -m pip install -q "gymnasium[mujoco]==$GYMNASIUM_VERSION" "mujoco==$MUJOCO_VERSION" >&2
  else
    "$VPY" -m pip install "gymnasium[mujoco]==$GYMNASIUM_VERSION" "mujoco==$MUJOCO_VERSION" >&2
  fi
fi

read -r MJ_PKG GYM_PKG < <("$VPY" - <<'PY'
import os, importlib.util as u
print(os.path.dirname(u.find_spec("mujoco").origin), os.path.dirname(u.find_spec("gymnasium").origin))
PY
)
SO="$MJ_PKG/libmujoco.so.$MUJOCO_VERSION"
if [[ ! -f "$SO" ]]; then
  echo "error: $SO not found: the mujoco wheel does not ship the expected library" >&2
  exit 1
fi
ASSETS="$GYM_PKG/envs/mujoco/assets"
for f in half_cheetah.xml humanoid.xml; do
  [[ -f "$ASSETS/$f" ]] || { echo "error: $ASSETS/$f not found" >&2; exit 1; }
done

mkdir -p "$LIBDIR"
ln -sf "$SO" "$LIBDIR/libmujoco.so"
ln -sf "$SO" "$LIBDIR/libmujoco.so.$MUJOCO_VERSION"

log ""
log "MuJoCo $MUJOCO_VERSION is ready. Use these exports (or: eval \"\$(scripts/setup_mujoco.sh --print-env)\"):"
echo "export MUJOCO_DYNAMIC_LINK_DIR=\"$LIBDIR\""
echo "export LD_LIBRARY_PATH=\"$LIBDIR\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}\""
echo "export IMITATE_MUJOCO_ASSETS=\"$ASSETS\""
log "then: cargo test -p imitate-envs --features mujoco"
