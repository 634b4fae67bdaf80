#!/usr/bin/env python3
"""Writes the ROS 2 IDL of the messages eCompass-DDS publishes for ROS 2 users.

usage: make_ros2_idl.py OUT_DIR

The definitions come from Debian 12's own packages, translated by ROS 2's own tool
(`rosidl translate --to idl`, packages rosidl-tools / python3-rosidl), so the IDL is the one a
ROS 2 build would write:
  * sensor_msgs/Imu, sensor_msgs/MagneticField: ros-sensor-msgs (/usr/share/sensor_msgs/msg),
  * geometry_msgs/Quaternion, Vector3, Vector3Stamped: ros-geometry-msgs,
  * std_msgs/Header, builtin_interfaces/Time: written here (msg/ next to this script), because
    Debian ships only ROS 1's std_msgs/Header (uint32 seq, time stamp, string frame_id), which
    differs on the wire.
Debian's files are ROS 1 .msg files. Their fields are those of ROS 2 (Humble, Jazzy) apart from
the header: ROS 1 resolves a bare `Header` to std_msgs/Header, ROS 2 spells it
`std_msgs/Header`. This script makes exactly that change (and strips leading blanks, which the
ROS 2 parser does not accept), refuses anything else that is ROS 1 only (`time`, `duration`),
writes OUT_DIR/msg/PKG/msg/NAME.msg and translates them to OUT_DIR/PKG/msg/NAME.idl.

rosidl carries the .msg comments into the IDL as `@verbatim (language="comment", text=...)`
annotations, which fastddsgen 2.3 cannot parse (escaped quotes, concatenated literals). They are
comments only (no effect on the type or the wire), so they are removed from the IDL; any other
annotation is left for the generators to judge.
"""
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
DEBIAN_SHARE = os.environ.get("ECOMPASS_ROS_SHARE", "/usr/share")

# (package, message, folder holding PKG/msg/NAME.msg)
MESSAGES = [
    ("builtin_interfaces", "Time", os.path.join(HERE, "msg")),
    ("std_msgs", "Header", os.path.join(HERE, "msg")),
    ("geometry_msgs", "Quaternion", DEBIAN_SHARE),
    ("geometry_msgs", "Vector3", DEBIAN_SHARE),
    ("geometry_msgs", "Vector3Stamped", DEBIAN_SHARE),
    ("sensor_msgs", "Imu", DEBIAN_SHARE),
    ("sensor_msgs", "MagneticField", DEBIAN_SHARE),
]

ROS1_ONLY = re.compile(r"^(time|duration)(\[\d*\])?\s")
VERBATIM_COMMENT = re.compile(
    r'[ \t]*@verbatim\s*\(\s*language\s*=\s*"comment"\s*,\s*text\s*=(?:\s*"(?:[^"\\]|\\.)*")+\s*\)[ \t]*\n?')


def ros2_msg(text, source):
    """The ROS 2 form of a ROS 1 .msg file's text (see the module docstring)."""
    lines = []
    for number, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if re.match(r"^Header\s", line):
            line = "std_msgs/" + line
        if ROS1_ONLY.match(line):
            sys.exit(f"{source}:{number}: ROS 1 builtin type has no ROS 2 equivalent here: {line}")
        lines.append(line)
    return "\n".join(lines) + "\n"


def strip_comment_annotations(path):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    text = VERBATIM_COMMENT.sub("", text)
    if "@verbatim" in text:
        sys.exit(f"{path}: a @verbatim annotation this script does not know how to remove")
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = os.path.abspath(sys.argv[1])
    msg_root = os.path.join(out, "msg")
    by_package = {}
    for package, name, root in MESSAGES:
        source = os.path.join(root, package, "msg", name + ".msg")
        try:
            with open(source, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            sys.exit(f"{source}: {e.strerror} (Debian packages ros-sensor-msgs, ros-geometry-msgs)")
        folder = os.path.join(msg_root, package, "msg")
        os.makedirs(folder, exist_ok=True)
        with open(os.path.join(folder, name + ".msg"), "w", encoding="utf-8") as f:
            f.write(ros2_msg(text, source))
        by_package.setdefault(package, []).append(name)
    for package, names in by_package.items():
        files = [f"{os.path.join(msg_root, package)}:msg/{n}.msg" for n in names]
        subprocess.run(["rosidl", "translate", "--to", "idl", "-o", os.path.join(out, package),
                        package, *files], check=True, stdout=subprocess.DEVNULL)
        for name in names:
            strip_comment_annotations(os.path.join(out, package, "msg", name + ".idl"))


if __name__ == "__main__":
    main()
