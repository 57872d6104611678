"""JSON Schemas of the MCAP log's channels: Foxglove's ``FrameTransform`` / ``SceneUpdate`` and
cnnav's per-action ``Metrics``.

Foxglove recognises its well-known types by the schema *name* (``foxglove.SceneUpdate``, ...)
and reads JSON messages against the schema *text*: it turns the schema into message
definitions for panels and message paths. Its converter accepts a subset of JSON Schema, which
every schema here keeps to:

- every object has ``"type": "object"`` and ``properties``;
- every property has exactly one ``type`` among boolean, string, number, integer, object,
  array (never a list of types, never ``"null"``), or is an enum written as ``oneOf`` of
  numeric ``const`` alternatives; arrays have typed ``items``.

So a value that may be missing (a target bearing when no target is active) is an optional
property left out of the message, not ``null``. The ``cnnav.Metrics`` schema is derived from
the fields of :class:`~cnnav.records.StepRecord` (their JSON type from the annotation, ``X |
None`` optional, the description and unit from the field's metadata). The Foxglove types are written out here field
by field, as the Foxglove message reference describes them, with every field the 3D panel
reads; the schemas are also valid JSON Schema (draft 2020-12), so a standard validator checks
the messages against them.
"""

from __future__ import annotations

from typing import Any

from cnnav.quantities import FlatQuantity, flat_quantities
from cnnav.records import StepRecord

DRAFT = "https://json-schema.org/draft/2020-12/schema"

Schema = dict[str, Any]


# --------------------------------------------------------------------------- helpers
def _t(kind: str, description: str, **extra) -> Schema:
    return {"type": kind, "description": description, **extra}


def _obj(title: str, description: str, props: dict[str, Schema], required=None) -> Schema:
    return {
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": list(props) if required is None else list(required),
    }


def _arr(items: Schema, description: str) -> Schema:
    return {"type": "array", "items": items, "description": description}


def _enum(title: str, description: str, values: dict[str, int]) -> Schema:
    return {
        "title": title,
        "description": description,
        "oneOf": [{"title": k, "const": v} for k, v in values.items()],
    }


def _time(description: str) -> Schema:
    return {
        "title": "time",
        "description": description,
        "type": "object",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "required": ["sec", "nsec"],
    }


