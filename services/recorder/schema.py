"""MCAP schemas for protobuf message types: a FileDescriptorSet, so any MCAP reader decodes the file."""
from __future__ import annotations

from functools import lru_cache

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import Message
from mcap_protobuf.schema import build_file_descriptor_set

from services.recorder.mcap_writer import SchemaSpec

PROTOBUF = "protobuf"


@lru_cache(maxsize=None)
def protobuf_schema(msg_type: type[Message]) -> SchemaSpec:
    """The schema record of ``msg_type``: its full name and the FileDescriptorSet of its file and imports."""
    fds = build_file_descriptor_set(msg_type)
    return SchemaSpec(name=msg_type.DESCRIPTOR.full_name, encoding=PROTOBUF, data=fds.SerializeToString())


@lru_cache(maxsize=None)
def message_class_from_schema(name: str, data: bytes) -> type[Message]:
    """A message class built from an embedded FileDescriptorSet, for files whose keys we do not know."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(data)
    pool = descriptor_pool.DescriptorPool()
    for file in fds.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
