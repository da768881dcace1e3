#!/usr/bin/env python3
"""An independent Foxglove WebSocket client (issue 18 part 5), written from the protocol
specification (github.com/foxglove/ws-protocol, docs/spec.md, subprotocol foxglove.websocket.v1) on
PyPI's `websockets`; the CDR payloads are decoded by mcap-ros2-support's dynamic decoder against the
ros2msg schema the server advertised (so the schema text is checked too).

Run by transport/foxglove/foxglove_interop_test.cc in the venv of scripts/py_readers.sh:

  foxglove_client.py PORT OUT.json

Steps (the C++ side publishes in between, watching the server's subscription count):
  1. connect offering foxglove.websocket.v1; read serverInfo and advertise;
  2. subscribe to /tp/scene/points (id 10), /tp/contact_wrench (id 11), /tp/status (id 12) and
     /tf_static (id 13, latched), and to channel 999999 (unknown: expects a status error);
  3. receive until 3 clouds, 3 wrenches, 3 statuses and 1 /tf_static arrived, decoding each;
  4. unsubscribe from the wrench (id 11); receive until a cloud with frame_id "sentinel" comes,
     counting any wrench that still arrives;
  5. close. Writes everything it saw as JSON to OUT.json; exit 0 unless the protocol broke.
"""
import json
import struct
import sys
import time

from mcap_ros2._dynamic import generate_dynamic
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.websocket.v1"
TIMEOUT_S = 20.0
WANT = {"/tp/scene/points": 3, "/tp/contact_wrench": 3, "/tp/status": 3, "/tf_static": 1}
SUB_IDS = {"/tp/scene/points": 10, "/tp/contact_wrench": 11, "/tp/status": 12, "/tf_static": 13}


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def decode(channel, decoders, payload):
    """The message's values as JSON-able data."""
    if channel["encoding"] == "json":
        return json.loads(payload.decode("utf-8"))
    msg = decoders[channel["id"]](payload)
    t = channel["schemaName"]
    if t == "sensor_msgs/msg/PointCloud2":
        fields = [(f.name, f.offset, f.datatype, f.count) for f in msg.fields]
        data = bytes(msg.data)
        points = [list(struct.unpack_from("<fffI", data, i * msg.point_step))
                  for i in range(msg.width * msg.height)]
        return {"frame_id": msg.header.frame_id, "stamp_ns": stamp_ns(msg.header),
                "width": msg.width, "height": msg.height, "point_step": msg.point_step,
                "fields": fields, "points": points}
    if t == "geometry_msgs/msg/WrenchStamped":
        f, q = msg.wrench.force, msg.wrench.torque
        return {"frame_id": msg.header.frame_id, "stamp_ns": stamp_ns(msg.header),
                "force": [f.x, f.y, f.z], "torque": [q.x, q.y, q.z]}
    if t == "tf2_msgs/msg/TFMessage":
        return {"transforms": [{
            "parent": tr.header.frame_id, "child": tr.child_frame_id,
            "stamp_ns": stamp_ns(tr.header),
            "t": [tr.transform.translation.x, tr.transform.translation.y,
                  tr.transform.translation.z],
            "q": [tr.transform.rotation.x, tr.transform.rotation.y, tr.transform.rotation.z,
                  tr.transform.rotation.w]} for tr in msg.transforms]}
    raise ValueError(f"no decoder for {t}")


def main():
    port, out_path = int(sys.argv[1]), sys.argv[2]
    result = {"statuses": [], "messages": {}, "wrench_after_unsubscribe": 0, "errors": []}
    with connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], max_size=None,
                 open_timeout=TIMEOUT_S, proxy=None, compression=None) as ws:
        result["subprotocol"] = ws.subprotocol
        info = json.loads(ws.recv(timeout=TIMEOUT_S))
        result["server_info"] = info
        channels = {}
        while not channels:
            m = json.loads(ws.recv(timeout=TIMEOUT_S))
            if m["op"] == "advertise":
                for c in m["channels"]:
                    channels[c["id"]] = c
        result["channels"] = list(channels.values())
        by_topic = {c["topic"]: c for c in channels.values()}
        decoders = {}
        for c in channels.values():
            if c["encoding"] == "cdr":
                assert c.get("schemaEncoding") == "ros2msg", c
                decoders[c["id"]] = generate_dynamic(c["schemaName"], c["schema"])[c["schemaName"]]
        subs = {SUB_IDS[t]: by_topic[t]["id"] for t in WANT}
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": s, "channelId": ch} for s, ch in subs.items()] + [
            {"id": 99, "channelId": 999999}]}))
        sub_channel = {s: channels[ch] for s, ch in subs.items()}
        counts = {t: 0 for t in WANT}
        unsubscribed = False
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline:
            m = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
            if isinstance(m, str):
                j = json.loads(m)
                if j["op"] == "status":
                    result["statuses"].append(j)
                continue
            opcode, sub_id, log_time = struct.unpack_from("<BIQ", m, 0)
            if opcode != 0x01 or sub_id not in sub_channel:
                result["errors"].append(f"unexpected binary opcode {opcode} subscription {sub_id}")
                continue
            ch = sub_channel[sub_id]
            values = decode(ch, decoders, m[13:])
            topic = ch["topic"]
            if unsubscribed and topic == "/tp/contact_wrench":
                result["wrench_after_unsubscribe"] += 1
                continue
            result["messages"].setdefault(topic, []).append(
                {"subscription": sub_id, "log_time_ns": log_time, "values": values})
            counts[topic] += 1
            if unsubscribed and topic == "/tp/scene/points" and values["frame_id"] == "sentinel":
                break
            if not unsubscribed and all(counts[t] >= n for t, n in WANT.items()):
                ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [11]}))
                unsubscribed = True
        result["completed"] = unsubscribed
    with open(out_path, "w") as f:
        json.dump(result, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
