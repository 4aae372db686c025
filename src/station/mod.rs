//! The operator's station: the operator's side of the teleoperation link, between the
//! receiver and the screen (the paper's "between communication and screen modules in
//! client's application").
//!
//! Two halves, each fed inputs and the time, with no socket inside (the command line wires
//! the sockets, the HTTP/WebSocket server and the recorder):
//! * [`Station`] — per shown frame: the HRI step (edges → obstacles → force; faces →
//!   identity when a gallery is given), the overlays the page draws, the link's counters;
//!   yields a [`StationFrame`] (the page's `state` message) and the frame's layers.
//! * [`CommandGate`] — the operator's commands: the dead-man rule, the watchdogs on the page
//!   and the link, and shared control ([`assist`]); yields the datagrams for the robot.
//!
//! They run on two threads in `wavegate station`, so that a frame step of 15 ms never
//! delays an operator's command.

pub mod command;
pub mod wire;
