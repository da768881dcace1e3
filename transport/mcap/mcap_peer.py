"""Independent readers of our MCAP files (issue 18 part 3): mcap, mcap-ros2-support and rosbags.

Usage (in the venv of scripts/py_readers.sh):
  mcap_peer.py check FILE EXPECTED.json
      EXPECTED.json: {"topics": {topic: {"count": n, "ros2_type": "pkg/msg/T" or null,
                                         "values": [JSON of each message, in file order]}}}
      (the values are our own decoding of the recorded bytes, transport/ros2/ros2_json.h form).
      Reads FILE with
        - mcap's StreamReader with validate_crcs (data-section and chunk CRCs), every record;
        - mcap's seeking reader (make_reader): the summary (statistics, channels, chunk indexes),
          every message, and iter_messages over the middle third of the time range (through the
          chunk indexes) against a linear count of the same range;
        - mcap-ros2-support (DecoderFactory): every ROS 2 message decoded, compared with the values;
        - rosbags (rosbags.rosbag2.Reader on the bare .mcap, the rosbag2 MCAP storage): topics,
          counts, every ROS 2 message deserialised with its typestore and compared;
        - rosbags' IDL parser on our own topics' omgidl schema (the text of tp_transport.idl in
          the file): every such message deserialised, its "fields" compared;
      and prints one JSON line of counts and mismatches.
"""
import json
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "ros2"))
from ros2_peer import TS, dump, to_json  # noqa: E402  (the JSON form the ros2 tests use)


def first_diff(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in a:
            if k not in b:
                return f"{path}.{k} missing"
            d = first_diff(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_diff(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: {str(a)[:80]} != {str(b)[:80]}"


def check(path, expected_path):
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from mcap.records import Message
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader

    expected = json.loads(Path(expected_path).read_text())["topics"]
    ros2_topics = {t for t, e in expected.items() if e.get("ros2_type")}
    out = {}

    # mcap: the stream reader, validating the data-section CRC and every chunk's CRC.
    stream_counts = Counter()
    with open(path, "rb") as f:
        records = 0
        for record in StreamReader(f, validate_crcs=True).records:
            records += 1
            if isinstance(record, Message):
                stream_counts[record.channel_id] += 1
    out["mcap_stream"] = {"records": records, "messages": sum(stream_counts.values())}

    # mcap: the seeking reader through the summary and the indexes.
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        st = summary.statistics
        chans = summary.channels
        out["mcap_summary"] = {
            "messages": st.message_count, "chunks": st.chunk_count,
            "chunk_indexes": len(summary.chunk_indexes), "channels": len(chans),
            "schemas": len(summary.schemas),
            "channel_counts": {chans[c].topic: n for c, n in st.channel_message_counts.items()},
            "schema_encodings": {chans[c].topic: summary.schemas[chans[c].schema_id].encoding
                                 for c in chans if chans[c].schema_id in summary.schemas},
            "message_encodings": {chans[c].topic: chans[c].message_encoding for c in chans},
        }
        counts, times = Counter(), []
        for _, channel, message in reader.iter_messages(log_time_order=False):
            counts[channel.topic] += 1
            times.append(message.log_time)
        out["mcap_read"] = dict(counts)
        t0, t1 = st.message_start_time, st.message_end_time
        a, b = t0 + (t1 - t0) // 3, t0 + 2 * (t1 - t0) // 3
        seek = sum(1 for _ in reader.iter_messages(starting_at=a, ending_before=b))
        out["mcap_range"] = {"start": a, "end": b, "seek": seek,
                             "linear": sum(1 for t in times if a <= t < b)}

    # mcap-ros2-support: decode every ROS 2 message.
    decoded = {t: [] for t in ros2_topics}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _, msg in reader.iter_decoded_messages(topics=sorted(ros2_topics)):
            decoded[channel.topic].append(to_json(msg, schema.name))
    mism, first = 0, None
    for t in ros2_topics:
        want = expected[t]["values"]
        got = decoded[t]
        if len(got) != len(want):
            mism += abs(len(got) - len(want))
            first = first or f"{t}: {len(got)} decoded, {len(want)} expected"
        for i, (g, w) in enumerate(zip(got, want)):
            if g != w:
                mism += 1
                first = first or f"{t}[{i}]: {first_diff(w, g)}"
    out["mcap_ros2"] = {"decoded": sum(len(v) for v in decoded.values()), "mismatches": mism,
                        "first_mismatch": first}

    # rosbags: the rosbag2 MCAP storage on the bare file.
    with Reader(path) as bag:
        rcounts = Counter()
        mism, first, n = 0, None, 0
        index = Counter()
        for conn, _, raw in bag.messages():
            rcounts[conn.topic] += 1
            if conn.topic in ros2_topics:
                i = index[conn.topic]
                index[conn.topic] += 1
                values = to_json(TS.deserialize_cdr(raw, conn.msgtype), conn.msgtype)
                n += 1
                want = expected[conn.topic]["values"]
                if i >= len(want) or values != want[i]:
                    mism += 1
                    first = first or f"{conn.topic}[{i}]: " + (
                        "extra" if i >= len(want) else str(first_diff(want[i], values)))
        out["rosbags"] = {"messages": bag.message_count, "read": dict(rcounts), "decoded": n,
                          "mismatches": mism, "first_mismatch": first,
                          "types": {c.topic: c.msgtype for c in bag.connections}}
    # rosbags' IDL parser on our omgidl schemas: decode our own topics.
    from rosbags.typesys import Stores, get_types_from_idl, get_typestore
    mism, first, n = 0, None, 0
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        store = get_typestore(Stores.EMPTY)
        for s in summary.schemas.values():
            if s.encoding == "omgidl":
                store.register(get_types_from_idl(s.data.decode()))
        index = Counter()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is None or schema.encoding != "omgidl":
                continue
            msg = store.deserialize_cdr(message.data, schema.name.replace("::", "/"))
            i = index[channel.topic]
            index[channel.topic] += 1
            n += 1
            want = expected[channel.topic]["fields"]
            got = None
            if i < len(want):
                got = {k: len(msg.payload) if k == "payload_bytes" else getattr(msg, k)
                       for k in want[i]}
                got = {k: (int(v) if not isinstance(v, (str, bool)) else v) for k, v in got.items()}
            if got is None or got != want[i]:
                mism += 1
                first = first or f"{channel.topic}[{i}]: {got} != {want[i] if got else 'extra'}"
    out["rosbags_omgidl"] = {"decoded": n, "mismatches": mism, "first_mismatch": first}
    print(dump(out))


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "check":
        check(sys.argv[2], sys.argv[3])
    else:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
