#!/usr/bin/env bash
# The test command: sets up if needed, then runs the whole suite. Extra arguments go to pytest.
set -uo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh || exit 1
export MUJOCO_GL="${MUJOCO_GL:-egl}"
# Determinism: one BLAS thread and a fixed hash seed (DESIGN.md, "Time and determinism").
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONHASHSEED=0
.venv/bin/python -m pytest "$@"
rc=$?
if [ $rc -eq 5 ]; then
  echo "test.sh: pytest collected no tests; that is a failure" >&2
  exit 1
fi
exit $rc
