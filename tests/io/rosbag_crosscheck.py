#!/usr/bin/python3
"""Reads a ROS1 bag with Debian's python3-rosbag (an implementation independent of the C++
librosbag-storage plumb uses) and prints JSON: per topic its type, MD5 (as stored, and as genpy
computes it from the stored definition), message count, and the first and last messages.

Usage: /usr/bin/python3 rosbag_crosscheck.py BAG

Messages are dumped field by field; long arrays as {"len": n, "head": [...]} and byte arrays
as {"len": n}. A PointCloud2 also gets its first point unpacked with struct, field by field,
so the check covers the point layout and not only the message framing.
"""

import json
import struct
import sys

import genpy
import rosbag

_STRUCT_OF_DATATYPE = {1: "b", 2: "B", 3: "h", 4: "H", 5: "i", 6: "I", 7: "f", 8: "d"}
_HEAD = 3  # array elements kept


def dump(value):
    if isinstance(value, genpy.Message):
        return {slot: dump(getattr(value, slot)) for slot in value.__slots__}
    if isinstance(value, genpy.TVal):  # Time and Duration: exact integer nanoseconds
        return value.to_nsec()
    if isinstance(value, (bytes, bytearray)):
        return {"len": len(value)}
    if isinstance(value, (list, tuple)):
        if len(value) > 9:  # covariance matrices (9, 36) are kept whole
            return {"len": len(value), "head": [dump(v) for v in value[:_HEAD]]}
        return [dump(v) for v in value]
    return value


def first_point(cloud):
    if cloud.width * cloud.height == 0:
        return None
    endian = ">" if cloud.is_bigendian else "<"
    point = {}
    for field in cloud.fields:
        fmt = endian + _STRUCT_OF_DATATYPE[field.datatype]
        point[field.name] = struct.unpack_from(fmt, cloud.data, field.offset)[0]
    return point


def describe(msg):
    out = dump(msg)
    if msg._type == "sensor_msgs/PointCloud2":
        out["first_point"] = first_point(msg)
    return out


def main(argv):
    if len(argv) != 2:
        sys.stderr.write("usage: rosbag_crosscheck.py BAG\n")
        return 2
    topics = {}
    with rosbag.Bag(argv[1]) as bag:
        info = bag.get_type_and_topic_info()
        for name, topic_info in info.topics.items():
            topics[name] = {"type": topic_info.msg_type, "count": topic_info.message_count}
        for conn in bag._connections.values():
            entry = topics[conn.topic]
            entry.setdefault("md5sum", conn.md5sum)
        for topic, msg, t in bag.read_messages():
            entry = topics[topic]
            entry.setdefault("md5sum_from_definition", msg._md5sum)
            record = {"time_ns": t.to_nsec(), "msg": describe(msg)}
            entry.setdefault("first", record)
            entry["last"] = record
            entry["read"] = entry.get("read", 0) + 1
    json.dump({"topics": topics}, sys.stdout, sort_keys=True)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
