"""JSON schemas of Foxglove's well-known messages (``foxglove.FrameTransforms``,
``foxglove.SceneUpdate``), derived from the definitions that ``foxglove-sdk`` ships.

Foxglove reads its well-known schemas JSON-encoded as well as in protobuf: a channel with
``message_encoding = "json"``, schema encoding ``jsonschema`` and the schema name
``foxglove.FrameTransforms`` is drawn by the 3D panel. The SDK carries the definitions as
protobuf descriptors (``foxglove.messages.FrameTransforms.get_schema()``); this module turns
them into JSON schemas the way Foxglove's published ``schemas/jsonschema/*.json`` read:

* ``google.protobuf.Timestamp`` / ``Duration`` -> ``{"sec": int, "nsec": int}``;
* enums -> integers (their values), bytes -> base64 strings, repeated -> arrays;
* 64-bit floats -> ``number``, integers -> ``integer``, strings, booleans;
* no properties beyond the definition's (``additionalProperties: false``).

The schemas are shipped in ``foxglove_schemas.json`` beside this file (the writer needs
neither protobuf nor a build step); ``python -m twin.io.foxglove_schemas`` writes that file
again from the installed SDK, and a test checks that the two agree.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

__all__ = ["SCHEMA_NAMES", "SCHEMA_FILE", "LAYOUT_FILE", "json_schema", "schemas_from_sdk", "protobuf_class"]

SCHEMA_NAMES = ("foxglove.FrameTransforms", "foxglove.SceneUpdate")
SCHEMA_FILE = Path(__file__).with_name("foxglove_schemas.json")
LAYOUT_FILE = Path(__file__).with_name("foxglove_layout.json")
"""The shipped Foxglove layout: a 3D panel of the rig and the plots of Fellag & Belhocine's Figs. 4-8."""

_TIME = {"type": "object", "title": "time", "properties": {
    "sec": {"type": "integer", "minimum": 0},
    "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}, "required": ["sec", "nsec"],
         "additionalProperties": False}
_DURATION = {"type": "object", "title": "duration", "properties": {
    "sec": {"type": "integer"},
    "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}, "required": ["sec", "nsec"],
         "additionalProperties": False}


@cache
def json_schema(name: str) -> bytes:
    """The shipped JSON schema of the Foxglove message ``name`` (e.g. ``foxglove.SceneUpdate``), as bytes."""
    schemas = json.loads(SCHEMA_FILE.read_text())
    if name not in schemas:
        raise KeyError(f"no shipped JSON schema for {name!r}; expected one of {sorted(schemas)}")
    return json.dumps(schemas[name], separators=(",", ":")).encode()


def _sdk_descriptor(name: str):
    """The protobuf Descriptor of ``name`` from the FileDescriptorSet the SDK ships."""
    import foxglove.messages as fm
    from google.protobuf import descriptor_pb2, descriptor_pool

    schema = getattr(fm, name.split(".", 1)[1]).get_schema()
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(bytes(schema.data)).file:
        pool.Add(file)
    return pool.FindMessageTypeByName(name)


def protobuf_class(name: str) -> type:
    """A protobuf message class of the Foxglove message ``name``, built from the SDK's descriptor
    (used to check JSON messages against Foxglove's own definition)."""
    from google.protobuf import message_factory

    return message_factory.GetMessageClass(_sdk_descriptor(name))


def _field_schema(field) -> dict:
    from google.protobuf.descriptor import FieldDescriptor as F

    if field.type == F.TYPE_MESSAGE:
        full = field.message_type.full_name
        item = _TIME if full == "google.protobuf.Timestamp" else _DURATION if full == "google.protobuf.Duration" \
            else _message_schema(field.message_type)
    elif field.type == F.TYPE_ENUM:
        item = {"title": field.enum_type.full_name,
                "oneOf": [{"title": v.name, "const": v.number} for v in field.enum_type.values]}
    elif field.type in (F.TYPE_DOUBLE, F.TYPE_FLOAT):
        item = {"type": "number"}
    elif field.type == F.TYPE_BOOL:
        item = {"type": "boolean"}
    elif field.type == F.TYPE_STRING:
        item = {"type": "string"}
    elif field.type == F.TYPE_BYTES:
        item = {"type": "string", "contentEncoding": "base64"}
    else:  # the integer types
        item = {"type": "integer"}
        if field.type in (F.TYPE_UINT32, F.TYPE_UINT64, F.TYPE_FIXED32, F.TYPE_FIXED64):
            item["minimum"] = 0
    is_repeated = getattr(field, "is_repeated", None)
    repeated = is_repeated if isinstance(is_repeated, bool) else field.label == F.LABEL_REPEATED
    return {"type": "array", "items": item} if repeated else item


def _message_schema(descriptor) -> dict:
    return {"title": descriptor.full_name, "type": "object",
            "properties": {f.name: _field_schema(f) for f in descriptor.fields}, "additionalProperties": False}


def schemas_from_sdk() -> dict[str, dict]:
    """name -> JSON schema of every :data:`SCHEMA_NAMES` entry, from the installed foxglove-sdk."""
    out = {}
    for name in SCHEMA_NAMES:
        schema = _message_schema(_sdk_descriptor(name))
        schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
        out[name] = schema
    return out


if __name__ == "__main__":
    SCHEMA_FILE.write_text(json.dumps(schemas_from_sdk(), indent=1) + "\n")
    print(f"wrote {SCHEMA_FILE}")
