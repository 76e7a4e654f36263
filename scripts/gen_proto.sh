#!/usr/bin/env bash
# Regenerates binpick/msgs/v1/*_pb2.py from proto/. The generated code is committed;
# tests/msgs/test_generated_code.py fails when running this would change it.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-.}"
PY="${PYTHON:-.venv/bin/python}"
"$PY" -m grpc_tools.protoc -I proto --python_out="$out" --pyi_out="$out" proto/binpick/msgs/v1/*.proto
