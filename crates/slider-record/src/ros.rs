//! The twin's ROS 2 interface, the project's contract (the README's "ROS 2 interface"):
//! topic names with their defaults and the message types as plain serde structs whose
//! fields mirror the ROS 2 definitions in order, each with its CDR form ([`crate::cdr`])
//! and its `ros2msg` schema text (what Foxglove and PlotJuggler read from an MCAP file).
//! Import, export and a future ROS 2 bridge share these types.

use serde::{Deserialize, Serialize};

use crate::cdr::{Cdr, CdrError, CdrReader, CdrWriter};

/// Default topic names. A map file renames any of them (`[topics]`).
pub mod topic {
    /// Measured pose of the body origin (`PoseStamped` or `Odometry`).
    pub const POSE: &str = "/slider/pose";
    /// Measured pose and twist (`Odometry`, twist in the child frame `body`).
    pub const ODOM: &str = "/slider/odom";
    /// The twin's true pose (`PoseStamped`); export only, import reads it when present.
    pub const TRUE_POSE: &str = "/slider/true_pose";
    /// The twin's true pose and twist (`Odometry`).
    pub const TRUE_ODOM: &str = "/slider/true_odom";
    /// Desired pose (`PoseStamped`).
    pub const REFERENCE: &str = "/slider/reference";
    /// Eight commanded thrusts (N, continuous, before PWM), `Float64MultiArray`.
    pub const THRUST_CMD: &str = "/slider/thrust_cmd";
    /// Eight thrusts delivered, averaged over the tick (N), `Float64MultiArray`.
    pub const THRUST: &str = "/slider/thrust";
    /// Eight valve states (0/1), `UInt8MultiArray` or `ByteMultiArray`.
    pub const VALVES: &str = "/slider/valves";
    /// The allocated body wrench (`WrenchStamped`, frame `body`): log `cmd_*`.
    pub const WRENCH_CMD: &str = "/slider/wrench_cmd";
    /// The controller's world-frame command before allocation (`WrenchStamped`, frame
    /// `world`): log `tau_*`.
    pub const TAU: &str = "/slider/tau";
    /// The body wrench the thrusters delivered (`WrenchStamped`, frame `body`).
    pub const WRENCH: &str = "/slider/wrench";
    /// `attach NAME` / `detach NAME` (`String`).
    pub const PAYLOAD: &str = "/slider/payload";
    /// `[b_x, b_y, b_theta, bd_x, bd_y, bd_theta]` (`Float64MultiArray`).
    pub const BOUNDS: &str = "/slider/bounds";
    /// `[e_x, e_y, e_theta, ed_x, ed_y, ed_theta]` (`Float64MultiArray`).
    pub const ERRORS: &str = "/slider/errors";
    /// The adaptive gains in use, leading ones only (`Float64MultiArray`, 0 to 6).
    pub const GAINS: &str = "/slider/gains";
    /// `[mass_kg, izz_com_kgm2, com_x_body_m, com_y_body_m]` (`Float64MultiArray`).
    pub const MASS: &str = "/slider/mass";
    /// `[alloc_saturated, alloc_failures (capped at 255), barrier_clamped x 6]`
    /// (`UInt8MultiArray`).
    pub const STATUS: &str = "/slider/status";
    /// Transforms (`TFMessage`), for bridges that publish the pose as TF.
    pub const TF: &str = "/tf";
    /// Simulated time (`rosgraph_msgs/Clock`), published by the bridge in lockstep.
    pub const CLOCK: &str = "/clock";
}

