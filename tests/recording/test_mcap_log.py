import dataclasses
import json
import math
from collections import defaultdict

import pytest
from mcap.reader import make_reader

from cnnav.bench.mcap import synthetic_records
from cnnav.errors import CnnavError
from cnnav.model.controller import Decision
from cnnav.quantities import flat_quantities, quantity
from cnnav.recording import scene
from cnnav.recording.mcap_log import McapRecorder, encode_metrics, metrics_message, time_ns
from cnnav.recording.schemas import (
    frame_transform_schema,
    metric_quantities,
    metrics_schema,
    scene_update_schema,
)
from cnnav.records import StepRecord


# --------------------------------------------------------------------------- helpers
def read_all(path):
    """{topic: [(log_time, publish_time, decoded JSON)]}, schemas by topic, the reader's summary."""
    msgs = defaultdict(list)
    schemas = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, m in reader.iter_messages():
            msgs[channel.topic].append((m.log_time, m.publish_time, json.loads(m.data)))
            schemas[channel.topic] = (schema.name, schema.encoding, json.loads(schema.data))
            assert channel.message_encoding == "json"
        summary = reader.get_summary()
        attachments = list(reader.iter_attachments())
        metadata = list(reader.iter_metadata())
    return msgs, schemas, summary, attachments, metadata


_TYPES = {
    "object": dict,
    "array": list,
    "string": str,
    "boolean": bool,
    "integer": int,
    "number": (int, float),
}


def validate(value, schema, path="$"):
    """A small validator for the JSON Schema subset the log's schemas use."""
    if "oneOf" in schema:
        consts = [alt["const"] for alt in schema["oneOf"]]
        assert value in consts, f"{path}: {value!r} not one of {consts}"
        return
    kind = schema["type"]
    assert isinstance(value, _TYPES[kind]), f"{path}: {value!r} is not {kind}"
    if kind in ("integer", "number"):
        assert not isinstance(value, bool), f"{path}: bool is not {kind}"
        assert math.isfinite(value), path
        if "minimum" in schema:
            assert value >= schema["minimum"], path
        if "maximum" in schema:
            assert value <= schema["maximum"], path
    if kind == "object":
        props = schema["properties"]
        for key in schema.get("required", ()):
            assert key in value, f"{path}: required {key!r} missing"
        if schema.get("additionalProperties") is False:
            extra = set(value) - set(props)
            assert not extra, f"{path}: unexpected {sorted(extra)}"
        for key, v in value.items():
            if key in props:
                validate(v, props[key], f"{path}.{key}")
    if kind == "array":
        for i, v in enumerate(value):
            validate(v, schema["items"], f"{path}[{i}]")


def foxglove_compatible(schema, path="$"):
    """Foxglove's JSON Schema converter: objects with properties; each property one type (no
    lists, no null) or a oneOf of numeric consts; arrays with typed items."""
    assert schema.get("type") == "object", f"{path}: not an object"
    assert isinstance(schema.get("properties"), dict), f"{path}: no properties"
    for name, prop in schema["properties"].items():
        where = f"{path}.{name}"
        if "oneOf" in prop:
            assert all(isinstance(a.get("const"), int) for a in prop["oneOf"]), where
            continue
        kind = prop.get("type")
        assert kind in ("boolean", "string", "number", "integer", "object", "array"), (where, kind)
        if kind == "object":
            foxglove_compatible(prop, where)
        if kind == "array":
            item = prop["items"]
            assert item.get("type") in ("boolean", "string", "number", "integer", "object"), where
            if item["type"] == "object":
                foxglove_compatible(item, where + "[]")


def yaw_deg(q):
    return math.degrees(2 * math.atan2(q["z"], q["w"]))


def wrap(a):
    return (a + 180) % 360 - 180


# --------------------------------------------------------------------------- round trip
N = 250


@pytest.fixture
def log(write_log):
    return write_log(N, flush_records=60)


