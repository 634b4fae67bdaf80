# ROS 2 builtin_interfaces/msg/Time, restated (Debian 12 has no ROS 2 builtin_interfaces).
# Source: ros2/rcl_interfaces, builtin_interfaces/msg/Time.msg (Humble, Jazzy): two fields,
# in this order. A time since the epoch of the clock that made it (here: the Unix epoch, UTC).

# Whole seconds.
int32 sec

# Nanoseconds to add to sec, 0 .. 999999999.
uint32 nanosec
