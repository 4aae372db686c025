//! The whole obstacle step of one frame: edges → obstacle mask → (floor grid) → exact distance
//! transform → clearance, distance matrix and scan → force, with every buffer kept by the
//! caller in an [`ObstacleWorkspace`] so that a frame allocates nothing once warmed up.
//!
//! Three entries share the tail: from the grey frame ([`ObstacleStep::from_frame_into`]),
//! from an edge map the caller already computed ([`ObstacleStep::from_edge_map_into`], so
//! that a loop running one wavelet transform per frame feeds its edges here), or from binary
//! edges and their strength ([`ObstacleStep::from_binary_into`]).

use crate::edges::EdgeMap;
use crate::error::{Error, Result};
use crate::plane::Plane;
use crate::robot::floor::{FloorMap, FloorWorkspace};
use crate::robot::footprint::Footprint;
use crate::robot::force::{Force, ForceOptions, ForceWorkspace};
use crate::robot::frames::Axes;
use crate::robot::mask::{
    MaskStats, ObstacleMaskOptions, ObstacleMaskWorkspace, obstacle_mask_from_binary_into,
    obstacle_mask_from_edge_map_into, obstacle_mask_from_frame_into,
};
use crate::robot::obstacles::{GridFrame, MeasureWorkspace, ObstacleReport, Robot, RobotOptions};

/// Every setting of the obstacle step.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ObstacleStepOptions {
    /// Which edges are obstacles.
    pub mask: ObstacleMaskOptions,
    /// Control points and scan sectors.
    pub robot: RobotOptions,
    /// The force law (its distances in the grid's units).
    pub force: ForceOptions,
}

/// The result of one frame: the obstacle report, the raw (unsmoothed) force and what the
/// mask kept. Serialises as the report's fields plus `force` and `mask`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ObstacleReading {
    /// Clearance, nearest point, distance matrix and scan.
    #[serde(flatten)]
    pub report: ObstacleReport,
    /// The force of this frame alone (smooth it over frames with
    /// [`crate::robot::ForceFilter`]).
    pub force: Force,
    /// Edge and obstacle pixel counts (in the image).
    pub mask: MaskStats,
}

impl ObstacleReading {
    /// An empty reading, for the `_into` entries to fill.
    pub fn new() -> Self {
        ObstacleReading {
            report: ObstacleReport::new(),
            force: Force::zero(Axes::Image),
            mask: MaskStats::default(),
        }
    }
}

impl Default for ObstacleReading {
    fn default() -> Self {
        Self::new()
    }
}

/// Buffers of the obstacle step, kept by the caller across frames, and the force's memory of
/// the last direction it pushed (for the force at contact): one workspace per robot.
#[derive(Clone, Debug)]
pub struct ObstacleWorkspace {
    mask_ws: ObstacleMaskWorkspace,
    mask: Plane<u8>,
    floor_mask: Plane<u8>,
    floor: FloorWorkspace,
    measure: MeasureWorkspace,
    force: ForceWorkspace,
}

impl Default for ObstacleWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl ObstacleWorkspace {
    /// An empty workspace (buffers grow on the first frame).
    pub fn new() -> Self {
        ObstacleWorkspace {
            mask_ws: ObstacleMaskWorkspace::new(),
            mask: Plane::new(0, 0),
            floor_mask: Plane::new(0, 0),
            floor: FloorWorkspace::new(),
            measure: MeasureWorkspace::new(),
            force: ForceWorkspace::new(),
        }
    }

    /// The obstacle mask of the last frame, in the image (0/255).
    pub fn image_mask(&self) -> &Plane<u8> {
        &self.mask
    }

    /// The obstacle mask the distances were measured on: the floor grid's with a floor map,
    /// else the image's.
    pub fn grid_mask(&self, step: &ObstacleStep) -> &Plane<u8> {
        if step.floor.is_some() {
            &self.floor_mask
        } else {
            &self.mask
        }
    }

    /// The force's state: the last direction pushed (the force at contact uses it).
    pub fn force_state(&mut self) -> &mut ForceWorkspace {
        &mut self.force
    }

    /// The distance field of the last frame (on the grid).
    pub fn field(&self) -> &crate::robot::distance::DistanceField {
        self.measure.field()
    }
}

/// The prepared obstacle step for one image size, footprint and calibration.
#[derive(Clone, Debug)]
pub struct ObstacleStep {
    options: ObstacleStepOptions,
    floor: Option<FloorMap>,
    robot: Robot,
    image: (usize, usize),
}

