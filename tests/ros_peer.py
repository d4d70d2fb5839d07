"""An independent ROS 2 peer for the bridge tests (tests/ros_bridge.rs): Cyclone DDS from
PyPI (`pip install cyclonedds`), no ROS installation, the ROS 2 wire names (topic prefix
`rt/`, type names `pkg::msg::dds_::Type_`).

It subscribes to the measured odometry and the reference of the twin (`slider-twin
bridge`) and answers each odometry message with a command from a PD loop written here:
a world-frame PD on the pose error, rotated into the body frame, split over the eight
thrusters by hand from the thruster table of docs (PLATFORM.md: pairs along X_B and Y_B
at a 0.14 m arm), clipped to [0, T_max]. Nothing of the twin's controllers or allocation
is used.

Modes (`--mode`): `pd` (thrust commands), `valves` (the PD's thrusts rounded to valve
states), `wrench` (the PD's body wrench, the twin allocates), `malformed` (before each of
the first four answers, one bad message: a thrust array of 7, a NaN thrust, a valve state
of 2, an unknown payload), `silent` (answers `--answers` messages, then nothing).

Loopback only: the Cyclone configuration below uses 127.0.0.1 without multicast and finds
the bridge by unicast discovery on that address. Exits once no odometry came for
`--idle-exit-s` after the first one, or after `--timeout-s`. Prints one JSON line:
answers sent, malformed sent, odometry seen.
"""

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass

LOOPBACK = (
    '<CycloneDDS><Domain id="any"><General><Interfaces>'
    '<NetworkInterface address="127.0.0.1"/></Interfaces>'
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>"
    '<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'
)
os.environ["CYCLONEDDS_URI"] = LOOPBACK

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
import cyclonedds.idl.annotations as annotate  # noqa: E402
from cyclonedds.idl.types import array, float64, int32, sequence, uint8, uint32  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


@dataclass
@annotate.final
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
@annotate.final
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
@annotate.final
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
@annotate.final
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
@annotate.final
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
@annotate.final
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header
    pose: Pose


@dataclass
@annotate.final
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: array[float64, 36]


@dataclass
@annotate.final
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
@annotate.final
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist
    covariance: array[float64, 36]


@dataclass
@annotate.final
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


@dataclass
@annotate.final
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str
    size: uint32
    stride: uint32


@dataclass
@annotate.final
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension]
    data_offset: uint32


@dataclass
@annotate.final
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout
    data: sequence[float64]


@dataclass
@annotate.final
class UInt8MultiArray(IdlStruct, typename="std_msgs::msg::dds_::UInt8MultiArray_"):
    layout: MultiArrayLayout
    data: sequence[uint8]


@dataclass
@annotate.final
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3
    torque: Vector3


@dataclass
@annotate.final
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header
    wrench: Wrench


@dataclass
@annotate.final
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


def yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def allocate(fx, fy, tz, t_max, arm):
    """Eight thrusts (N) for a body wrench, by hand from the thruster table: T3, T5 push
    +X and T1, T7 -X; T2, T4 push +Y and T6, T8 -Y; the couples (T3, T7), (T2, T6) turn
    counter-clockwise and (T1, T5), (T4, T8) clockwise, each thruster at `arm` metres
    from both axes."""
    t = [0.0] * 8
    if fx >= 0:
        t[2] += fx / 2
        t[4] += fx / 2
    else:
        t[0] += -fx / 2
        t[6] += -fx / 2
    if fy >= 0:
        t[1] += fy / 2
        t[3] += fy / 2
    else:
        t[5] += -fy / 2
        t[7] += -fy / 2
    # a couple of two thrusters of a each: torque 2 a arm; two couples share tz
    a = abs(tz) / (4 * arm)
    if tz >= 0:
        for i in (2, 6, 1, 5):
            t[i] += a
    else:
        for i in (0, 4, 3, 7):
            t[i] += a
    return [min(max(x, 0.0), t_max) for x in t]


