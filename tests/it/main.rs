//! All integration tests in one binary (one link, one run); one module per area.

mod browser;
mod bsds;
mod checkpoint;
mod classical;
mod cli_edges;
mod cli_output;
mod faces;
mod hri;
mod metrics;
mod predict;
mod readme;
mod record;
mod robot;
mod robot_cmd;
#[cfg(feature = "ros2")]
mod ros2;
mod scenes;
mod shared;
mod station;
mod station_page;
mod subspace;
mod teleop;
mod teleop_wire;
mod wavelet;
