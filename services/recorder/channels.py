"""How the recorder describes a channel in its metadata, shared by the recorder and the readers.

MCAP messages have no per-message metadata, so the publisher's sequence number (the Zenoh
attachment's ``seq``) goes in the message's ``sequence`` field; the channel says so.
"""
from __future__ import annotations

ATTACHMENT = "binpick.attachment"   # "seq": sequence = attachment seq mod 2**32; "none": no binpick attachment
ATTACHMENT_SEQ = "seq"
ATTACHMENT_NONE = "none"
MALFORMED = "binpick.malformed"     # "true": payloads that did not decode as the key's type, kept verbatim
RECORDER_METADATA = "binpick.recorder"  # metadata record written when the file is finalised


def channel_metadata(has_attachment: bool, malformed: bool) -> dict[str, str]:
    meta = {ATTACHMENT: ATTACHMENT_SEQ if has_attachment else ATTACHMENT_NONE}
    if malformed:
        meta[MALFORMED] = "true"
    return meta


def carries_seq(metadata: dict[str, str]) -> bool:
    return metadata.get(ATTACHMENT) == ATTACHMENT_SEQ


def is_malformed(metadata: dict[str, str]) -> bool:
    return metadata.get(MALFORMED) == "true"