def test_message_counts_per_topic(log):
    path, recs = log
    msgs, schemas, summary, _, _ = read_all(path)
    # /targets: at t=0, then whenever the active target changes or a target is found
    active, expected_targets = None, 1
    for r in [recs[0].before] + [r.after for r in recs]:
        if r.targets_found or r.active_target != active:
            expected_targets += 1
        active = r.active_target
    counts = {t: len(v) for t, v in msgs.items()}
    assert counts == {
        "/arena": 1,
        "/robot": 1,
        "/targets": expected_targets,
        "/tf": N + 1,  # the start pose, then every action
        "/sonar": N + 1,
        "/metrics": N,
    }
    assert summary.statistics.message_count == sum(counts.values())
    assert summary.statistics.chunk_count >= N // 60  # flushed every 60 actions
    assert schemas["/tf"][:2] == ("foxglove.FrameTransform", "jsonschema")
    for topic in ("/arena", "/robot", "/targets", "/sonar"):
        assert schemas[topic][:2] == ("foxglove.SceneUpdate", "jsonschema")
    assert schemas["/metrics"][:2] == ("cnnav.Metrics", "jsonschema")


def test_log_times_are_simulated_time(log):
    path, recs = log
    msgs, *_ = read_all(path)
    want = [round(r.after.time_s * 1e9) for r in recs]
    assert [lt for lt, _, _ in msgs["/metrics"]] == want
    assert [pt for _, pt, _ in msgs["/metrics"]] == want
    assert [lt for lt, _, _ in msgs["/tf"]] == [round(recs[0].before.time_s * 1e9)] + want
    assert msgs["/arena"][0][0] == 0 and msgs["/robot"][0][0] == 0
    # the message timestamps agree with the log times
    for lt, _, m in msgs["/tf"]:
        assert m["timestamp"]["sec"] * 1_000_000_000 + m["timestamp"]["nsec"] == lt
    assert max(lt for lt, _, _ in msgs["/metrics"]) == want[-1] < 10**15  # not epoch ns


def test_metrics_validate_against_declared_schema_and_match_records(log):
    path, recs = log
    msgs, schemas, *_ = read_all(path)
    schema = schemas["/metrics"][2]
    assert schema == metrics_schema()
    found_total = 0
    for (_, _, m), r in zip(msgs["/metrics"], recs, strict=True):
        validate(m, schema)
        found_total += len(r.after.targets_found)
        d, o = r.decision, r.outcome
        assert m["step"] == r.step and m["rf"] == o.reward.rf and m["sigma"] == d.sigma
        assert m["drf"] == o.drf and m["a_f"] == d.action.rotation_deg and m["code"] == d.code
        assert m["forward_m"] == d.action.forward_m and m["time_s"] == r.after.time_s
        assert (m["k_o"], m["k_a"], m["k_p"]) == d.k
        assert (m["g_o"], m["g_a"], m["g_p"]) == d.noise
        assert (m["a_o"], m["a_a"], m["a_p"]) == d.rotations
        assert (m["x"], m["y"], m["theta_deg"]) == dataclasses.astuple(r.after.pose)
        assert m["stim_T"] == d.stimuli[3] and m["sn_P"] == d.sn[5]
        assert m["collision"] == r.after.collided
        assert m["contact_event"] == r.after.new_contact
        assert m["targets_found"] == list(r.after.targets_found)
        assert m["n_found"] == len(r.after.targets_found)
        assert m["found_total"] == found_total
        assert m.get("afferent") == o.afferent  # left out when None
        assert ("afferent" in m) == (o.afferent is not None)


def test_metrics_validate_with_jsonschema_library(log):
    jsonschema = pytest.importorskip("jsonschema")
    path, _ = log
    msgs, schemas, *_ = read_all(path)
    for topic in ("/metrics", "/tf", "/sonar", "/targets", "/arena", "/robot"):
        validator = jsonschema.Draft202012Validator(schemas[topic][2])
        for _, _, m in msgs[topic][:20]:
            validator.validate(m)