/// ROS 2 type names as rosbag2 and MCAP store them.
pub mod type_name {
    /// The type name of [`super::PoseStamped`].
    pub const POSE_STAMPED: &str = "geometry_msgs/msg/PoseStamped";
    /// The type name of [`super::Odometry`].
    pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";
    /// The type name of [`super::Float64MultiArray`].
    pub const FLOAT64_ARRAY: &str = "std_msgs/msg/Float64MultiArray";
    /// The type name of [`super::Float32MultiArray`].
    pub const FLOAT32_ARRAY: &str = "std_msgs/msg/Float32MultiArray";
    /// The type name of [`super::UInt8MultiArray`].
    pub const UINT8_ARRAY: &str = "std_msgs/msg/UInt8MultiArray";
    /// The type name of [`super::ByteMultiArray`].
    pub const BYTE_ARRAY: &str = "std_msgs/msg/ByteMultiArray";
    /// The type name of [`super::WrenchStamped`].
    pub const WRENCH_STAMPED: &str = "geometry_msgs/msg/WrenchStamped";
    /// The type name of [`super::StringMsg`].
    pub const STRING: &str = "std_msgs/msg/String";
    /// The type name of [`super::TransformStamped`].
    pub const TRANSFORM_STAMPED: &str = "geometry_msgs/msg/TransformStamped";
    /// The type name of [`super::TfMessage`].
    pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
    /// The type name of [`super::Clock`].
    pub const CLOCK: &str = "rosgraph_msgs/msg/Clock";
}

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds since the clock's epoch.
    pub sec: i32,
    /// Nanoseconds within the second, below 10^9.
    pub nanosec: u32,
}

impl Time {
    /// Nanoseconds since the epoch of the clock.
    pub fn as_ns(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }
    /// The time nearest `t_s` seconds (rounded to the nanosecond); `None` when not finite
    /// or beyond the `i32` seconds.
    pub fn from_s(t_s: f64) -> Option<Time> {
        let ns = (t_s * 1e9).round();
        if !(ns.is_finite() && ns.abs() < 2e18) {
            return None;
        }
        Time::from_ns(ns as i64)
    }
    /// The time nearest `ns` (nanosec in [0, 1e9)); `None` beyond the `i32` seconds.
    pub fn from_ns(ns: i64) -> Option<Time> {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        Some(Time {
            sec: i32::try_from(sec).ok()?,
            nanosec,
        })
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is expressed in (`world`, `body`).
    pub frame_id: String,
}

/// `geometry_msgs/Point` (also the shape of `Vector3`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x component (m for a point; as a `Vector3`, the unit of the field holding it).
    pub x: f64,
    /// y component (same unit).
    pub y: f64,
    /// z component (same unit; 0 for a position on the table).
    pub z: f64,
}
/// `geometry_msgs/Vector3`.
pub type Vector3 = Point;

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// Vector part, x.
    pub x: f64,
    /// Vector part, y.
    pub y: f64,
    /// Vector part, z (`sin(yaw / 2)` for a rotation about Z).
    pub z: f64,
    /// Scalar part (`cos(yaw / 2)` for a rotation about Z).
    pub w: f64,
}

impl Quaternion {
    /// The rotation by `yaw` (rad) about Z: `(0, 0, sin(yaw/2), cos(yaw/2))`.
    pub fn from_yaw(yaw_rad: f64) -> Self {
        let (s, c) = (yaw_rad / 2.0).sin_cos();
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
    /// Yaw (rad, in (-pi, pi]) of the rotation, `atan2(2(wz + xy), 1 - 2(y^2 + z^2))`
    /// (any tilt is ignored: the table is a plane).
    pub fn yaw_rad(&self) -> f64 {
        let Quaternion { x, y, z, w } = *self;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position of the body origin (m).
    pub position: Point,
    /// Orientation of the body frame.
    pub orientation: Quaternion,
}

impl Pose {
    /// The planar pose `[x m, y m, theta rad]` as a 3D pose at z = 0.
    pub fn planar(p: [f64; 3]) -> Self {
        Pose {
            position: Point {
                x: p[0],
                y: p[1],
                z: 0.0,
            },
            orientation: Quaternion::from_yaw(p[2]),
        }
    }
    /// `[x m, y m, yaw rad]`.
    pub fn xy_yaw(&self) -> [f64; 3] {
        [self.position.x, self.position.y, self.orientation.yaw_rad()]
    }
}

/// `geometry_msgs/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Time and frame of the pose.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// `float64[36]` through serde: a tuple of 36 (a fixed array: no count on the wire, as
/// DDS serializers write it), padded with zeros or cut to 36 like [`Cdr`].
mod fixed36 {
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::ser::SerializeTuple;
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(c: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for k in 0..36 {
            t.serialize_element(&c.get(k).copied().unwrap_or(0.0))?;
        }
        t.end()
    }

    struct V;
    impl<'de> Visitor<'de> for V {
        type Value = Vec<f64>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("36 float64")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Vec<f64>, A::Error> {
            (0..36)
                .map(|k| {
                    a.next_element()?
                        .ok_or_else(|| A::Error::invalid_length(k, &self))
                })
                .collect()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        d.deserialize_tuple(36, V)
    }
}

/// `geometry_msgs/PoseWithCovariance`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6x6 covariance of (x, y, z, roll, pitch, yaw); 36 values.
    #[serde(with = "fixed36")]
    pub covariance: Vec<f64>,
}

/// `geometry_msgs/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity (m/s).
    pub linear: Vector3,
    /// Angular velocity (rad/s).
    pub angular: Vector3,
}

/// `geometry_msgs/TwistWithCovariance`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Row-major 6x6 covariance of (vx, vy, vz, wx, wy, wz); 36 values.
    #[serde(with = "fixed36")]
    pub covariance: Vec<f64>,
}

