#!/usr/bin/env bash
# The test command: sets up if needed (with the test packages), then runs the suite. Extra arguments
# go to pytest. Checks marked `long` (over a minute each) run only with BINPICK_LONG_TESTS=1.
set -uo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --test || exit 1
export MUJOCO_GL="${MUJOCO_GL:-egl}"
# Determinism: one BLAS thread and a fixed hash seed (docs/design.md, "Time and determinism").
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONHASHSEED=0
.venv/bin/python -m pytest "$@"
rc=$?
if [ $rc -eq 5 ]; then
  echo "test.sh: pytest collected no tests; that is a failure" >&2
  exit 1
fi
exit $rc