def test_frame_transforms_match_the_poses(log):
    path, recs = log
    msgs, schemas, *_ = read_all(path)
    poses = [recs[0].before.pose] + [r.after.pose for r in recs]
    for (_, _, tf), p in zip(msgs["/tf"], poses, strict=True):
        validate(tf, schemas["/tf"][2])
        assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("world", "base_link")
        assert tf["translation"] == {"x": p.x, "y": p.y, "z": 0.0}
        q = tf["rotation"]
        assert q["x"] == 0 and q["y"] == 0
        assert math.hypot(q["z"], q["w"]) == pytest.approx(1.0)
        assert wrap(yaw_deg(q) - p.theta_deg) == pytest.approx(0.0, abs=1e-9)


def test_sonar_beams_have_the_measured_ranges(log, config):
    path, recs = log
    msgs, schemas, *_ = read_all(path)
    ring = config.robot.sonar.ring
    readings = [recs[0].before] + [r.after for r in recs]
    for (_, _, su), reading in zip(msgs["/sonar"], readings, strict=True):
        validate(su, schemas["/sonar"][2])
        (ent,) = su["entities"]
        assert ent["frame_id"] == "base_link" and ent["frame_locked"]
        (beams,) = ent["lines"]
        assert beams["type"] == 2  # LINE_LIST
        pts = beams["points"]
        assert len(pts) == 2 * len(ring) == len(beams["colors"])
        for i, s in enumerate(ring):
            a, b = pts[2 * i], pts[2 * i + 1]
            assert (a["x"], a["y"]) == pytest.approx((s.x_mm / 1000, s.y_mm / 1000))
            assert math.hypot(b["x"] - a["x"], b["y"] - a["y"]) == pytest.approx(reading.sonar[i])
            bearing = math.degrees(math.atan2(b["y"] - a["y"], b["x"] - a["x"]))
            assert wrap(bearing - s.heading_deg) == pytest.approx(0.0, abs=1e-9)


def test_static_scene_arena_and_robot(log, arena, config):
    path, _ = log
    msgs, schemas, *_ = read_all(path)
    ((_, _, su),) = msgs["/arena"]
    validate(su, schemas["/arena"][2])
    ents = {e["id"]: e for e in su["entities"]}
    expected = {"floor", "walls", "obstacles", "target_areas", "starts"}
    assert set(ents) == expected | ({"labels"} if getattr(arena, "labels", ()) else set())
    assert all(e["frame_id"] == "world" for e in ents.values())
    caps = arena.wall_capsules()
    assert len(ents["walls"]["cubes"]) == len(caps) and len(ents["walls"]["cylinders"]) == 2 * len(
        caps
    )
    for cube, ((ax, ay), (bx, by), r) in zip(ents["walls"]["cubes"], caps, strict=True):
        assert cube["size"]["x"] == pytest.approx(math.hypot(bx - ax, by - ay))
        assert cube["size"]["y"] == pytest.approx(2 * r)
    n_obs = sum(len(ents["obstacles"][k]) for k in ("cubes", "cylinders", "triangles"))
    assert n_obs == len(arena.obstacles)
    labels = sorted(t["text"] for t in ents["target_areas"]["texts"])
    assert labels == sorted(str(t.id) for t in arena.targets)
    assert len(ents["starts"]["arrows"]) == len(arena.starts)
    ((_, _, rb),) = msgs["/robot"]
    (robot,) = rb["entities"]
    assert robot["frame_id"] == "base_link" and robot["frame_locked"]
    outline = robot["lines"][0]["points"]
    assert [(p["x"], p["y"]) for p in outline] == [tuple(p) for p in config.robot.body]


