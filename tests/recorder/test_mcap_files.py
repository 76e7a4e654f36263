"""The MCAP file layer without Zenoh: round trips, generic readers, cut files, sink rules, replay order."""
from __future__ import annotations

import shutil

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from binpick import codec, keys
from services.recorder import channels
from services.recorder.errors import RecordingError
from services.recorder.mcap_reader import McapReader
from services.recorder.mcap_writer import McapWriter
from services.recorder.samples import iter_samples, iter_samples_by_stamp
from services.recorder.sink import SampleSink

from .traffic import depth_message, small_message

WRENCH_KEY = keys.JR3_WRENCH.key()
DEPTH_KEY = keys.KINECT_DEPTH.key()


def _att(seq: int, send_ns: int = 123) -> bytes:
    return codec.Attachment(seq, send_ns).to_bytes()


def _write_traffic(path, steps: int, compression: str = "zstd", finish: bool = True, flush_every: int | None = None):
    """Wrench every step and a depth frame every 10 steps through a SampleSink; returns (sink, payloads, flush offsets)."""
    sink = SampleSink(McapWriter(path, compression=compression, chunk_size=1 << 30))
    payloads = []
    offsets = []  # (bytes written after a flush, messages written by then)
    for step in range(steps):
        batch = [(WRENCH_KEY, codec.encode(small_message(keys.JR3_WRENCH, step)), step)]
        if step % 10 == 0:
            batch.append((DEPTH_KEY, codec.encode(depth_message(step, step // 10)), step // 10))
        for key, payload, seq in batch:
            sink.add(key, payload, _att(seq), 1_000 + step)
            payloads.append((key, payload, seq, step * 2_000_000))
        if flush_every and (step + 1) % flush_every == 0:
            sink.flush()
            offsets.append((sink.writer.bytes_written, len(payloads)))
    if finish:
        sink.finish()
    else:
        sink.flush()
        offsets.append((sink.writer.bytes_written, len(payloads)))
    return sink, payloads, offsets


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_round_trip_keeps_bytes_stamps_sequences(tmp_path, compression):
    path = tmp_path / "r.mcap"
    _, written, _ = _write_traffic(path, 50, compression)
    reader = McapReader(path)
    assert reader.finalised
    got = [(s.key, s.payload, s.attachment.seq, s.publish_time_ns) for s in iter_samples(reader)]
    assert got == written
    assert reader.state.complete and reader.state.stop_reason is None
    meta = reader.state.metadata[channels.RECORDER_METADATA]
    assert meta["recorded"] == '{"binpick/cell0/sensors/jr3/wrench": 50, "binpick/cell0/sensors/kinect/depth": 5}'


def test_a_generic_mcap_reader_decodes_every_message(tmp_path):
    """Only mcap + mcap-protobuf-support: the schema embedded in the file is all a reader needs."""
    path = tmp_path / "r.mcap"
    _write_traffic(path, 20)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary.statistics.message_count == 22
        decoded = list(reader.iter_decoded_messages())
    wrenches = [m for _, c, _, m in decoded if c.topic == WRENCH_KEY]
    depths = [m for _, c, _, m in decoded if c.topic == DEPTH_KEY]
    assert [w.force_n.x for w in wrenches] == list(range(20))
    assert [d.width for d in depths] == [640, 640] and len(depths[1].data) == 640 * 480 * 2
    assert {c.message_encoding for _, c, _, _ in decoded} == {"protobuf"}
    assert type(depths[0]).DESCRIPTOR.full_name == "foxglove.RawImage"


def test_unfinalised_file_reads_whole_chunks_up_to_every_cut(tmp_path):
    """Cut a never-finalised file at many offsets: what reads is always a prefix made of whole chunks."""
    path = tmp_path / "killed.mcap"
    _, written, offsets = _write_traffic(path, 60, compression="zstd", finish=False, flush_every=7)
    data = path.read_bytes()
    assert not McapReader(path).finalised
    cut_path = tmp_path / "cut.mcap"
    chunk_ends = [0] + [n for _, n in offsets]
    cuts = sorted(set(range(8, len(data) + 1, max(1, len(data) // 400))) | {o for o, _ in offsets} | {len(data)})
    for cut in cuts:
        cut_path.write_bytes(data[:cut])
        reader = McapReader(cut_path)
        got = [(s.key, s.payload, s.attachment.seq, s.publish_time_ns) for s in iter_samples(reader)]
        assert got == written[: len(got)], cut
        assert len(got) in chunk_ends, cut
        before = max((n for o, n in offsets if o <= cut), default=0)
        assert len(got) >= before, cut  # every chunk that ends before the cut is read
        assert not reader.state.complete and reader.state.stop_reason


def test_sink_keeps_malformed_verbatim_and_skips_unknown_keys(tmp_path):
    path = tmp_path / "r.mcap"
    sink = SampleSink(McapWriter(path))
    good = codec.encode(small_message(keys.JR3_WRENCH, 5))
    no_header = codec.encode(keys.JR3_WRENCH.msg_type())  # parses, but fails the codec's header check
    garbage = b"\xff\xff\xff\xff"
    assert sink.add(WRENCH_KEY, good, _att(7), 1)
    assert sink.add(WRENCH_KEY, no_header, _att(8), 2)
    assert sink.add(WRENCH_KEY, garbage, None, 3)
    assert not sink.add("binpick/cell0/not/a/topic", good, _att(0), 4)
    assert not sink.add("other/root/x", good, None, 5)
    sink.finish()
    assert sink.malformed == {WRENCH_KEY: 2}
    assert sink.skipped_unknown == {"binpick/cell0/not/a/topic": 1, "other/root/x": 1}
    samples = list(iter_samples(path))
    assert [s.payload for s in samples] == [good, no_header, garbage]
    assert [s.attachment.seq if s.attachment else None for s in samples] == [7, 8, None]
    # a malformed payload without its own stamp takes its key's last good stamp, so replay keeps it in place
    assert [s.publish_time_ns for s in samples] == [10_000_000] * 3
    assert [s.log_time_ns for s in samples] == [1, 2, 3]
    assert [s.payload for s in iter_samples(path, include_malformed=False)] == [good]


def test_sink_can_drop_malformed_payloads_and_still_counts_them(tmp_path):
    path = tmp_path / "r.mcap"
    dropped = []
    sink = SampleSink(McapWriter(path), keep_malformed=False, on_drop=lambda key, reason: dropped.append(key))
    good = codec.encode(small_message(keys.JR3_WRENCH, 1))
    assert sink.add(WRENCH_KEY, good, _att(0), 1)
    assert not sink.add(WRENCH_KEY, b"\xff\xff", _att(1), 2)
    sink.finish()
    assert dropped == [WRENCH_KEY] and sink.malformed == {WRENCH_KEY: 1}
    assert [s.payload for s in iter_samples(path)] == [good]


@settings(max_examples=30, deadline=None)
@given(stamps=st.lists(st.integers(0, 20), min_size=0, max_size=60))
def test_replay_order_is_by_stamp_then_file_order(tmp_path_factory, stamps):
    path = tmp_path_factory.mktemp("order") / "r.mcap"
    sink = SampleSink(McapWriter(path, chunk_size=200))  # many chunks
    for i, stamp in enumerate(stamps):
        msg = small_message(keys.ADIS_IMU, 0)
        msg.header.stamp_ns = stamp
        msg.header.seq = i
        sink.add(keys.ADIS_IMU.key(), codec.encode(msg), _att(i), 1000 + i)
    sink.finish()
    got = [s.attachment.seq for s in iter_samples_by_stamp(path)]
    assert got == sorted(range(len(stamps)), key=lambda i: (stamps[i], i))


def test_reader_rejects_missing_empty_and_foreign_files(tmp_path):
    with pytest.raises(RecordingError, match="no such file"):
        McapReader(tmp_path / "nope.mcap")
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(RecordingError, match="empty"):
        McapReader(tmp_path / "empty.mcap")
    (tmp_path / "text.mcap").write_text("hello, this is not a recording\n")
    with pytest.raises(RecordingError, match="not an MCAP file"):
        McapReader(tmp_path / "text.mcap")


def test_writer_refuses_to_overwrite(tmp_path):
    path = tmp_path / "r.mcap"
    path.write_bytes(b"keep me")
    with pytest.raises(RecordingError, match="exists"):
        McapWriter(path)
    assert path.read_bytes() == b"keep me"
    McapWriter(path, overwrite=True).finish()
    assert McapReader(path).finalised


def test_damaged_finalised_file_stops_with_a_reason(tmp_path):
    path = tmp_path / "r.mcap"
    _write_traffic(path, 40, flush_every=10)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    reader = McapReader(bad)
    got = list(iter_samples(reader))
    assert reader.finalised and not reader.state.complete
    assert "unreadable record" in reader.state.stop_reason
    assert len(got) < 44
    shutil.copy(path, tmp_path / "copy.mcap")
    assert len(list(iter_samples(tmp_path / "copy.mcap"))) == 44
