#!/usr/bin/env python3
"""Independent peer of transport/ros2 (issue 18): ROS 2 CDR through rosbags and mcap-ros2-support.

Run with the venv of scripts/py_readers.sh (BUILD/pyenv/bin/python). Nothing here uses our C++ code;
the C++ tests (ros2_interop_test.cc) compare what this prints with what our types do.

  recordings DATASETS OUT   every message of ../shared/datasets/ros2_recordings: its raw bytes (read
                            with the `mcap` reader or rosbags' rosbag2 reader), its values decoded by
                            rosbags and (MCAP files) by mcap-ros2-support, and rosbags' re-encoding;
                            one JSON line per message in OUT/<recording>.jsonl, summary on stdout
  check MANIFEST OUT        for each entry {name, type, schema, [values], [cdr]}: rosbags' and
                            mcap-ros2-support's encodings of `values` (OUT/<name>.rosbags.cdr,
                            OUT/<name>.mcap_ros2.cdr), both readers' decodings of the file `cdr`, and
                            whether our ros2msg `schema` parses to the same definitions as rosbags'
                            ROS 2 Humble store; written to OUT/check.json

JSON form of a message (the same as ros2_json.h): fields in definition order, uint8[] sequences as
one lowercase hex string, other arrays as lists, nested messages as objects.
"""
import json
import sys
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype

TS = get_typestore(Stores.ROS2_HUMBLE)
FLOATS = {"float32", "float64"}
BYTES = {"uint8", "byte", "octet"}
NUMPY = {"bool": np.bool_, "int8": np.int8, "uint8": np.uint8, "byte": np.uint8, "char": np.uint8,
         "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
         "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64}


def base_to_json(value, t):
    if t == "string":
        return str(value)
    if t == "bool":
        return bool(value)
    if t in FLOATS:
        return float(value)
    return int(value)


def field_to_json(value, kind, detail):
    if kind == Nodetype.BASE:
        return base_to_json(value, detail[0])
    if kind == Nodetype.NAME:
        return to_json(value, detail)
    (sub_kind, sub_detail), _ = detail
    if kind == Nodetype.SEQUENCE and sub_kind == Nodetype.BASE and sub_detail[0] in BYTES:
        return bytes(bytearray(value)).hex()
    return [field_to_json(v, sub_kind, sub_detail) for v in value]


def to_json(msg, typename):
    """A decoded message (rosbags dataclass or mcap-ros2-support object) as JSON values."""
    _, fields = TS.fielddefs[typename]
    return {name: field_to_json(getattr(msg, name), kind, detail) for name, (kind, detail) in fields}


def field_from_json(value, kind, detail, for_mcap):
    if kind == Nodetype.BASE:
        return value
    if kind == Nodetype.NAME:
        return from_json(value, detail, for_mcap)
    (sub_kind, sub_detail), _ = detail
    if sub_kind == Nodetype.BASE:
        if kind == Nodetype.SEQUENCE and sub_detail[0] in BYTES:
            raw = bytes.fromhex(value)
            return raw if for_mcap else np.frombuffer(raw, dtype=np.uint8)
        if sub_detail[0] == "string" or for_mcap:
            return list(value)
        return np.array(value, dtype=NUMPY[sub_detail[0]])
    return [field_from_json(v, sub_kind, sub_detail, for_mcap) for v in value]


def from_json(values, typename, for_mcap=False):
    """JSON values -> a rosbags message (or, for_mcap, a dict for mcap-ros2-support's encoder)."""
    _, fields = TS.fielddefs[typename]
    kw = {name: field_from_json(values[name], kind, detail, for_mcap)
          for name, (kind, detail) in fields}
    return kw if for_mcap else TS.types[typename](**kw)


def mcap_ros2_codec(typename, schema_text):
    from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
    return generate_dynamic(typename, schema_text)[typename], serialize_dynamic(
        typename, schema_text)[typename]


def dump(obj):
    return json.dumps(obj, allow_nan=False, separators=(",", ":"))


def recordings(datasets, out):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader

    root = Path(datasets) / "ros2_recordings"
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"recordings": {}}
    for name in ["pct_d435_points_first5.mcap", "evo_nav2_turtlebot.mcap", "ait_images.bag"]:
        counts, agree, index = {}, 0, {}
        with open(out / (name + ".jsonl"), "w") as f:
            if name.endswith(".mcap"):
                with open(root / name, "rb") as stream:
                    reader = make_reader(stream, decoder_factories=[DecoderFactory()])
                    items = ((s.name, c.topic, m.data, d)
                             for s, c, m, d in reader.iter_decoded_messages())
                    for typename, topic, raw, decoded in items:
                        values = to_json(TS.deserialize_cdr(raw, typename), typename)
                        other = to_json(decoded, typename)
                        agree += other == values
                        write_line(f, name, topic, typename, raw, values, other == values, index)
                        counts[topic] = counts.get(topic, 0) + 1
            else:
                with Reader(root / name) as reader:
                    for conn, _, raw in reader.messages():
                        values = to_json(TS.deserialize_cdr(raw, conn.msgtype), conn.msgtype)
                        write_line(f, name, conn.topic, conn.msgtype, raw, values, None, index)
                        counts[conn.topic] = counts.get(conn.topic, 0) + 1
        summary["recordings"][name] = {"messages": counts, "mcap_ros2_agrees_with_rosbags": agree}
    print(dump(summary))


