#!/usr/bin/env python3
"""Checks the generated ROS 2 types against the ROS 2 definitions, field by field.

usage: ros2_idl_check.py IDL_DIR CPP_DIR

EXPECTED restates the ROS 2 message definitions (Humble and Jazzy have the same fields, types
and order for every message here): ros2/common_interfaces sensor_msgs/msg/Imu.msg,
MagneticField.msg, geometry_msgs/msg/Quaternion.msg, Vector3.msg, Vector3Stamped.msg,
std_msgs/msg/Header.msg and ros2/rcl_interfaces builtin_interfaces/msg/Time.msg, with rosidl's
IDL spelling of the .msg types (float64 -> double, float64[9] -> double__9, int32/uint32 kept,
string -> string, PKG/NAME -> PKG::msg::NAME). The field order is the wire layout (CDR has no
names), so a field out of place or of another type fails here. Also checks that fastddsgen's
-typeros2 registered each type under ROS 2's wire name, PKG::msg::dds_::NAME_.
Only difference from ROS 2, not on the wire: ROS 2's geometry_msgs/Quaternion declares default
values (0, 0, 0, 1); Debian's ROS 1 file has none, so the IDL carries no @default (defaults only
initialise a message in a ROS program; they are never sent).
"""
import os
import re
import sys

EXPECTED = {
    "builtin_interfaces/msg/Time": [("int32", "sec"), ("uint32", "nanosec")],
    "std_msgs/msg/Header": [("builtin_interfaces::msg::Time", "stamp"), ("string", "frame_id")],
    "geometry_msgs/msg/Quaternion": [("double", "x"), ("double", "y"), ("double", "z"),
                                     ("double", "w")],
    "geometry_msgs/msg/Vector3": [("double", "x"), ("double", "y"), ("double", "z")],
    "geometry_msgs/msg/Vector3Stamped": [("std_msgs::msg::Header", "header"),
                                         ("geometry_msgs::msg::Vector3", "vector")],
    "sensor_msgs/msg/Imu": [
        ("std_msgs::msg::Header", "header"),
        ("geometry_msgs::msg::Quaternion", "orientation"),
        ("double__9", "orientation_covariance"),
        ("geometry_msgs::msg::Vector3", "angular_velocity"),
        ("double__9", "angular_velocity_covariance"),
        ("geometry_msgs::msg::Vector3", "linear_acceleration"),
        ("double__9", "linear_acceleration_covariance"),
    ],
    "sensor_msgs/msg/MagneticField": [
        ("std_msgs::msg::Header", "header"),
        ("geometry_msgs::msg::Vector3", "magnetic_field"),
        ("double__9", "magnetic_field_covariance"),
    ],
}


def fields(idl_text, name):
    body = re.search(r"struct\s+" + name + r"\s*\{(.*?)\};", idl_text, re.S)
    if not body:
        return None
    text = re.sub(r"//[^\n]*", "", body.group(1))
    return [tuple(m.groups()) for m in re.finditer(r"([\w:]+)\s+(\w+)\s*;", text)]


def main():
    idl_dir, cpp_dir = sys.argv[1], sys.argv[2]
    failures = []
    for message, want in EXPECTED.items():
        package, _, name = message.split("/")
        with open(os.path.join(idl_dir, message + ".idl"), encoding="utf-8") as f:
            idl = f.read()
        got = fields(idl, name)
        if got != want:
            failures.append(f"{message}: fields {got}, ROS 2 has {want}")
        if "double__9" in [t for t, _ in want] and \
                not re.search(r"typedef\s+double\s+double__9\[9\];", idl):
            failures.append(f"{message}: no `typedef double double__9[9]`")
        pubsub = os.path.join(cpp_dir, package, "msg", name + "PubSubTypes.cxx")
        with open(pubsub, encoding="utf-8") as f:
            wire = re.findall(r'setName\("([^"]+)"\)', f.read())
        want_wire = f"{package}::msg::dds_::{name}_"
        if wire != [want_wire]:
            failures.append(f"{pubsub}: registered as {wire}, ROS 2 uses {want_wire}")
        print(f"{message}: {len(got or [])} fields as ROS 2, wire name {want_wire}")
    for failure in failures:
        print("FAIL", failure)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
