"""Decodes every message of every channel of MCAP shards with the official
Python reader (`mcap`, `mcap-protobuf-support`), as Foxglove would, and
prints what it found as JSON on stdout, for a person or a test to compare
with the shard's own reader.

    python shard_check.py SHARD.mcap [SHARD.mcap ...]

Protobuf channels are decoded through the schema each channel carries (the
FileDescriptorSet of `foxglove.RawImage` and so on), JSON channels with
`json`. A message that no decoder takes, or that fails to decode, is an
error: the script exits 1 and says which.
"""

import json
import sys

from mcap.decoder import DecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory


class JsonDecoderFactory(DecoderFactory):
    """The `json` message encoding (our meta and ground-truth channels)."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding == "json":
            return lambda data: json.loads(data)
        return None


def stamp_ns(t):
    return t.seconds * 1_000_000_000 + t.nanos


def describe(schema_name, m):
    """The fields of a decoded message that say what it holds."""
    if schema_name == "foxglove.RawImage":
        return {
            "width": m.width,
            "height": m.height,
            "encoding": m.encoding,
            "step": m.step,
            "data_bytes": len(m.data),
            "frame_id": m.frame_id,
            "timestamp_ns": stamp_ns(m.timestamp),
        }
    if schema_name == "foxglove.PointCloud":
        return {
            "points": len(m.data) // m.point_stride if m.point_stride else 0,
            "point_stride": m.point_stride,
            "fields": [f.name for f in m.fields],
            "frame_id": m.frame_id,
            "timestamp_ns": stamp_ns(m.timestamp),
        }
    if schema_name == "foxglove.FrameTransform":
        return {
            "parent_frame_id": m.parent_frame_id,
            "child_frame_id": m.child_frame_id,
            "translation": [m.translation.x, m.translation.y, m.translation.z],
            "rotation": [m.rotation.x, m.rotation.y, m.rotation.z, m.rotation.w],
            "timestamp_ns": stamp_ns(m.timestamp),
        }
    if schema_name == "foxglove.VoxelGrid":
        return {
            # Columns, rows, slices (VoxelGrid stores no slice count).
            "size": [
                m.column_count,
                m.row_count,
                len(m.data) // m.slice_stride if m.slice_stride else 0,
            ],
            "cell_size": [m.cell_size.x, m.cell_size.y, m.cell_size.z],
            "cell_stride": m.cell_stride,
            "fields": [f.name for f in m.fields],
            "data_bytes": len(m.data),
            "frame_id": m.frame_id,
            "timestamp_ns": stamp_ns(m.timestamp),
        }
    if isinstance(m, dict):
        return {"keys": sorted(m.keys())}
    return {"type": type(m).__name__}


def check(path):
    with open(path, "rb") as f:
        reader = make_reader(
            f,
            validate_crcs=True,
            decoder_factories=[ProtobufDecoderFactory(), JsonDecoderFactory()],
        )
        channels = {}
        messages = []
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            log_time_order=False
        ):
            channels.setdefault(
                channel.topic,
                {
                    "schema": schema.name if schema else "",
                    "schema_encoding": schema.encoding if schema else "",
                    "message_encoding": channel.message_encoding,
                    "messages": 0,
                },
            )["messages"] += 1
            entry = {"topic": channel.topic, "log_time_ns": message.log_time}
            entry.update(describe(schema.name if schema else "", decoded))
            messages.append(entry)
    return {"path": path, "channels": channels, "messages": messages}


def main(paths):
    if not paths:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        print(json.dumps([check(p) for p in paths]))
    except Exception as e:  # the reader's own errors name the record
        print(f"shard_check: {e.__class__.__name__}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