def _duration(description: str) -> Schema:
    return {
        "title": "duration",
        "description": description,
        "type": "object",
        "properties": {
            "sec": {"type": "integer"},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "required": ["sec", "nsec"],
    }


def _xyz(title: str, description: str, what: str) -> Schema:
    return _obj(title, description, {k: _t("number", f"{k} {what}") for k in "xyz"})


def _vector3(description: str) -> Schema:
    return _xyz("foxglove.Vector3", description, "coordinate length")


def _point3() -> Schema:
    return _xyz("foxglove.Point3", "A point in 3D space", "coordinate position")


def _quaternion(description: str) -> Schema:
    return _obj("foxglove.Quaternion", description, {k: _t("number", f"{k} value") for k in "xyzw"})


def _pose(description: str) -> Schema:
    return _obj(
        "foxglove.Pose",
        description,
        {"position": _vector3("Position"), "orientation": _quaternion("Orientation")},
    )


def _color(description: str) -> Schema:
    names = {"r": "Red", "g": "Green", "b": "Blue", "a": "Alpha"}
    return _obj(
        "foxglove.Color",
        description,
        {k: _t("number", f"{v} value between 0 and 1") for k, v in names.items()},
    )


def _indices() -> Schema:
    return _arr(
        {"type": "integer", "minimum": 0},
        "Indices into points and colors; empty: every point in order",
    )


# --------------------------------------------------------------------------- Foxglove types
def _primitives() -> dict[str, Schema]:
    """The primitive arrays of a ``foxglove.SceneEntity``."""
    arrow = _obj(
        "foxglove.ArrowPrimitive",
        "An arrow",
        {
            "pose": _pose("Tail position and orientation; identity points along +x"),
            "shaft_length": _t("number", "Length of the shaft"),
            "shaft_diameter": _t("number", "Diameter of the shaft"),
            "head_length": _t("number", "Length of the head"),
            "head_diameter": _t("number", "Diameter of the head"),
            "color": _color("Color of the arrow"),
        },
    )
    cube = _obj(
        "foxglove.CubePrimitive",
        "A cube or rectangular prism",
        {
            "pose": _pose("Centre and orientation of the cube"),
            "size": _vector3("Size along each axis"),
            "color": _color("Color of the cube"),
        },
    )
    sphere = _obj(
        "foxglove.SpherePrimitive",
        "A sphere or ellipsoid",
        {
            "pose": _pose("Centre and orientation of the sphere"),
            "size": _vector3("Size (diameter) along each axis"),
            "color": _color("Color of the sphere"),
        },
    )
    cylinder = _obj(
        "foxglove.CylinderPrimitive",
        "A cylinder, elliptic cylinder or truncated cone",
        {
            "pose": _pose("Centre and orientation; the flat faces are perpendicular to z"),
            "size": _vector3("Size of the bounding box"),
            "bottom_scale": _t("number", "0-1, bottom face diameter / bounding box"),
            "top_scale": _t("number", "0-1, top face diameter / bounding box"),
            "color": _color("Color of the cylinder"),
        },
    )
    line = _obj(
        "foxglove.LinePrimitive",
        "Points connected by lines",
        {
            "type": _enum(
                "foxglove.LineType",
                "How the points are joined",
                {"LINE_STRIP": 0, "LINE_LOOP": 1, "LINE_LIST": 2},
            ),
            "pose": _pose("Origin of the points"),
            "thickness": _t("number", "Line thickness"),
            "scale_invariant": _t("boolean", "thickness in screen pixels (true) or metres"),
            "points": _arr(_point3(), "Points along the line"),
            "color": _color("Colour of the whole line (if colors is empty)"),
            "colors": _arr(_color("A colour"), "Per-point colours, or empty"),
            "indices": _indices(),
        },
    )
    triangles = _obj(
        "foxglove.TriangleListPrimitive",
        "A set of triangles",
        {
            "pose": _pose("Origin of the triangles"),
            "points": _arr(_point3(), "Vertices, taken in triples"),
            "color": _color("Colour of the whole shape (if colors is empty)"),
            "colors": _arr(_color("A colour"), "Per-vertex colours, or empty"),
            "indices": _indices(),
        },
    )
    text = _obj(
        "foxglove.TextPrimitive",
        "A text label",
        {
            "pose": _pose("Centre of the text box"),
            "billboard": _t("boolean", "Always face the camera"),
            "font_size": _t("number", "Height of one line of text"),
            "scale_invariant": _t("boolean", "font_size in screen pixels (true) or metres"),
            "color": _color("Colour of the text"),
            "text": _t("string", "Text"),
        },
    )
    model = _obj(
        "foxglove.ModelPrimitive",
        "A 3D model from a URL or embedded data",
        {
            "pose": _pose("Origin of the model"),
            "scale": _vector3("Scale factor along each axis"),
            "color": _color("Colour, if override_color"),
            "override_color": _t("boolean", "Use color instead of the model's colours"),
            "url": _t("string", "URL of the model"),
            "media_type": _t("string", "Media type of data"),
            "data": _t("string", "Embedded model", contentEncoding="base64"),
        },
    )
    return {
        "arrows": _arr(arrow, "Arrow primitives"),
        "cubes": _arr(cube, "Cube primitives"),
        "spheres": _arr(sphere, "Sphere primitives"),
        "cylinders": _arr(cylinder, "Cylinder primitives"),
        "lines": _arr(line, "Line primitives"),
        "triangles": _arr(triangles, "Triangle list primitives"),
        "texts": _arr(text, "Text primitives"),
        "models": _arr(model, "Model primitives"),
    }


PRIMITIVE_KINDS = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")  # fmt: skip


def scene_update_schema() -> Schema:
    """``foxglove.SceneUpdate``: entities to add or replace, and deletions."""
    kv = _obj(
        "foxglove.KeyValuePair",
        "A key with its value",
        {"key": _t("string", "Key"), "value": _t("string", "Value")},
    )
    entity = _obj(
        "foxglove.SceneEntity",
        "A visual element of a 3D scene, made of primitives sharing one frame",
        {
            "timestamp": _time("Timestamp of the entity"),
            "frame_id": _t("string", "Frame of reference"),
            "id": _t("string", "Identifier; replaces an earlier entity with the same id"),
            "lifetime": _duration("Removed after this long; zero: until replaced"),
            "frame_locked": _t("boolean", "Follow frame_id as it moves (true)"),
            "metadata": _arr(kv, "Additional metadata"),
            **_primitives(),
        },
    )
    deletion = _obj(
        "foxglove.SceneEntityDeletion",
        "Command to remove entities",
        {
            "timestamp": _time("Only entities earlier than this are deleted"),
            "type": _enum(
                "foxglove.SceneEntityDeletionType",
                "What to delete",
                {"MATCHING_ID": 0, "ALL": 1},
            ),
            "id": _t("string", "Identifier to match if type is MATCHING_ID"),
        },
    )
    out = _obj(
        "foxglove.SceneUpdate",
        "An update to the entities of a 3D scene",
        {
            "deletions": _arr(deletion, "Entities to delete"),
            "entities": _arr(entity, "Entities to add or replace"),
        },
    )
    return {"$schema": DRAFT, **out}


def frame_transform_schema() -> Schema:
    """``foxglove.FrameTransform``: pose of a child frame in its parent frame."""
    out = _obj(
        "foxglove.FrameTransform",
        "A transform between two reference frames",
        {
            "timestamp": _time("Timestamp of the transform"),
            "parent_frame_id": _t("string", "Name of the parent frame"),
            "child_frame_id": _t("string", "Name of the child frame"),
            "translation": _vector3("Translation of the child origin in the parent frame"),
            "rotation": _quaternion("Rotation of the child frame"),
        },
    )
    return {"$schema": DRAFT, **out}


# --------------------------------------------------------------------------- cnnav metrics
#: /metrics keys the log adds to a record's flat view (counted by the recorder)
LOG_COUNTS: tuple[FlatQuantity, ...] = (
    FlatQuantity("n_found", "integer", "targets found during the action [count]", False, ()),
    FlatQuantity("found_total", "integer", "targets found since the log started [count]", False,
                 ()),
)


def metric_quantities(record: type = StepRecord) -> tuple[FlatQuantity, ...]:
    """The ``/metrics`` keys in message order: the flat view of ``record``, then
    :data:`LOG_COUNTS`. Two fields with one key are an error."""
    out = flat_quantities(record) + LOG_COUNTS
    keys = [q.key for q in out]
    if len(set(keys)) != len(keys):
        raise TypeError(f"{record.__name__}: /metrics keys used twice: "
                        f"{sorted({k for k in keys if keys.count(k) > 1})}")
    return out


def metrics_schema(record: type = StepRecord) -> Schema:
    """``cnnav.Metrics``: every scalar of one action (a StepRecord), flat, for the Plot panel;
    derived from the record's fields (:func:`cnnav.quantities.flat_quantities`)."""
    props: dict[str, Schema] = {}
    for q in metric_quantities(record):
        if q.kind == "array":
            props[q.key] = _arr({"type": q.item_kind}, q.description)
        else:
            props[q.key] = _t(q.kind, q.description)
    return {
        "$schema": DRAFT,
        "title": "cnnav.Metrics",
        "description": "One action of a cnnav learn or test phase",
        "type": "object",
        "properties": props,
        "required": [q.key for q in metric_quantities(record) if not q.optional],
        "additionalProperties": False,
    }