/// `nav_msgs/Odometry`: the twist is in `child_frame_id` (REP 105).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Time, and the frame of the pose.
    pub header: Header,
    /// The frame of the twist.
    pub child_frame_id: String,
    /// Pose in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// Twist in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

impl Odometry {
    /// The planar odometry of the pose `[x m, y m, yaw rad]` and the world-frame velocity
    /// `[vx m/s, vy m/s, omega rad/s]`: frame `world`, child `body`, the twist in the body
    /// frame (REP 105: the velocity rotated by `-yaw`), zero covariances.
    pub fn planar(stamp: Time, pose: [f64; 3], vel_in_world: [f64; 3]) -> Self {
        let (s, c) = pose[2].sin_cos();
        let vb = [
            c * vel_in_world[0] + s * vel_in_world[1],
            -s * vel_in_world[0] + c * vel_in_world[1],
        ];
        Odometry {
            header: Header {
                stamp,
                frame_id: "world".into(),
            },
            child_frame_id: "body".into(),
            pose: PoseWithCovariance {
                pose: Pose::planar(pose),
                covariance: vec![0.0; 36],
            },
            twist: TwistWithCovariance {
                twist: Twist {
                    linear: Vector3 {
                        x: vb[0],
                        y: vb[1],
                        z: 0.0,
                    },
                    angular: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: vel_in_world[2],
                    },
                },
                covariance: vec![0.0; 36],
            },
        }
    }

    /// `[x m, y m, yaw rad]` and the world-frame velocity `[vx, vy, omega]`: the twist,
    /// in the child (body) frame by REP 105, rotated by the yaw.
    pub fn planar_state(&self) -> ([f64; 3], [f64; 3]) {
        let p = self.pose.pose.xy_yaw();
        let tw = self.twist.twist;
        let (s, c) = p[2].sin_cos();
        let v = [
            c * tw.linear.x - s * tw.linear.y,
            s * tw.linear.x + c * tw.linear.y,
        ];
        (p, [v[0], v[1], tw.angular.z])
    }
}

/// `std_msgs/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Name of the dimension.
    pub label: String,
    /// Elements along it.
    pub size: u32,
    /// Elements spanned by one step of the enclosing dimension (its size for the last).
    pub stride: u32,
}

/// `std_msgs/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// The dimensions, outermost first.
    pub dim: Vec<MultiArrayDimension>,
    /// Elements before the first (padding) in `data`.
    pub data_offset: u32,
}

impl MultiArrayLayout {
    /// One dimension of `n` elements labelled `label`.
    pub fn one(label: &str, n: usize) -> Self {
        MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: label.into(),
                size: n as u32,
                stride: n as u32,
            }],
            data_offset: 0,
        }
    }
}

/// `std_msgs/Float64MultiArray`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// The shape of `data`.
    pub layout: MultiArrayLayout,
    /// The elements.
    pub data: Vec<f64>,
}
/// `std_msgs/Float32MultiArray`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Float32MultiArray {
    /// The shape of `data`.
    pub layout: MultiArrayLayout,
    /// The elements.
    pub data: Vec<f32>,
}
/// `std_msgs/UInt8MultiArray` (also the CDR shape of `ByteMultiArray`, whose `byte` is an
/// octet).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct UInt8MultiArray {
    /// The shape of `data`.
    pub layout: MultiArrayLayout,
    /// The elements.
    pub data: Vec<u8>,
}
/// `std_msgs/ByteMultiArray`.
pub type ByteMultiArray = UInt8MultiArray;

