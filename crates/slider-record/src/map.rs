//! The map file of `import` (TOML, every key optional, documented key by key in the
//! README's "ROS 2 interface"): which recorded topic or CSV column plays which role,
//! the TF child frame, units, a time offset, payload events, the valve array's leading
//! air-bearing element. A refused value is a [`ConfigError`] naming the key.

use std::path::Path;

use serde::Deserialize;
use slider_core::config::{ConfigError, check};

use crate::ros::topic;

/// The whole map file.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ImportMap {
    /// Name of the imported run (its `scenario.toml` `name`); default: the recording's file
    /// stem, reduced to letters, digits and `-_.`.
    pub name: Option<String>,
    /// Controller named in `scenario.toml` and `metrics.json` (`blf`, `asmc`, `pd`);
    /// default: the base scenario's.
    pub controller: Option<String>,
    /// `[topics]`: the topic of each role.
    pub topics: Topics,
    /// `[tf]`: the measured pose from TF.
    pub tf: TfMap,
    /// `[units]`: length and angle units of the recording.
    pub units: Units,
    /// `[time]`: time source, offset and gap threshold.
    pub time: TimeMap,
    /// `[valves]`: the valve array's layout.
    pub valves: ValveMap,
    /// `[csv]`: columns and layout of a CSV or TSV recording.
    pub csv: CsvMap,
    /// Payload events to use when the recording has none (`/slider/payload`).
    pub payload_events: Vec<MapEvent>,
}

/// Topic of each role; absent keys take the interface's defaults ([`topic`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Topics {
    /// Topic of the measured pose; default [`topic::POSE`].
    pub pose: String,
    /// Topic of the measured pose and twist; default [`topic::ODOM`].
    pub odom: String,
    /// Topic of the twin's true pose; default [`topic::TRUE_POSE`].
    pub true_pose: String,
    /// Topic of the twin's true pose and twist; default [`topic::TRUE_ODOM`].
    pub true_odom: String,
    /// Topic of the desired pose; default [`topic::REFERENCE`].
    pub reference: String,
    /// Topic of the commanded thrusts; default [`topic::THRUST_CMD`].
    pub thrust_cmd: String,
    /// Topic of the delivered thrusts; default [`topic::THRUST`].
    pub thrust: String,
    /// Topic of the valve states; default [`topic::VALVES`].
    pub valves: String,
    /// Topic of the allocated body wrench; default [`topic::WRENCH_CMD`].
    pub wrench_cmd: String,
    /// Topic of the controller's world-frame command; default [`topic::TAU`].
    pub tau: String,
    /// Topic of the delivered body wrench; default [`topic::WRENCH`].
    pub wrench: String,
    /// Topic of the payload events; default [`topic::PAYLOAD`].
    pub payload: String,
    /// Topic of the error bounds; default [`topic::BOUNDS`].
    pub bounds: String,
    /// Topic of the tracking errors; default [`topic::ERRORS`].
    pub errors: String,
    /// Topic of the adaptive gains; default [`topic::GAINS`].
    pub gains: String,
    /// Topic of the mass properties; default [`topic::MASS`].
    pub mass: String,
    /// Topic of the allocation and barrier flags; default [`topic::STATUS`].
    pub status: String,
    /// Topic of the transforms; default [`topic::TF`].
    pub tf: String,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            pose: topic::POSE.into(),
            odom: topic::ODOM.into(),
            true_pose: topic::TRUE_POSE.into(),
            true_odom: topic::TRUE_ODOM.into(),
            reference: topic::REFERENCE.into(),
            thrust_cmd: topic::THRUST_CMD.into(),
            thrust: topic::THRUST.into(),
            valves: topic::VALVES.into(),
            wrench_cmd: topic::WRENCH_CMD.into(),
            tau: topic::TAU.into(),
            wrench: topic::WRENCH.into(),
            payload: topic::PAYLOAD.into(),
            bounds: topic::BOUNDS.into(),
            errors: topic::ERRORS.into(),
            gains: topic::GAINS.into(),
            mass: topic::MASS.into(),
            status: topic::STATUS.into(),
            tf: topic::TF.into(),
        }
    }
}