def test_targets_highlight_active_and_grey_found(log):
    path, recs = log
    msgs, *_ = read_all(path)
    _, _, last = msgs["/targets"][-1]
    by_id = {e["id"]: e for e in last["entities"]}
    active = recs[-1].after.active_target
    found = {t for r in recs for t in r.after.targets_found}
    for tid_key, e in by_id.items():
        tid = int(tid_key.split("/")[1])
        rgba = tuple(e["spheres"][0]["color"].values())
        if tid == active:
            assert rgba == scene.ACTIVE and "active" in e["texts"][0]["text"]
        elif tid in found:
            assert rgba == scene.FOUND and "found" in e["texts"][0]["text"]
        else:
            assert rgba == scene.PENDING
        assert e["texts"][0]["text"].startswith(str(tid))


def test_moving_target_is_resent_when_it_moves(write_log, config, arena):
    recs = synthetic_records(config, arena, 30, seed=1)
    moved = []
    for i, r in enumerate(recs):
        xy = (1.0 + 0.1 * (i + 1), 1.0)
        moved.append(dataclasses.replace(
            r, after=dataclasses.replace(r.after, target_xy=xy, targets_found=(), active_target=1),
            before=dataclasses.replace(r.before, target_xy=(1.0, 1.0), active_target=1),
        ))  # fmt: skip
    path, _ = write_log(0, records=moved)
    msgs, *_ = read_all(path)
    assert len(msgs["/targets"]) == 2 + 30  # t=0, the start, then every action
    _, _, last = msgs["/targets"][-1]
    (ent,) = [e for e in last["entities"] if e["id"] == "target/1"]
    pos = ent["spheres"][0]["pose"]["position"]
    assert (pos["x"], pos["y"]) == pytest.approx((1.0 + 0.1 * 30, 1.0))


def test_config_attachment_and_metadata(log, config, arena):
    path, _ = log
    _, _, summary, attachments, metadata = read_all(path)
    by_name = {a.name: a for a in attachments}
    assert by_name["config.yaml"].media_type == "application/yaml"
    assert by_name["config.yaml"].data.decode() == config.to_yaml()
    assert by_name["config.yaml"].log_time == 0
    assert "arena.yaml" in by_name
    (meta,) = [m for m in metadata if m.name == "cnnav"]
    assert meta.metadata["seed"] == "7"
    assert meta.metadata["config_digest"] == config.digest()
    assert meta.metadata["arena"] == arena.name
    assert meta.metadata["phase"] == "learn" and meta.metadata["run"] == "t1"
    from cnnav import __version__

    assert meta.metadata["cnnav_version"] == __version__


# --------------------------------------------------------------------------- schemas
@pytest.mark.parametrize("make", [scene_update_schema, frame_transform_schema, metrics_schema])
def test_schemas_fit_foxglove_json_schema_support(make):
    schema = make()
    foxglove_compatible(schema)
    json.dumps(schema)  # serialisable


def test_metric_keys_and_schema_agree(config, arena):
    (rec,) = synthetic_records(config, arena, 1)
    msg = metrics_message(rec, 0)
    schema = metrics_schema()
    names = {q.key for q in metric_quantities()}
    assert set(schema["properties"]) == names
    always = {q.key for q in metric_quantities() if not q.optional}
    assert set(schema["required"]) == always
    assert always <= set(msg) <= names


#: the /metrics keys Foxglove layouts and the tests read (the keys before the StepRecord was
#: derived from its dataclasses, plus forward_m, the commanded forward move, and contact_event,
#: a contact that began during the action)
METRIC_KEYS = {
    "step", "time_s", "phase", *(f"stim_{s}" for s in "FLRTOP"), *(f"sn_{s}" for s in "FLRTOP"),
    "code", "new_pattern", "settled", "settle_time", "k_o", "k_a", "k_p", "g_o", "g_a", "g_p",
    "sigma", "a_o", "a_a", "a_p", "a_f", "forward_m", "rf", "rf_o", "rf_a", "rf_p", "r_f", "r_l",
    "r_r", "drf", "efferent", "afferent", "n_patterns", "collision", "contact_event",
    "targets_found", "n_found",
    "found_total", "done", "x", "y", "theta_deg", "turned_deg", "moved_m", "d_front", "d_left",
    "d_right", "target_detected", "target_phase_deg", "target_distance_m", "target_bearing_deg",
    "active_target", "bumpers", "reflex", "reverse_m", "action_phase", "action_phase_noise",
    "task_reward",
}  # fmt: skip
OPTIONAL_KEYS = {
    "afferent",
    "task_reward",
    "target_phase_deg",
    "target_distance_m",
    "target_bearing_deg",
    "active_target",
}


