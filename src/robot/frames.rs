//! The axes robot values are given in: the robot's base frame of ROS REP 103 (x forward, y
//! left, angles counter-clockwise from forward) when its heading is known, else the grid's
//! own axes (an image's x right / y down, or the floor's X / Y), named as such.
//!
//! The heading is the robot's yaw on the grid: the angle of its forward axis,
//! counter-clockwise as seen from above, from the grid's +x axis. An image grid is taken as
//! the view from above as shown on the screen (a camera looking down, picture not mirrored):
//! counter-clockwise on the screen turns from +x (right) towards −y (up), so a heading of 90°
//! points up the image. A floor grid (metres, from a homography) is right-handed with Z up:
//! counter-clockwise turns from +X towards +Y, so a heading of 90° points along +Y.

use crate::error::{Error, Result};
use crate::robot::footprint::Point;
use crate::robot::obstacles::{GridFrame, Units};

/// Which axes a vector, an angle or a scan is expressed in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Axes {
    /// The robot's base frame (REP 103): x forward, y left, angles counter-clockwise from
    /// forward. Needs the robot's heading.
    #[serde(rename = "base")]
    Base,
    /// Image axes (no heading given): x right, y down, angles from +x towards +y (clockwise
    /// on the screen).
    #[serde(rename = "image")]
    Image,
    /// Floor axes (no heading given): the homography's X and Y in metres, angles from +X
    /// towards +Y.
    #[serde(rename = "floor")]
    Floor,
}

/// The robot's heading on the grid (see the module docs), in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heading {
    radians: f32,
}

impl Heading {
    /// A heading of `degrees` (counter-clockwise from the grid's +x axis, seen from above);
    /// fails when it is not finite.
    pub fn from_degrees(degrees: f32) -> Result<Self> {
        if !degrees.is_finite() {
            return Err(Error::Parameter {
                name: "heading",
                value: degrees.to_string(),
                expected: "a finite angle in degrees",
            });
        }
        Ok(Heading {
            radians: degrees.to_radians(),
        })
    }

    /// The yaw in radians.
    pub fn radians(self) -> f32 {
        self.radians
    }
}

/// The output axes of a grid: their unit vectors in grid coordinates, so that a grid vector
/// `g` has the components `(g · ex, g · ey)` in them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxesBasis {
    /// Which axes.
    pub axes: Axes,
    /// The first axis (forward in the base frame), in grid coordinates.
    pub ex: Point,
    /// The second axis (left in the base frame), in grid coordinates.
    pub ey: Point,
}

impl AxesBasis {
    /// The base frame for `heading`, or the grid's own axes without one.
    pub fn new(frame: &GridFrame, heading: Option<Heading>) -> Self {
        let image = frame.units == Units::Pixels;
        let Some(h) = heading else {
            return AxesBasis {
                axes: if image { Axes::Image } else { Axes::Floor },
                ex: Point::new(1.0, 0.0),
                ey: Point::new(0.0, 1.0),
            };
        };
        let (s, c) = h.radians().sin_cos();
        let (ex, ey) = if image {
            // Counter-clockwise on the screen is towards −y: forward (c, −s), left (−s, −c).
            (Point::new(c, -s), Point::new(-s, -c))
        } else {
            (Point::new(c, s), Point::new(-s, c))
        };
        AxesBasis {
            axes: Axes::Base,
            ex,
            ey,
        }
    }

    /// The components of the grid vector `(gx, gy)` in these axes.
    pub fn from_grid(&self, gx: f32, gy: f32) -> (f32, f32) {
        (
            gx * self.ex.x + gy * self.ex.y,
            gx * self.ey.x + gy * self.ey.y,
        )
    }

    /// The grid vector of the components `(ax, ay)` in these axes.
    pub fn to_grid(&self, ax: f32, ay: f32) -> (f32, f32) {
        (
            ax * self.ex.x + ay * self.ey.x,
            ax * self.ex.y + ay * self.ey.y,
        )
    }

    /// The fallback push when nothing says which way is away (see
    /// [`crate::robot::ForceOptions::force_into`]): backwards in the base frame; towards the camera without a
    /// heading (down the image, −Y on the floor).
    pub fn backwards(&self) -> (f32, f32) {
        match self.axes {
            Axes::Base => (-1.0, 0.0),
            Axes::Image => (0.0, 1.0),
            Axes::Floor => (0.0, -1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f32, f32), b: (f32, f32)) -> bool {
        (a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).abs() < 1e-6
    }

    #[test]
    fn rep103_axes_of_an_image_and_a_floor() {
        // A robot facing up the image: up is +x (forward), left on the screen is +y.
        let image = GridFrame::pixels(10, 10);
        let b = AxesBasis::new(&image, Some(Heading::from_degrees(90.0).unwrap()));
        assert_eq!(b.axes, Axes::Base);
        assert!(close(b.from_grid(0.0, -1.0), (1.0, 0.0)), "up is forward");
        assert!(
            close(b.from_grid(-1.0, 0.0), (0.0, 1.0)),
            "screen left is left"
        );
        assert!(
            close(b.from_grid(1.0, 0.0), (0.0, -1.0)),
            "screen right is right"
        );
        assert!(close(b.to_grid(1.0, 0.0), (0.0, -1.0)));
        // Facing right: forward is +x, left is up (−y).
        let b = AxesBasis::new(&image, Some(Heading::from_degrees(0.0).unwrap()));
        assert!(close(b.from_grid(0.0, -1.0), (0.0, 1.0)));
        // A floor grid facing +Y: +Y forward, −X left.
        let floor = GridFrame {
            units: Units::Metres,
            ..GridFrame::pixels(10, 10)
        };
        let b = AxesBasis::new(&floor, Some(Heading::from_degrees(90.0).unwrap()));
        assert!(close(b.from_grid(0.0, 1.0), (1.0, 0.0)));
        assert!(close(b.from_grid(-1.0, 0.0), (0.0, 1.0)));
        // No heading: the grid's own axes, named.
        assert_eq!(AxesBasis::new(&image, None).axes, Axes::Image);
        assert_eq!(AxesBasis::new(&floor, None).axes, Axes::Floor);
        assert!(close(
            AxesBasis::new(&floor, None).from_grid(0.3, -2.0),
            (0.3, -2.0)
        ));
        assert!(Heading::from_degrees(f32::NAN).is_err());
    }
}
