//! The robot: obstacle distances from the wavelet edges and joystick force feedback.
//!
//! The entry points are re-exported here:
//! * [`ObstacleStep`]: all of it for one frame (edges → obstacle mask → floor grid → exact
//!   distance transform → clearance, distance matrix, polar scan → force), allocation-free
//!   with an [`ObstacleWorkspace`];
//! * [`distance_transform`]: the exact Euclidean distance transform with its feature
//!   transform (ties documented there);
//! * [`Footprint`] and [`RobotOptions`]: the robot's shape, its control points, scan
//!   sectors and [`Heading`]; [`Axes`]: REP 103's base frame, or the image's axes, named;
//! * [`Robot`]: clearance, nearest point, distance matrix, [`PolarScan`];
//! * [`FloorMap`]: the image-to-floor [`Homography`], the horizon and the ground-contact
//!   rule, the bird's-eye grid (metres);
//! * [`ForceOptions`]: the repulsive force law, summed over sectors, full scale at contact;
//!   [`ForceFilter`]: its One-Euro smoothing with attack and release, on measured time;
//! * [`ForceSample`] / [`HapticDatagram`]: the per-frame force records of a sequence;
//! * [`render`]: the distance field drawn with edges, footprint, scan and force.

mod distance;
mod floor;
mod footprint;
mod force;
mod frames;
mod haptics;
mod mask;
mod obstacles;
mod picture;
mod smoothing;
mod step;

pub use distance::{
    DistanceField, DistanceWorkspace, MAX_SIDE, NO_DISTANCE, NO_FEATURE, Pixel, distance_transform,
    distance_transform_into, distance_transform_squared_into,
};
pub use floor::{
    FloorExtent, FloorGridOptions, FloorMap, FloorPixel, FloorSpec, FloorWorkspace, GroundContact,
    Homography, MAX_FLOOR_CELLS,
};
pub use footprint::{Footprint, Point};
pub use force::{Combine, Force, ForceLaw, ForceOptions, ForceWorkspace};
pub use frames::{Axes, AxesBasis, Heading};
pub use haptics::{ForceSample, HapticDatagram};
pub use mask::{
    MaskStats, ObstacleMaskOptions, ObstacleMaskWorkspace, obstacle_mask_from_binary_into,
    obstacle_mask_from_edge_map_into, obstacle_mask_from_frame_into,
};
pub use obstacles::{
    FORCE_BEARINGS, GridFrame, MAX_SECTORS, MeasureWorkspace, ObstacleReport, PolarScan, Robot,
    RobotOptions, Units,
};
pub use picture::{
    ARROW, FOOTPRINT, OBSTACLE, RAY, draw_footprint, draw_force_arrow, draw_robot_force_arrow,
    ramp, render,
};
pub use smoothing::{ForceFilter, SmoothingOptions};
pub use step::{ObstacleReading, ObstacleStep, ObstacleStepOptions, ObstacleWorkspace};