def test_metric_keys_are_stable():
    schema = metrics_schema()
    assert set(schema["properties"]) == METRIC_KEYS
    assert set(schema["required"]) == METRIC_KEYS - OPTIONAL_KEYS
    props = schema["properties"]
    assert props["a_f"]["description"] == "final rotation A_F commanded [deg]"
    assert props["stim_T"]["description"] == "scaled stimulus T in [-1, 1]"
    assert props["k_a"] == {"type": "number", "description": "weight k_a used [dimensionless]"}
    assert props["code"]["type"] == "integer" and props["efferent"]["type"] == "boolean"
    assert props["contact_event"] == {
        "type": "boolean",
        "description": "a contact began during the action (a contact event, the paper's "
        "collision)",
    }
    assert props["afferent"]["type"] == "string" and props["phase"]["type"] == "string"
    assert props["targets_found"] == {
        "type": "array",
        "items": {"type": "integer"},
        "description": "numbers of the targets found during the action",
    }


# a logged quantity added on its owning dataclass: one field, no other edit
@dataclasses.dataclass(frozen=True, slots=True)
class WindyDecision(Decision):
    gust: tuple[float, float] = quantity(
        "gust along {item}", "m/s", key="gust_{item}", items=("x", "y")
    )
    wind_dir_deg: float | None = quantity("wind direction; absent in calm air", "deg")


@dataclasses.dataclass(frozen=True, slots=True)
class WindyRecord(StepRecord):
    decision: WindyDecision = quantity("the decision, with wind")
    temperature: float = quantity("air temperature", "degC")


def windy(rec, direction):
    d = WindyDecision(
        **{f.name: getattr(rec.decision, f.name) for f in dataclasses.fields(Decision)},
        gust=(0.5, -1.5),
        wind_dir_deg=direction,
    )
    return WindyRecord(
        **{
            f.name: getattr(rec, f.name)
            for f in dataclasses.fields(StepRecord)
            if f.name != "decision"
        },
        decision=d,
        temperature=21.5,
    )


def test_a_new_field_with_metadata_appears_in_schema_and_message(config, arena):
    (rec,) = synthetic_records(config, arena, 1)
    schema = metrics_schema(WindyRecord)
    props = schema["properties"]
    assert props["gust_x"] == {"type": "number", "description": "gust along x [m/s]"}
    assert props["gust_y"] == {"type": "number", "description": "gust along y [m/s]"}
    assert props["wind_dir_deg"]["description"] == "wind direction; absent in calm air [deg]"
    assert props["temperature"] == {"type": "number", "description": "air temperature [degC]"}
    assert {"gust_x", "gust_y", "temperature"} <= set(schema["required"])
    assert "wind_dir_deg" not in schema["required"]
    assert set(props) == METRIC_KEYS | {"gust_x", "gust_y", "wind_dir_deg", "temperature"}
    foxglove_compatible(schema)
    msg = json.loads(encode_metrics(metrics_message(windy(rec, 270.0), 3)))
    validate(msg, schema)
    assert (msg["gust_x"], msg["gust_y"], msg["wind_dir_deg"]) == (0.5, -1.5, 270.0)
    assert msg["temperature"] == 21.5 and msg["found_total"] == 3
    calm = json.loads(encode_metrics(metrics_message(windy(rec, None), 0)))
    validate(calm, schema)
    assert "wind_dir_deg" not in calm and calm["gust_y"] == -1.5
    # the plain record's message has none of them
    assert not {"gust_x", "temperature"} & set(metrics_message(rec, 0))