/// `geometry_msgs/Wrench`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    /// Force (N).
    pub force: Vector3,
    /// Torque (N m).
    pub torque: Vector3,
}
/// `geometry_msgs/WrenchStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Time and frame of the wrench.
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}
/// `std_msgs/String`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}
/// `geometry_msgs/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation of the child frame in the parent (m).
    pub translation: Vector3,
    /// Rotation of the child frame relative to the parent.
    pub rotation: Quaternion,
}
/// `geometry_msgs/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Time, and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform,
}
/// `tf2_msgs/TFMessage`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `rosgraph_msgs/Clock`: the simulated time a node with `use_sim_time` follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Clock {
    /// The current simulated time.
    pub clock: Time,
}

// ---- CDR forms, field by field in definition order ----

impl Cdr for Clock {
    fn write(&self, w: &mut CdrWriter) {
        self.clock.write(w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Clock {
            clock: Time::read(r)?,
        })
    }
}

impl Cdr for Time {
    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Time {
            sec: r.i32()?,
            nanosec: r.u32()?,
        })
    }
}
impl Cdr for Header {
    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Header {
            stamp: Time::read(r)?,
            frame_id: r.string()?,
        })
    }
}
impl Cdr for Point {
    fn write(&self, w: &mut CdrWriter) {
        w.f64(self.x);
        w.f64(self.y);
        w.f64(self.z);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Point {
            x: r.f64()?,
            y: r.f64()?,
            z: r.f64()?,
        })
    }
}
impl Cdr for Quaternion {
    fn write(&self, w: &mut CdrWriter) {
        w.f64(self.x);
        w.f64(self.y);
        w.f64(self.z);
        w.f64(self.w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Quaternion {
            x: r.f64()?,
            y: r.f64()?,
            z: r.f64()?,
            w: r.f64()?,
        })
    }
}
impl Cdr for Pose {
    fn write(&self, w: &mut CdrWriter) {
        self.position.write(w);
        self.orientation.write(w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Pose {
            position: Point::read(r)?,
            orientation: Quaternion::read(r)?,
        })
    }
}
impl Cdr for PoseStamped {
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        self.pose.write(w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(PoseStamped {
            header: Header::read(r)?,
            pose: Pose::read(r)?,
        })
    }
}
/// `float64[36]`: a fixed array, no count. A value of another length is written padded
/// with zeros or cut to 36.
fn write_cov(w: &mut CdrWriter, c: &[f64]) {
    for k in 0..36 {
        w.f64(c.get(k).copied().unwrap_or(0.0));
    }
}
fn read_cov(r: &mut CdrReader) -> Result<Vec<f64>, CdrError> {
    (0..36).map(|_| r.f64()).collect()
}
impl Cdr for PoseWithCovariance {
    fn write(&self, w: &mut CdrWriter) {
        self.pose.write(w);
        write_cov(w, &self.covariance);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(PoseWithCovariance {
            pose: Pose::read(r)?,
            covariance: read_cov(r)?,
        })
    }
}
impl Cdr for Twist {
    fn write(&self, w: &mut CdrWriter) {
        self.linear.write(w);
        self.angular.write(w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Twist {
            linear: Vector3::read(r)?,
            angular: Vector3::read(r)?,
        })
    }
}
impl Cdr for TwistWithCovariance {
    fn write(&self, w: &mut CdrWriter) {
        self.twist.write(w);
        write_cov(w, &self.covariance);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(TwistWithCovariance {
            twist: Twist::read(r)?,
            covariance: read_cov(r)?,
        })
    }
}
impl Cdr for Odometry {
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string(&self.child_frame_id);
        self.pose.write(w);
        self.twist.write(w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Odometry {
            header: Header::read(r)?,
            child_frame_id: r.string()?,
            pose: PoseWithCovariance::read(r)?,
            twist: TwistWithCovariance::read(r)?,
        })
    }
}
impl Cdr for MultiArrayDimension {
    fn write(&self, w: &mut CdrWriter) {
        w.string(&self.label);
        w.u32(self.size);
        w.u32(self.stride);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(MultiArrayDimension {
            label: r.string()?,
            size: r.u32()?,
            stride: r.u32()?,
        })
    }
}
impl Cdr for MultiArrayLayout {
    fn write(&self, w: &mut CdrWriter) {
        w.count(self.dim.len());
        for d in &self.dim {
            d.write(w);
        }
        w.u32(self.data_offset);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        // a dimension is at least 12 bytes (empty label: 4 + 1, then 8)
        let n = r.count(12)?;
        let dim = (0..n)
            .map(|_| MultiArrayDimension::read(r))
            .collect::<Result<_, _>>()?;
        Ok(MultiArrayLayout {
            dim,
            data_offset: r.u32()?,
        })
    }
}
impl Cdr for Float64MultiArray {
    fn write(&self, w: &mut CdrWriter) {
        self.layout.write(w);
        w.count(self.data.len());
        for x in &self.data {
            w.f64(*x);
        }
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        let layout = MultiArrayLayout::read(r)?;
        let n = r.count(8)?;
        let data = (0..n).map(|_| r.f64()).collect::<Result<_, _>>()?;
        Ok(Float64MultiArray { layout, data })
    }
}
impl Cdr for Float32MultiArray {
    fn write(&self, w: &mut CdrWriter) {
        self.layout.write(w);
        w.count(self.data.len());
        for x in &self.data {
            w.f32(*x);
        }
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        let layout = MultiArrayLayout::read(r)?;
        let n = r.count(4)?;
        let data = (0..n).map(|_| r.f32()).collect::<Result<_, _>>()?;
        Ok(Float32MultiArray { layout, data })
    }
}
impl Cdr for UInt8MultiArray {
    fn write(&self, w: &mut CdrWriter) {
        self.layout.write(w);
        w.bytes(&self.data);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(UInt8MultiArray {
            layout: MultiArrayLayout::read(r)?,
            data: r.bytes()?,
        })
    }
}
impl Cdr for Wrench {
    fn write(&self, w: &mut CdrWriter) {
        self.force.write(w);
        self.torque.write(w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Wrench {
            force: Vector3::read(r)?,
            torque: Vector3::read(r)?,
        })
    }
}
impl Cdr for WrenchStamped {
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        self.wrench.write(w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(WrenchStamped {
            header: Header::read(r)?,
            wrench: Wrench::read(r)?,
        })
    }
}
impl Cdr for StringMsg {
    fn write(&self, w: &mut CdrWriter) {
        w.string(&self.data);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(StringMsg { data: r.string()? })
    }
}
impl Cdr for Transform {
    fn write(&self, w: &mut CdrWriter) {
        self.translation.write(w);
        self.rotation.write(w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(Transform {
            translation: Vector3::read(r)?,
            rotation: Quaternion::read(r)?,
        })
    }
}
impl Cdr for TransformStamped {
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string(&self.child_frame_id);
        self.transform.write(w);
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        Ok(TransformStamped {
            header: Header::read(r)?,
            child_frame_id: r.string()?,
            transform: Transform::read(r)?,
        })
    }
}
impl Cdr for TfMessage {
    fn write(&self, w: &mut CdrWriter) {
        w.count(self.transforms.len());
        for t in &self.transforms {
            t.write(w);
        }
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        // a TransformStamped is at least 4+4+4+4 + 56 bytes
        let n = r.count(72)?;
        let transforms = (0..n)
            .map(|_| TransformStamped::read(r))
            .collect::<Result<_, _>>()?;
        Ok(TfMessage { transforms })
    }
}

