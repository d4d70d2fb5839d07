//! ROS 2 front ends of the Slider twin over DDS (ros2-client on RustDDS: no ROS
//! installation): [`bridge`], the twin as a stand-in for the table (pose out, commands
//! in, a normal run directory), and [`node`], one of the twin's controllers as a ROS 2
//! node that drives a table (or a bridge). Both speak the interface of
//! [`slider_record::ros`] (topics, message types in ROS 2 field order) with the QoS of
//! [`dds`]; incoming messages are checked by [`command`] before anything is applied.

#![warn(missing_docs)]

pub mod bridge;
pub mod command;
pub mod dds;
pub mod node;
