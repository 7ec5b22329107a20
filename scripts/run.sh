#!/usr/bin/env bash
# The main job: set up when needed, then run the simulated cell with its default scenario
# (the paper's 8 kg load, leader saturating, compensation taking over). Options go to
# scripts/run_cell.py (see --help).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
set +u
# shellcheck disable=SC1091
. scripts/env.sh
set -u
exec python scripts/run_cell.py "$@"