// ---- ros2msg schema texts ----

const SEP: &str =
    "================================================================================\n";

fn def(name: &str) -> &'static str {
    match name {
        "std_msgs/Header" => "builtin_interfaces/Time stamp\nstring frame_id\n",
        "builtin_interfaces/Time" => "int32 sec\nuint32 nanosec\n",
        "geometry_msgs/Pose" => "Point position\nQuaternion orientation\n",
        "geometry_msgs/Point" => "float64 x\nfloat64 y\nfloat64 z\n",
        "geometry_msgs/Vector3" => "float64 x\nfloat64 y\nfloat64 z\n",
        "geometry_msgs/Quaternion" => "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
        "geometry_msgs/PoseWithCovariance" => "Pose pose\nfloat64[36] covariance\n",
        "geometry_msgs/TwistWithCovariance" => "Twist twist\nfloat64[36] covariance\n",
        "geometry_msgs/Twist" => "Vector3 linear\nVector3 angular\n",
        "geometry_msgs/Wrench" => "Vector3 force\nVector3 torque\n",
        "geometry_msgs/Transform" => "Vector3 translation\nQuaternion rotation\n",
        "geometry_msgs/TransformStamped" => {
            "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"
        }
        "std_msgs/MultiArrayLayout" => "MultiArrayDimension[] dim\nuint32 data_offset\n",
        "std_msgs/MultiArrayDimension" => "string label\nuint32 size\nuint32 stride\n",
        _ => "",
    }
}