def layout(label, n):
    return MultiArrayLayout(dim=[MultiArrayDimension(label=label, size=n, stride=n)], data_offset=0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--mode", default="pd", choices=["pd", "valves", "wrench", "malformed", "silent"])
    ap.add_argument("--answers", type=int, default=10**9, help="silent: answer this many messages")
    ap.add_argument("--kp", type=float, nargs=3, default=[10.2, 10.2, 0.44])
    ap.add_argument("--kd", type=float, nargs=3, default=[13.6, 13.6, 0.44])
    ap.add_argument("--t-max", type=float, default=0.7)
    ap.add_argument("--arm", type=float, default=0.14)
    ap.add_argument("--idle-exit-s", type=float, default=3.0)
    ap.add_argument("--timeout-s", type=float, default=60.0)
    ap.add_argument("--payload-text", help="send this on /slider/payload once (e.g. 'release box')")
    ap.add_argument("--payload-at", type=int, default=5, help="... with answer number N")
    a = ap.parse_args()

    dp = DomainParticipant(a.domain)
    best_effort = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1))
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    odom_r = DataReader(dp, Topic(dp, "rt/slider/odom", Odometry), qos=best_effort)
    ref_r = DataReader(dp, Topic(dp, "rt/slider/reference", PoseStamped), qos=best_effort)
    thrust_w = DataWriter(dp, Topic(dp, "rt/slider/thrust_cmd", Float64MultiArray), qos=reliable)
    valves_w = DataWriter(dp, Topic(dp, "rt/slider/valves", UInt8MultiArray), qos=reliable)
    wrench_w = DataWriter(dp, Topic(dp, "rt/slider/wrench_cmd", WrenchStamped), qos=reliable)
    payload_w = DataWriter(dp, Topic(dp, "rt/slider/payload", String), qos=reliable)

    ref = None
    answers = malformed = seen = 0
    started = time.monotonic()
    last_seen = None
    while True:
        now = time.monotonic()
        if now - started > a.timeout_s or (last_seen is not None and now - last_seen > a.idle_exit_s):
            break
        # (a writer that goes away delivers an InvalidSample: not a message)
        for r in ref_r.take(N=10):
            if isinstance(r, PoseStamped):
                ref = r
        got = [o for o in odom_r.take(N=10) if isinstance(o, Odometry)]
        if not got:
            time.sleep(0.0002)
            continue
        last_seen = time.monotonic()
        o = got[-1]
        seen += len(got)
        # The reference goes out before the pose, but on another writer: it can be taken
        # a moment after the odometry. Wait for it a while (a twentieth of a second)
        # rather than skip the tick.
        until = last_seen + 0.05
        while ref is None and time.monotonic() < until:
            for r in ref_r.take(N=10):
                if isinstance(r, PoseStamped):
                    ref = r
            if ref is None:
                time.sleep(0.0002)
        if ref is None:
            continue
        if a.mode == "silent" and answers >= a.answers:
            continue
        p = o.pose.pose
        th = yaw(p.orientation)
        tw = o.twist.twist
        c, s = math.cos(th), math.sin(th)
        # twist in the body frame (REP 105) to the world frame
        vx = c * tw.linear.x - s * tw.linear.y
        vy = s * tw.linear.x + c * tw.linear.y
        rp = ref.pose
        ex, ey = p.position.x - rp.position.x, p.position.y - rp.position.y
        eth = wrap(th - yaw(rp.orientation))
        fxw = -a.kp[0] * ex - a.kd[0] * vx
        fyw = -a.kp[1] * ey - a.kd[1] * vy
        tz = -a.kp[2] * eth - a.kd[2] * tw.angular.z
        fx, fy = c * fxw + s * fyw, -s * fxw + c * fyw
        thrusts = allocate(fx, fy, tz, a.t_max, a.arm)
        if a.mode == "malformed" and malformed < 4:
            bad = malformed
            if bad == 0:
                thrust_w.write(Float64MultiArray(layout=layout("thrusters", 7), data=thrusts[:7]))
            elif bad == 1:
                thrust_w.write(Float64MultiArray(layout=layout("thrusters", 8), data=[float("nan")] + thrusts[1:]))
            elif bad == 2:
                valves_w.write(UInt8MultiArray(layout=layout("valves", 8), data=[2, 0, 0, 0, 0, 0, 0, 0]))
            else:
                payload_w.write(String(data="attach no_such_payload"))
            malformed += 1
        if a.mode == "valves":
            valves_w.write(
                UInt8MultiArray(layout=layout("valves", 8), data=[1 if x >= a.t_max / 2 else 0 for x in thrusts])
            )
        elif a.mode == "wrench":
            hdr = Header(stamp=o.header.stamp, frame_id="body")
            w = Wrench(force=Vector3(x=fx, y=fy, z=0.0), torque=Vector3(x=0.0, y=0.0, z=tz))
            wrench_w.write(WrenchStamped(header=hdr, wrench=w))
        else:
            thrust_w.write(Float64MultiArray(layout=layout("thrusters", 8), data=thrusts))
        if a.payload_text is not None and answers == a.payload_at:
            payload_w.write(String(data=a.payload_text))
        answers += 1
    print(json.dumps({"answers": answers, "malformed": malformed, "odom_seen": seen}))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
