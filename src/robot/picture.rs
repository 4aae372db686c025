//! The obstacle picture: the distance field as a colour map, with the obstacle edges, the
//! robot's footprint, the scan's sector rays and the force arrow drawn over it.
//!
//! Colours: the distance from 0 (dark red: touching) through yellow and green to dark blue
//! at `colour_range` and beyond (a "turbo"-like ramp); obstacle cells white; footprint
//! magenta; one green ray per sector from the centre to the obstacle it sees; the force as a
//! cyan arrow (three pixels wide) from the centre, its length proportional to the force (full scale = a quarter of
//! the picture's smaller side).

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_hollow_circle_mut, draw_line_segment_mut};

use crate::plane::Plane;
use crate::robot::distance::{DistanceField, NO_DISTANCE};
use crate::robot::footprint::{Footprint, Point};
use crate::robot::force::Force;
use crate::robot::obstacles::Robot;
use crate::robot::step::ObstacleReading;

/// Footprint colour.
pub const FOOTPRINT: Rgb<u8> = Rgb([255, 0, 255]);
/// Sector ray colour.
pub const RAY: Rgb<u8> = Rgb([40, 220, 60]);
/// Force arrow colour.
pub const ARROW: Rgb<u8> = Rgb([0, 255, 255]);
/// Obstacle colour.
pub const OBSTACLE: Rgb<u8> = Rgb([255, 255, 255]);

/// Anchors of the colour ramp, from distance 0 to `colour_range`.
const RAMP: [[f32; 3]; 6] = [
    [122.0, 4.0, 3.0],
    [250.0, 90.0, 20.0],
    [240.0, 220.0, 50.0],
    [100.0, 240.0, 110.0],
    [30.0, 150.0, 230.0],
    [40.0, 20.0, 90.0],
];

/// The ramp's colour for `t` in [0, 1] (clamped).
pub fn ramp(t: f32) -> Rgb<u8> {
    let t = if t.is_nan() { 1.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (RAMP.len() - 1) as f32;
    let i = (s.floor() as usize).min(RAMP.len() - 2);
    let f = s - i as f32;
    let c = |k: usize| (RAMP[i][k] + f * (RAMP[i + 1][k] - RAMP[i][k])).round() as u8;
    Rgb([c(0), c(1), c(2)])
}

/// Draws the whole picture on the grid (image pixels, or floor cells with a floor map):
/// `field` and `mask` are the grid's; `colour_range` is the distance, in cells, shown at the
/// cold end of the ramp (for example the force's influence distance).
pub fn render(
    robot: &Robot,
    field: &DistanceField,
    mask: &Plane<u8>,
    reading: &ObstacleReading,
    colour_range: f32,
    max_force: f32,
) -> RgbImage {
    let (w, h) = (field.width() as u32, field.height() as u32);
    let range = if colour_range > 0.0 {
        colour_range
    } else {
        1.0
    };
    let mut img = RgbImage::from_fn(w, h, |x, y| {
        let (x, y) = (x as usize, y as usize);
        if mask.get(x, y) != 0 {
            return OBSTACLE;
        }
        match field.squared.get(x, y) {
            NO_DISTANCE => ramp(1.0),
            d => ramp((d as f32).sqrt() / range),
        }
    });
    let c = robot.centre_cells();
    let cell = robot.frame().cell;
    for (&a, &r) in robot.bearings().iter().zip(&reading.report.scan.ranges) {
        if r.is_finite() {
            let r = r / cell;
            // The sector's bearing is in the robot's axes: back to the grid.
            let (gx, gy) = robot.axes().to_grid(a.cos(), a.sin());
            let end = (c.x + r * gx, c.y + r * gy);
            draw_line_segment_mut(&mut img, (c.x, c.y), end, RAY);
        }
    }
    draw_footprint(&mut img, robot.footprint_cells());
    let length = 0.25 * w.min(h) as f32;
    draw_robot_force_arrow(&mut img, robot, reading.force, max_force, length);
    img
}

/// Draws `force` (in `robot`'s axes, the base frame included) as an arrow from the robot's
/// centre on its grid, `length` pixels long at `max_force`.
pub fn draw_robot_force_arrow(
    img: &mut RgbImage,
    robot: &Robot,
    force: Force,
    max_force: f32,
    length: f32,
) {
    let (gx, gy) = robot.axes().to_grid(force.fx, force.fy);
    let grid = Force::new(gx, gy, force.axes);
    draw_force_arrow(img, robot.centre_cells(), grid, max_force, length);
}

/// Draws a footprint's outline (a point as a small cross).
pub fn draw_footprint(img: &mut RgbImage, footprint: &Footprint) {
    match footprint {
        Footprint::Point(p) => {
            draw_line_segment_mut(img, (p.x - 3.0, p.y), (p.x + 3.0, p.y), FOOTPRINT);
            draw_line_segment_mut(img, (p.x, p.y - 3.0), (p.x, p.y + 3.0), FOOTPRINT);
        }
        Footprint::Circle { centre, radius } => {
            let c = (centre.x.round() as i32, centre.y.round() as i32);
            draw_hollow_circle_mut(img, c, radius.round().max(1.0) as i32, FOOTPRINT);
        }
        Footprint::Polygon(v) => {
            for i in 0..v.len() {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                draw_line_segment_mut(img, (a.x, a.y), (b.x, b.y), FOOTPRINT);
            }
        }
    }
}

/// Draws `force`, its components taken in the picture's own axes (x right, y down), as an
/// arrow from `from`, `length` pixels long at `max_force` (for other pictures too, such as
/// annotated camera frames); a force in a robot's base frame goes through
/// [`draw_robot_force_arrow`].
pub fn draw_force_arrow(
    img: &mut RgbImage,
    from: Point,
    force: Force,
    max_force: f32,
    length: f32,
) {
    if !(force.magnitude > 0.0 && max_force > 0.0) {
        return;
    }
    let scale = length / max_force;
    let tip = (from.x + force.fx * scale, from.y + force.fy * scale);
    let (ux, uy) = (force.fx / force.magnitude, force.fy / force.magnitude);
    for o in [-1.0f32, 0.0, 1.0] {
        // Three parallel strokes, offset across the arrow.
        let (ox, oy) = (-uy * o, ux * o);
        draw_line_segment_mut(
            img,
            (from.x + ox, from.y + oy),
            (tip.0 + ox, tip.1 + oy),
            ARROW,
        );
    }
    let head = (0.3 * force.magnitude * scale).clamp(3.0, 12.0);
    for side in [-1.0f32, 1.0] {
        let (px, py) = (-uy * side, ux * side);
        let end = (
            tip.0 - head * ux + 0.5 * head * px,
            tip.1 - head * uy + 0.5 * head * py,
        );
        draw_line_segment_mut(img, tip, end, ARROW);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_and_clamps() {
        assert_eq!(ramp(0.0), Rgb([122, 4, 3]));
        assert_eq!(ramp(1.0), Rgb([40, 20, 90]));
        assert_eq!(ramp(7.0), ramp(1.0));
        assert_eq!(ramp(-1.0), ramp(0.0));
        assert_eq!(ramp(f32::NAN), ramp(1.0));
    }
}