impl ObstacleStep {
    /// Prepares the step for `width × height` frames. Without `floor`, `footprint` is in
    /// image pixels and distances in pixels; with it, `footprint` is in metres on the floor
    /// and distances in metres.
    pub fn new(
        footprint: &Footprint,
        width: usize,
        height: usize,
        floor: Option<FloorMap>,
        options: &ObstacleStepOptions,
    ) -> Result<Self> {
        options.mask.validate()?;
        options.force.validate()?;
        let frame = match &floor {
            Some(f) => {
                if f.image_size() != (width, height) {
                    return Err(Error::Shape {
                        what: "floor map image size",
                        expected: format!("{width}x{height}"),
                        got: format!("{}x{}", f.image_size().0, f.image_size().1),
                    });
                }
                *f.grid()
            }
            None => GridFrame::pixels(width, height),
        };
        let robot = Robot::new(footprint, &frame, &options.robot)?;
        Ok(ObstacleStep {
            options: options.clone(),
            floor,
            robot,
            image: (width, height),
        })
    }

    /// The prepared robot (grid, footprint in cells, control points, bearings).
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The floor map, when distances are metric.
    pub fn floor(&self) -> Option<&FloorMap> {
        self.floor.as_ref()
    }

    /// The settings.
    pub fn options(&self) -> &ObstacleStepOptions {
        &self.options
    }

    /// One frame from the grey image.
    pub fn from_frame_into(
        &self,
        grey: &Plane<u8>,
        ws: &mut ObstacleWorkspace,
        out: &mut ObstacleReading,
    ) -> Result<()> {
        self.check_size("frame", grey.dims())?;
        out.mask =
            obstacle_mask_from_frame_into(grey, &self.options.mask, &mut ws.mask_ws, &mut ws.mask)?;
        self.finish(ws, out)
    }

    /// One frame from its already computed edge map (for example the wavelet edges a caller
    /// computed for other uses of the same frame).
    pub fn from_edge_map_into(
        &self,
        map: &EdgeMap,
        ws: &mut ObstacleWorkspace,
        out: &mut ObstacleReading,
    ) -> Result<()> {
        self.check_size("edge map", map.strength.dims())?;
        out.mask = obstacle_mask_from_edge_map_into(
            map,
            &self.options.mask,
            &mut ws.mask_ws,
            &mut ws.mask,
        )?;
        self.finish(ws, out)
    }

    /// One frame from already computed binary edges (nonzero = edge) and their strength.
    pub fn from_binary_into(
        &self,
        binary: &Plane<u8>,
        strength: &Plane<f32>,
        ws: &mut ObstacleWorkspace,
        out: &mut ObstacleReading,
    ) -> Result<()> {
        self.check_size("binary edges", binary.dims())?;
        out.mask = obstacle_mask_from_binary_into(
            binary,
            strength,
            &self.options.mask,
            &mut ws.mask_ws,
            &mut ws.mask,
        )?;
        self.finish(ws, out)
    }

    fn check_size(&self, what: &'static str, dims: (usize, usize)) -> Result<()> {
        if dims != self.image {
            return Err(Error::Shape {
                what,
                expected: format!(
                    "{}x{} (the size the step was prepared for)",
                    self.image.0, self.image.1
                ),
                got: format!("{}x{}", dims.0, dims.1),
            });
        }
        Ok(())
    }

    fn finish(&self, ws: &mut ObstacleWorkspace, out: &mut ObstacleReading) -> Result<()> {
        let grid = match &self.floor {
            Some(f) => {
                f.warp_into(&ws.mask, &mut ws.floor, &mut ws.floor_mask)?;
                &ws.floor_mask
            }
            None => &ws.mask,
        };
        self.robot
            .measure_into(grid, &mut ws.measure, &mut out.report)?;
        out.force = self
            .options
            .force
            .force_into(&out.report, &self.robot, grid, &mut ws.force);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::footprint::Point;

    #[test]
    fn a_wall_in_a_frame_pushes_the_robot_away() {
        // A bright region right of x = 60: its edge is a wall 30 px right of the robot.
        let frame = Plane::from_fn(96, 64, |x, _| if x >= 60 { 210u8 } else { 40 });
        let fp = Footprint::Circle {
            centre: Point::new(30.0, 32.0),
            radius: 8.0,
        };
        let step = ObstacleStep::new(&fp, 96, 64, None, &ObstacleStepOptions::default()).unwrap();
        let (mut ws, mut out) = (ObstacleWorkspace::new(), ObstacleReading::new());
        step.from_frame_into(&frame, &mut ws, &mut out).unwrap();
        let c = out.report.clearance.unwrap();
        // The edge is marked on the column just left of the step (59) or at it.
        assert!((21.0..=22.0).contains(&c), "clearance {c}");
        assert!(
            out.force.fx < 0.0 && out.force.fy.abs() < 0.01 && out.force.magnitude > 0.0,
            "{:?}",
            out.force
        );
        // The same through the edge-map entry.
        let map =
            crate::edges::wavelet_edges::wavelet_edges(&frame, &step.options().mask.edges).unwrap();
        let mut again = ObstacleReading::new();
        step.from_edge_map_into(&map, &mut ws, &mut again).unwrap();
        assert_eq!(again, out);
        assert!(
            step.from_frame_into(&Plane::new(10, 10), &mut ws, &mut out)
                .is_err()
        );
    }
}
