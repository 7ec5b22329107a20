#!/usr/bin/env bash
# Set up the cell from nothing: .venv with every package pinned, the ROS 2 Jazzy wheels
# repaired, ros2_ws built with colcon into ros2_ws/install, and (where node and npm are) the
# npm packages of Foxglove's readers that tests/recordings/test_foxglove_readers.py runs.
#
# Idempotent: each stage keeps a stamp (a hash of its inputs) and is skipped when its inputs
# did not change, so a second run takes a second or two.
#
# With a system ROS 2 Jazzy (/opt/ros/jazzy/setup.bash) the wheels are not installed: the
# system's ROS is used, and only the project's own Python packages go into the venv.
# DUALARM_USE_WHEELS=1 forces the wheels; PYTHON=... chooses the interpreter.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
WS="$ROOT/ros2_ws"
SYSTEM_ROS_SETUP=/opt/ros/jazzy/setup.bash

log() { echo "[setup] $*" >&2; }
die() { echo "[setup] error: $*" >&2; exit 1; }
hash_files() { cat "$@" | sha256sum | cut -d' ' -f1; }
start_ns=$(date +%s%N)

if [ -f "$SYSTEM_ROS_SETUP" ] && [ "${DUALARM_USE_WHEELS:-0}" != 1 ]; then
  mode=system
  python="${PYTHON:-/usr/bin/python3}"
  requirements=("$ROOT/requirements/system-ros.txt")
else
  mode=wheels
  python="${PYTHON:-python3.11}"
  requirements=("$ROOT/requirements/python.txt" "$ROOT/requirements/ros-jazzy-wheels.txt")
fi
command -v "$python" >/dev/null || die "no $python on PATH (the ROS 2 Jazzy wheels are built for CPython 3.11; set PYTHON=...)"
py_version=$("$python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
if [ "$mode" = wheels ] && [ "$py_version" != 3.11 ]; then
  die "$python is Python $py_version; the ROS 2 Jazzy wheels need CPython 3.11 (set PYTHON=...)"
fi

# --- 1. the venv and its pinned packages ----------------------------------------------
venv_stamp="$mode $py_version $(hash_files "${requirements[@]}" "$ROOT/scripts/setup.sh")"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$VENV/.dualarm-venv-stamp" 2>/dev/null)" != "$venv_stamp" ]; then
  log "creating $VENV ($mode ROS 2 Jazzy, Python $py_version)"
  rm -rf "$VENV"
  if [ "$mode" = system ]; then
    "$python" -m venv --system-site-packages "$VENV"
  else
    "$python" -m venv "$VENV"
  fi
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check pip==26.3
  if [ "$mode" = system ]; then
    "$VENV/bin/python" -m pip install --quiet --no-deps -r "${requirements[0]}"
  else
    "$VENV/bin/python" -m pip install --quiet -r "${requirements[0]}" -r "${requirements[1]}"
  fi

  if [ "$mode" = wheels ]; then
    # The message wheels' exported CMake targets name the wheel builder's include folders;
    # point them at this interpreter's Python and numpy headers (inside the venv only).
    py_include=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
    np_include=$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')
    [ -f "$py_include/Python.h" ] || die "no Python.h in $py_include: install the Python $py_version headers"
    mapfile -t broken < <(grep -l '/opt/python/cp311-cp311' "$VENV"/share/*/cmake/*.cmake || true)
    for file in "${broken[@]}"; do
      sed -i -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$np_include#g" \
             -e "s#/opt/python/cp311-cp311/include/python3.11#$py_include#g" "$file"
    done
    log "repaired the include paths of ${#broken[@]} CMake exports"
    if grep -q '/opt/python/cp311-cp311' "$VENV"/share/*/cmake/*.cmake; then
      die 'CMake exports still name /opt/python/cp311-cp311 after the repair'
    fi
  fi
  echo "$venv_stamp" > "$VENV/.dualarm-venv-stamp"
  rm -f "$WS/install/.dualarm-build-stamp"
else
  log "venv up to date"
fi

# --- 2. build ros2_ws ------------------------------------------------------------------
build_stamp="$venv_stamp $(cd "$WS/src" && find . -type f -not -path '*/__pycache__/*' \
  -not -name '*.pyc' -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$WS/install/.dualarm-build-stamp" 2>/dev/null)" != "$build_stamp" ]; then
  log "building ros2_ws with colcon"
  (
    set +u
    # shellcheck disable=SC1090
    if [ "$mode" = system ]; then . "$SYSTEM_ROS_SETUP"; fi
    # shellcheck disable=SC1091
    . "$VENV/bin/activate"
    if [ "$mode" = wheels ]; then
      export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
    fi
    cd "$WS"
    mkdir -p "$WS/log"
    colcon --log-base "$WS/log" build --symlink-install \
      --base-paths src --build-base build --install-base install \
      --event-handlers console_cohesion+ status- \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
      > "$WS/log/colcon-build.txt" 2>&1 \
      || { tail -n 60 "$WS/log/colcon-build.txt" >&2; exit 1; }
  ) || die "colcon build failed (full log: ros2_ws/log/colcon-build.txt)"
  echo "$build_stamp" > "$WS/install/.dualarm-build-stamp"
else
  log "ros2_ws up to date"
fi

# --- 3. the npm packages of Foxglove's readers (tests/foxglove_reader) -----------------
# Only where node and npm are: without them the test that uses them skips and says why.
READER="$ROOT/tests/foxglove_reader"
if command -v node >/dev/null && command -v npm >/dev/null; then
  npm_stamp="$(node --version) $(hash_files "$READER/package.json" "$READER/package-lock.json")"
  if [ "$(cat "$READER/node_modules/.dualarm-npm-stamp" 2>/dev/null)" != "$npm_stamp" ]; then
    log "installing Foxglove's readers (npm ci in tests/foxglove_reader)"
    # no install scripts: none of these packages needs one (their wasm ships in the package)
    (cd "$READER" && npm ci --ignore-scripts --no-audit --no-fund --loglevel=error) >&2 \
      || die "npm ci failed in tests/foxglove_reader"
    echo "$npm_stamp" > "$READER/node_modules/.dualarm-npm-stamp"
  else
    log "Foxglove's readers up to date"
  fi
else
  log "no node and npm on PATH: Foxglove's readers not installed (their test skips)"
fi

elapsed_ms=$(( ($(date +%s%N) - start_ns) / 1000000 ))
log "ready in $((elapsed_ms / 1000)).$(printf '%03d' $((elapsed_ms % 1000))) s; to use it: source scripts/env.sh"
