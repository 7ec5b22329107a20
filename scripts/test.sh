#!/usr/bin/env bash
# Run every check of the project: set-up when needed, ruff, then pytest over tests/ and each
# package's test/ folder. Extra arguments go to pytest (e.g. -k arm_model, -x).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

bash scripts/setup.sh
set +u
# shellcheck disable=SC1091
. scripts/env.sh
set -u

echo '[test] ruff check'
ruff check .
echo '[test] pytest'
exec python -m pytest "$@"