/// `[tf]`: the measured pose from TF messages.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct TfMap {
    /// The transform whose `child_frame_id` is this is the measured pose (when the pose
    /// topic is absent); unset: TF is not read.
    pub child_frame: Option<String>,
    /// If set, transforms of that child with another `header.frame_id` are skipped.
    pub parent_frame: Option<String>,
}

/// `[units]` of the recording's lengths and (CSV only) angles.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Units {
    /// `m`, `cm` or `mm`: positions and linear velocities of pose, odometry and TF
    /// topics and CSV columns.
    pub length: String,
    /// `rad` or `deg`: CSV heading columns (bags carry quaternions).
    pub angle: String,
}

impl Default for Units {
    fn default() -> Self {
        Units {
            length: "m".into(),
            angle: "rad".into(),
        }
    }
}

impl Units {
    /// Metres per recorded length unit.
    pub fn length_m(&self) -> Result<f64, ConfigError> {
        match self.length.as_str() {
            "m" => Ok(1.0),
            "cm" => Ok(0.01),
            "mm" => Ok(0.001),
            other => Err(ConfigError::new(
                "units.length",
                format!("{other:?}"),
                "\"m\", \"cm\" or \"mm\"",
            )),
        }
    }
    /// Radians per recorded angle unit.
    pub fn angle_rad(&self) -> Result<f64, ConfigError> {
        match self.angle.as_str() {
            "rad" => Ok(1.0),
            "deg" => Ok(std::f64::consts::PI / 180.0),
            other => Err(ConfigError::new(
                "units.angle",
                format!("{other:?}"),
                "\"rad\" or \"deg\"",
            )),
        }
    }
}

/// `[time]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeMap {
    /// Added to every time after the first row's time is subtracted (s).
    pub offset_s: f64,
    /// `stamp` (default: `header.stamp` where the message has one, else the log time)
    /// or `log` (the bag's log time for every message).
    pub source: String,
    /// A step between two rows longer than this is reported as a gap (s).
    pub max_gap_s: f64,
}

impl Default for TimeMap {
    fn default() -> Self {
        TimeMap {
            offset_s: 0.0,
            source: "stamp".into(),
            max_gap_s: 0.5,
        }
    }
}

/// `[valves]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ValveMap {
    /// The valve array has 9 elements, the first the air-bearing valve (dropped).
    pub leading_air_bearing: bool,
}

/// `[csv]`: a CSV or TSV recording.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CsvMap {
    /// Field delimiter, one character; default `,` (`\t` for `.tsv`).
    pub delimiter: Option<String>,
    /// Lines before the header line (a Vicon export's preamble).
    pub skip_lines: usize,
    /// Lines after the header line before the data (a Vicon export's units line).
    pub skip_after_header: usize,
    /// The time column (s); or a frame-number column with `frame_rate_hz`.
    pub time: String,
    /// Frames per second when `time` counts frames.
    pub frame_rate_hz: Option<f64>,
    /// The x position column (in `units.length`); default `x_m`.
    pub x: String,
    /// The y position column (in `units.length`); default `y_m`.
    pub y: String,
    /// The heading column (in `units.angle`); default `theta_rad`.
    pub theta: String,
    /// The desired x column, if recorded (in `units.length`).
    pub x_des: Option<String>,
    /// The desired y column, if recorded (in `units.length`).
    pub y_des: Option<String>,
    /// The desired heading column, if recorded (in `units.angle`).
    pub theta_des: Option<String>,
    /// Eight commanded-thrust columns (N).
    pub thrust_cmd: Option<Vec<String>>,
    /// Eight valve columns (0/1).
    pub valves: Option<Vec<String>>,
    /// Body wrench command columns `[fx, fy, tz]`.
    pub wrench_cmd: Option<Vec<String>>,
}

impl Default for CsvMap {
    fn default() -> Self {
        CsvMap {
            delimiter: None,
            skip_lines: 0,
            skip_after_header: 0,
            time: "t_s".into(),
            frame_rate_hz: None,
            x: "x_m".into(),
            y: "y_m".into(),
            theta: "theta_rad".into(),
            x_des: None,
            y_des: None,
            theta_des: None,
            thrust_cmd: None,
            valves: None,
            wrench_cmd: None,
        }
    }
}

