# Reads an MCAP file with mcap-ros2-support (its own CDR decoder, driven by the schema
# text in the file) and prints, per topic, the message count and the first and last
# messages' fields as JSON lines: an independent check of `slider-twin export`.
import json, sys
from mcap_ros2.reader import read_ros2_messages

out = {}
for m in read_ros2_messages(sys.argv[1]):
    t = m.channel.topic
    r = m.ros_msg
    if hasattr(r, 'pose') and hasattr(r.pose, 'position'):
        v = [r.pose.position.x, r.pose.position.y, r.pose.orientation.z, r.pose.orientation.w,
             r.header.stamp.sec, r.header.stamp.nanosec]
    elif hasattr(r, 'pose'):
        v = [r.pose.pose.position.x, r.twist.twist.linear.x, r.twist.twist.angular.z, r.child_frame_id]
    elif hasattr(r, 'wrench'):
        v = [r.wrench.force.x, r.wrench.force.y, r.wrench.torque.z, r.header.frame_id]
    elif hasattr(r, 'layout'):
        v = [float(x) for x in r.data]
    else:
        v = [r.data]
    e = out.setdefault(t, {'count': 0, 'schema': m.schema.name, 'first': v, 'log_time_ns': m.log_time_ns})
    e['count'] += 1
    e['last'] = v
print(json.dumps(out, sort_keys=True))