fn schema(top: &str, deps: &[&str]) -> String {
    let mut s = top.to_string();
    for d in deps {
        s.push_str(SEP);
        s.push_str("MSG: ");
        s.push_str(d);
        s.push('\n');
        s.push_str(def(d));
    }
    s
}

/// The `ros2msg` schema text of a type of [`type_name`] (the definition, then each
/// nested type after a line of `=` and `MSG: pkg/Name`, as rosbag2 writes it); `None` for
/// other types.
pub fn schema_text(type_name: &str) -> Option<String> {
    const HEADER: [&str; 2] = ["std_msgs/Header", "builtin_interfaces/Time"];
    const POSE: [&str; 3] = [
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
    ];
    const LAYOUT: [&str; 2] = ["std_msgs/MultiArrayLayout", "std_msgs/MultiArrayDimension"];
    let array = |elem: &str| {
        schema(
            &format!("MultiArrayLayout layout\n{elem}[] data\n"),
            &LAYOUT,
        )
    };
    Some(match type_name {
        type_name::POSE_STAMPED => schema(
            "std_msgs/Header header\nPose pose\n",
            &[HEADER.as_slice(), POSE.as_slice()].concat(),
        ),
        type_name::ODOMETRY => schema(
            "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
            &[
                HEADER.as_slice(),
                &["geometry_msgs/PoseWithCovariance"],
                POSE.as_slice(),
                &[
                    "geometry_msgs/TwistWithCovariance",
                    "geometry_msgs/Twist",
                    "geometry_msgs/Vector3",
                ],
            ]
            .concat(),
        ),
        type_name::FLOAT64_ARRAY => array("float64"),
        type_name::FLOAT32_ARRAY => array("float32"),
        type_name::UINT8_ARRAY => array("uint8"),
        type_name::BYTE_ARRAY => array("byte"),
        type_name::WRENCH_STAMPED => schema(
            "std_msgs/Header header\nWrench wrench\n",
            &[
                HEADER.as_slice(),
                &["geometry_msgs/Wrench", "geometry_msgs/Vector3"],
            ]
            .concat(),
        ),
        type_name::STRING => "string data\n".to_string(),
        type_name::CLOCK => schema("builtin_interfaces/Time clock\n", &HEADER[1..]),
        type_name::TRANSFORM_STAMPED => schema(
            def("geometry_msgs/TransformStamped"),
            &[
                HEADER.as_slice(),
                &[
                    "geometry_msgs/Transform",
                    "geometry_msgs/Vector3",
                    "geometry_msgs/Quaternion",
                ],
            ]
            .concat(),
        ),
        type_name::TF_MESSAGE => schema(
            "geometry_msgs/TransformStamped[] transforms\n",
            &[
                &["geometry_msgs/TransformStamped"],
                HEADER.as_slice(),
                &[
                    "geometry_msgs/Transform",
                    "geometry_msgs/Vector3",
                    "geometry_msgs/Quaternion",
                ],
            ]
            .concat(),
        ),
        _ => return None,
    })
}