/// `[[payload_events]]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapEvent {
    /// Time in the imported log (s).
    pub at_s: f64,
    /// `attach` or `detach`.
    pub action: String,
    /// A payload of the base scenario's `[[payloads]]`.
    pub payload: String,
}

/// Why a map file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The map file cannot be read.
    #[error("cannot read map file {path}: {reason}")]
    Read {
        /// The map file.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// The map file is not valid TOML or does not fit the schema.
    #[error("map file {path}: {reason}")]
    Parse {
        /// The map file.
        path: String,
        /// The TOML parser's message (an unknown or mistyped key).
        reason: String,
    },
    /// A value is refused.
    #[error("map file {path}: {error}")]
    Invalid {
        /// The map file.
        path: String,
        /// The key, the value and the rule.
        error: ConfigError,
    },
}

impl ImportMap {
    /// Reads and checks a map file.
    pub fn load(path: &Path) -> Result<Self, MapError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| MapError::Read {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        Self::parse(&text, &shown)
    }

    /// Parses and checks map text (`shown` names it in messages).
    pub fn parse(text: &str, shown: &str) -> Result<Self, MapError> {
        let m: ImportMap = toml::from_str(text).map_err(|e| MapError::Parse {
            path: shown.into(),
            reason: e.to_string(),
        })?;
        m.check().map_err(|error| MapError::Invalid {
            path: shown.into(),
            error,
        })?;
        Ok(m)
    }

    /// The rules of every key.
    pub fn check(&self) -> Result<(), ConfigError> {
        self.units.length_m()?;
        self.units.angle_rad()?;
        check::magnitude_at_most("time.offset_s", self.time.offset_s, 86400.0, "s")?;
        check::positive("time.max_gap_s", self.time.max_gap_s)?;
        if !matches!(self.time.source.as_str(), "stamp" | "log") {
            return Err(ConfigError::new(
                "time.source",
                format!("{:?}", self.time.source),
                "\"stamp\" or \"log\"",
            ));
        }
        if let Some(r) = self.csv.frame_rate_hz {
            check::positive_at_most("csv.frame_rate_hz", r, 1e6, "Hz")?;
        }
        if let Some(d) = &self.csv.delimiter
            && (d.len() != 1 && d != "\\t")
        {
            return Err(ConfigError::new(
                "csv.delimiter",
                format!("{d:?}"),
                "one ASCII character (or \"\\t\")",
            ));
        }
        for (key, cols, n) in [
            ("csv.thrust_cmd", &self.csv.thrust_cmd, 8),
            ("csv.valves", &self.csv.valves, 8),
            ("csv.wrench_cmd", &self.csv.wrench_cmd, 3),
        ] {
            if let Some(c) = cols.as_ref().filter(|c| c.len() != n) {
                return Err(ConfigError::new(
                    key,
                    format!("{} column names", c.len()),
                    format!("exactly {n} column names"),
                ));
            }
        }
        if let Some(c) = &self.controller
            && !matches!(c.as_str(), "blf" | "asmc" | "pd")
        {
            return Err(ConfigError::new(
                "controller",
                format!("{c:?}"),
                "\"blf\", \"asmc\" or \"pd\"",
            ));
        }
        for (k, e) in self.payload_events.iter().enumerate() {
            check::within(
                &format!("payload_events[{k}].at_s"),
                e.at_s,
                0.0,
                3600.0,
                "s",
            )?;
            if !matches!(e.action.as_str(), "attach" | "detach") {
                return Err(ConfigError::new(
                    format!("payload_events[{k}].action"),
                    format!("{:?}", e.action),
                    "\"attach\" or \"detach\"",
                ));
            }
        }
        Ok(())
    }

    /// The CSV delimiter byte for a file at `path`.
    pub fn delimiter(&self, path: &Path) -> u8 {
        match self.csv.delimiter.as_deref() {
            Some("\\t") => b'\t',
            Some(d) => d.as_bytes()[0],
            None if path.extension().and_then(|e| e.to_str()) == Some("tsv") => b'\t',
            None => b',',
        }
    }
}