def write_line(f, recording, topic, typename, raw, values, agree, index):
    i = index.get(topic, 0)
    index[topic] = i + 1
    reenc = TS.serialize_cdr(TS.deserialize_cdr(raw, typename), typename)
    f.write(dump({"recording": recording, "topic": topic, "type": typename, "index": i,
                  "raw": bytes(raw).hex(), "rosbags_reencoded": bytes(reenc).hex(),
                  "values": values, "mcap_ros2_agrees": agree}) + "\n")


def schema_matches(typename, schema_text):
    """Our ros2msg text parses (rosbags) to the same field definitions as the Humble store."""
    parsed = get_types_from_msg(schema_text, typename)
    problems = []
    for name, (consts, fields) in parsed.items():
        want = TS.fielddefs.get(name)
        if want is None:
            problems.append(f"{name}: not in the ROS 2 Humble store")
        elif [(n, d) for n, d in fields] != [(n, d) for n, d in want[1]]:
            problems.append(f"{name}: fields {fields} != {want[1]}")
        elif sorted(consts) != sorted(want[0]):
            problems.append(f"{name}: constants {consts} != {want[0]}")
    return problems


def check(manifest, out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result = {}
    for entry in json.load(open(manifest)):
        name, typename = entry["name"], entry["type"]
        r = {}
        if "values" in entry:
            rb = TS.serialize_cdr(from_json(entry["values"], typename), typename)
            (out / (name + ".rosbags.cdr")).write_bytes(rb)
            r["rosbags_cdr"] = str(out / (name + ".rosbags.cdr"))
        decode, encode = mcap_ros2_codec(typename, entry["schema"])
        if "values" in entry:
            mc = encode(from_json(entry["values"], typename, for_mcap=True))
            (out / (name + ".mcap_ros2.cdr")).write_bytes(mc)
            r["mcap_ros2_cdr"] = str(out / (name + ".mcap_ros2.cdr"))
        if "cdr" in entry:
            ours = Path(entry["cdr"]).read_bytes()
            r["rosbags_values"] = to_json(TS.deserialize_cdr(ours, typename), typename)
            r["mcap_ros2_values"] = to_json(decode(ours), typename)
        r["schema_problems"] = schema_matches(typename, entry["schema"])
        result[name] = r
    (out / "check.json").write_text(dump(result))
    print(dump({"checked": len(result)}))


if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] not in ("recordings", "check"):
        sys.exit(__doc__)
    {"recordings": recordings, "check": check}[sys.argv[1]](sys.argv[2], sys.argv[3])
