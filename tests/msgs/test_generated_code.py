"""The committed *_pb2.py files are exactly what scripts/gen_proto.sh generates from proto/."""
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_generated_code_matches_proto(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "grpc_tools.protoc", "-I", str(REPO / "proto"), f"--python_out={tmp_path}", f"--pyi_out={tmp_path}",
         *sorted(str(p) for p in (REPO / "proto/binpick/msgs/v1").glob("*.proto"))],
        check=True,
    )
    generated = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*_pb2.py*"))
    committed = sorted(p.relative_to(REPO) for p in (REPO / "binpick/msgs/v1").glob("*_pb2.py*"))
    assert generated == committed, "a .proto file has no committed generated code (or the reverse): run scripts/gen_proto.sh"
    stale = [str(p) for p in generated if (tmp_path / p).read_bytes() != (REPO / p).read_bytes()]
    assert not stale, f"generated code is stale, run scripts/gen_proto.sh: {stale}"
