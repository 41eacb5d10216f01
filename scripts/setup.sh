#!/usr/bin/env bash
# Everything a fresh machine needs: the OSMesa library (Debian) and a venv with the pinned packages.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

need_apt=()
for pkg in libosmesa6 libegl1 libgl1-mesa-dri; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need_apt+=("$pkg")
done
if ((${#need_apt[@]})); then
  if [[ $(id -u) -eq 0 ]]; then
    echo "setup: installing ${need_apt[*]} (off-screen rendering)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need_apt[@]}" >/dev/null
  else
    echo "setup: warning: ${need_apt[*]} missing and not root: OSMesa/EGL rendering will be unavailable" >&2
  fi
fi

if [[ ! -x .venv/bin/python ]]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[test]"
.venv/bin/python -c "import icsi_pipette.models.case, mujoco"
# the compiled drag (models/drag_plugin.c), built once into ~/.cache/icsi-pipette; without cc the
# models keep MuJoCo's inertia-box drag (same numbers, slower)
.venv/bin/python -c "from icsi_pipette.models import drag_plugin; print('setup: drag:', drag_plugin.status())"
echo "setup: ok ($(.venv/bin/python -c 'import mujoco; print("mujoco", mujoco.__version__)'))"
