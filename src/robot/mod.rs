//! The robot: obstacle distances from the wavelet edges and joystick force feedback.
//!
//! * [`distance`]: the exact Euclidean distance transform with its feature transform;
//! * [`mask`]: which edges are obstacles (strength and chain length);
//! * [`footprint`]: the robot's shape (point, circle, polygon);
//! * [`obstacles`]: clearance, nearest point, distance matrix, polar scan;
//! * [`floor`]: the image-to-floor homography and the bird's-eye grid (metres);
//! * [`force`]: the repulsive force law; [`smoothing`]: its One-Euro filter and rate limit;
//! * [`haptics`]: the per-frame force records of a sequence and their UDP datagram;
//! * [`step`]: all of it for one frame, allocation-free with an [`step::ObstacleWorkspace`];
//! * [`picture`]: the distance field drawn with edges, footprint, scan and force.

pub mod distance;
pub mod floor;
pub mod footprint;
pub mod force;
pub mod haptics;
pub mod mask;
pub mod obstacles;
pub mod picture;
pub mod smoothing;
pub mod step;
