import sys
from pathlib import Path
from rosbags.rosbag2 import Writer, StoragePlugin
from rosbags.typesys import Stores, get_typestore
ts = get_typestore(Stores.ROS2_HUMBLE)
PoseStamped = ts.types['geometry_msgs/msg/PoseStamped']
Header = ts.types['std_msgs/msg/Header']; Time = ts.types['builtin_interfaces/msg/Time']
Pose = ts.types['geometry_msgs/msg/Pose']; Point = ts.types['geometry_msgs/msg/Point']; Q = ts.types['geometry_msgs/msg/Quaternion']
F64 = ts.types['std_msgs/msg/Float64MultiArray']; Layout = ts.types['std_msgs/msg/MultiArrayLayout']
import numpy as np, math
out, plugin = sys.argv[1], sys.argv[2]
with Writer(out, version=8, storage_plugin=StoragePlugin.MCAP if plugin == 'mcap' else StoragePlugin.SQLITE3) as w:
    c = w.add_connection('/vrpn_mocap/slider/pose', 'geometry_msgs/msg/PoseStamped', typestore=ts)
    t = w.add_connection('/slider/thrust_cmd', 'std_msgs/msg/Float64MultiArray', typestore=ts)
    for k in range(50):
        ns = 1_700_000_000_000_000_000 + k * 10_000_000
        yaw = 0.02 * k
        m = PoseStamped(header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id='world'),
            pose=Pose(position=Point(x=0.5 + 0.001 * k, y=-0.25, z=0.1), orientation=Q(x=0.0, y=0.0, z=math.sin(yaw/2), w=math.cos(yaw/2))))
        w.write(c, ns + 3_000_000 * (k % 2), ts.serialize_cdr(m, 'geometry_msgs/msg/PoseStamped'))
        if k % 10 == 0:
            a = F64(layout=Layout(dim=[], data_offset=0), data=np.array([0.7, 0, 0, 0, 0, 0, 0, 0.35], dtype=np.float64))
            w.write(t, ns + 3_000_000, ts.serialize_cdr(a, 'std_msgs/msg/Float64MultiArray'))
