# ROS 2 std_msgs/msg/Header, restated (Debian 12 ships only ROS 1's Header, which has a uint32
# seq first and a ROS 1 `time` stamp: not the ROS 2 layout on the wire).
# Source: ros2/common_interfaces, std_msgs/msg/Header.msg (Humble, Jazzy): two fields, in this
# order.

# When the data was measured (here: the kernel receive time of the CAN frame).
builtin_interfaces/Time stamp

# The coordinate frame the data is expressed in (a tf2 frame name).
string frame_id