def test_a_field_without_metadata_is_refused():
    @dataclasses.dataclass(frozen=True)
    class Bare:
        step: int = quantity("action index")
        forgotten: float = 0.0

    with pytest.raises(TypeError, match="forgotten"):
        flat_quantities(Bare)


def test_two_fields_with_one_key_are_refused():
    @dataclasses.dataclass(frozen=True)
    class Twice(StepRecord):
        again: float = quantity("a second rf", key="rf")

    with pytest.raises(TypeError, match="rf"):
        metrics_schema(Twice)


def test_non_finite_and_none_values_are_left_out(config, arena):
    (rec,) = synthetic_records(config, arena, 1)
    o = rec.outcome
    bad = dataclasses.replace(
        rec,
        outcome=dataclasses.replace(
            o,
            reward=dataclasses.replace(o.reward, rf=float("nan")),
            drf=float("inf"),
            afferent=None,
        ),
    )
    msg = json.loads(encode_metrics(metrics_message(bad, 0)))
    assert "rf" not in msg and "drf" not in msg and "afferent" not in msg
    assert msg["sigma"] == rec.decision.sigma
    ok = json.loads(
        encode_metrics(
            metrics_message(
                dataclasses.replace(rec, outcome=dataclasses.replace(o, afferent="F")), 0
            )
        )
    )
    assert ok["afferent"] == "F" and ok["rf"] == o.reward.rf


def test_numpy_scalars_serialise(config, arena):
    np = pytest.importorskip("numpy")
    (rec,) = synthetic_records(config, arena, 1)
    o, d = rec.outcome, rec.decision
    rec = dataclasses.replace(
        rec,
        outcome=dataclasses.replace(o, reward=dataclasses.replace(o.reward, rf=np.float64(0.25))),
        decision=dataclasses.replace(d, sigma=np.float32(0.5), code=np.int64(9)),
    )
    msg = json.loads(encode_metrics(metrics_message(rec, 0)))
    assert (msg["rf"], msg["sigma"], msg["code"]) == (0.25, 0.5, 9)


def test_time_ns():
    assert time_ns(0.0) == 0 and time_ns(1.5) == 1_500_000_000 and time_ns(-1e-12) == 0
    assert time_ns(0.7 * 3) == 2_100_000_000


# --------------------------------------------------------------------------- lifecycle
def test_close_is_idempotent_and_record_after_close_fails(tmp_path, config, arena):
    recs = synthetic_records(config, arena, 3)
    rec = McapRecorder(tmp_path / "a.mcap", config, arena, {})
    rec.record(recs[0])
    rec.close()
    rec.close()
    assert rec.closed
    with pytest.raises(RuntimeError):
        rec.record(recs[1])
    with open(tmp_path / "a.mcap", "rb") as fh:
        # static scene 3, start (tf, sonar, targets) 3, the action (tf, sonar, metrics) 3
        assert make_reader(fh).get_summary().statistics.message_count == 9


def test_existing_file_is_not_overwritten(tmp_path, config, arena):
    path = tmp_path / "a.mcap"
    path.write_bytes(b"keep")
    with pytest.raises(CnnavError, match="already exists"):
        McapRecorder(path, config, arena, {})
    assert path.read_bytes() == b"keep"


def test_bad_compression_is_refused_without_creating_a_file(tmp_path, config, arena):
    with pytest.raises(ValueError):
        McapRecorder(tmp_path / "a.mcap", config, arena, {}, compression="gzip")
    assert not (tmp_path / "a.mcap").exists()


def test_log_without_actions_is_valid(write_log):
    path, _ = write_log(0, records=[])
    msgs, _, summary, _, _ = read_all(path)
    assert {t: len(v) for t, v in msgs.items()} == {"/arena": 1, "/robot": 1, "/targets": 1}
    assert summary.statistics.message_end_time == 0


# --------------------------------------------------------------------------- /sonar template
def _sonar_as_written(beams: scene.SonarBeams, t_ns, ranges) -> dict:
    """SonarBeams.update as written before the template: one dict per message."""
    pts = []
    for start, (x, y, c, s), r in zip(beams._starts, beams._geom, ranges, strict=True):
        pts.append(start)
        pts.append({"x": x + c * r, "y": y + s * r, "z": scene.SONAR_Z_M})
    line = {
        "type": 2,
        "pose": scene.IDENTITY,
        "thickness": 0.015,
        "scale_invariant": False,
        "points": pts,
        "color": scene.color(scene.SONAR_UNUSED),
        "colors": beams._colors,
        "indices": [],
    }
    return scene.scene_update(
        [scene.entity("sonar", scene.BASE, t_ns, frame_locked=True, lines=[line])]
    )


def test_sonar_template_gives_the_bytes_of_the_dict(config):
    import numpy as np

    from cnnav.recording.mcap_log import JsonTemplate, _dumps

    beams = scene.SonarBeams(config.robot)
    tmpl = JsonTemplate(beams.message_from, beams.n_values)
    rng = np.random.default_rng(3)
    n = len(config.robot.sonar.ring)
    cases = [rng.uniform(0.0, 5.0, n).tolist() for _ in range(200)]
    cases += [
        list(rng.uniform(0.0, 5.0, n)),  # numpy scalars
        [0.0] * n,
        [1e-300] * n,
        [1e300] * n,
        [float("nan")] + [1.0] * (n - 1),
        [float("inf")] + [2] * (n - 1),
    ]
    times = [0, 1, 999_999_999, 1_000_000_000, 12_345_678_901_234, 2**62]
    for k, ranges in enumerate(cases):
        t = times[k % len(times)]
        want = _dumps(_sonar_as_written(beams, t, ranges))
        assert tmpl.encode(beams.values(t, ranges)) == want
        assert _dumps(beams.update(t, ranges)) == want
    with pytest.raises(ValueError):
        tmpl.encode([1.0] * 3)


def test_template_handles_values_out_of_order_and_refuses_missing_ones():
    from cnnav.recording.mcap_log import JsonTemplate, _dumps

    def build(a, b, c):
        return {"c": c, "nested": {"a": a}, "list": [b, 1.5, "x"]}

    tmpl = JsonTemplate(build, 3)
    for vals in ([1, 2.5, -3e-7], [True, 0, 1e20], [0.1, 0.2, 0.30000000000000004]):
        assert tmpl.encode(vals) == _dumps(build(*vals))
    with pytest.raises(ValueError, match="placed 2 of its 3"):
        JsonTemplate(lambda a, b, c: {"a": a, "b": b}, 3)


def test_fast_message_adder_writes_the_bytes_of_add_message(write_log, config, arena):
    """MessageAdder reaches into mcap's writer: the file must be the one Writer.add_message
    writes, chunk for chunk (flushes by count only, so both files chunk alike); a moving target
    adds /targets messages between the per-action ones."""
    from cnnav.bench.mcap import bench_arena

    recs = synthetic_records(config, arena, 700, seed=5)
    kw = {"flush_interval_s": 1e9, "flush_records": 130}
    fast, _ = write_log(0, "fast.mcap", records=recs, fast=True, **kw)
    slow, _ = write_log(0, "slow.mcap", records=recs, fast=False, **kw)
    assert fast.read_bytes() == slow.read_bytes()
    with McapRecorder(fast.with_name("probe.mcap"), config, bench_arena()) as rec:
        assert type(rec._add).__name__ == "MessageAdder"  # the fast path is in use
    msgs, _, summary, _, _ = read_all(fast)
    assert summary.statistics.message_count == sum(len(v) for v in msgs.values())
    # the static scene, then a chunk per 130 actions
    assert len(msgs["/metrics"]) == 700 and summary.statistics.chunk_count == 1 + 6
