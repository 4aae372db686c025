//! The distance matrix: from an obstacle mask and the robot's footprint, the minimum
//! clearance, the nearest obstacle point and the direction away from it, the distances of N
//! control points on the footprint's outline to their nearest obstacle, and a polar scan of K
//! sectors around the robot shaped like a ROS `sensor_msgs/LaserScan`.
//!
//! Everything is read from one exact distance transform of the mask ([`super::distance`]).
//! Distances are in the grid's [`Units`]: pixels for an image mask, metres for a floor grid
//! ([`super::floor`]). Directions (the scan's angles, `away`, the force) are in the report's
//! [`Axes`]: the robot's base frame of REP 103 (x forward, y left, angles counter-clockwise
//! from forward) when [`RobotOptions::heading`] is given, else the grid's own axes (an
//! image's: angles from +x towards +y, clockwise on the screen), named as such. Points
//! (`nearest`, the control points) stay in grid coordinates, for pictures.
//!
//! Exactness: a point and a circle with integer centre get exact clearances (the square root
//! of an integer squared distance, minus the radius); a polygon's clearance is the smallest
//! distance from points on its outline at most half a cell apart, so it is within one cell of
//! the true one; a control point off the cell lattice is measured to the nearest obstacle of
//! the cell it falls in (within 0.71 cell).

use crate::error::{Error, Result};
use crate::plane::Plane;
use crate::robot::distance::{
    DistanceField, DistanceWorkspace, distance_transform_into, distance_transform_squared_into,
};
use crate::robot::footprint::{Footprint, Point};
use crate::robot::frames::{Axes, AxesBasis, Heading};

/// The unit of distances in a report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Units {
    /// Image pixels (no floor calibration).
    #[serde(rename = "px")]
    Pixels,
    /// Metres on the floor (through a homography).
    #[serde(rename = "m")]
    Metres,
}

impl Units {
    /// `"px"` or `"m"`.
    pub fn symbol(self) -> &'static str {
        match self {
            Units::Pixels => "px",
            Units::Metres => "m",
        }
    }
}

/// The grid the obstacle mask lives on, and how its cells map to units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridFrame {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Unit of coordinates and distances.
    pub units: Units,
    /// Side of one cell in `units` (1 for pixels).
    pub cell: f32,
    /// Coordinates, in `units`, of the centre of cell (0, 0).
    pub origin: Point,
}

impl GridFrame {
    /// An image of `width × height` pixels: one cell per pixel, pixel `(x, y)` at `(x, y)`.
    pub fn pixels(width: usize, height: usize) -> Self {
        GridFrame {
            width,
            height,
            units: Units::Pixels,
            cell: 1.0,
            origin: Point::new(0.0, 0.0),
        }
    }

    /// Grid (cell) coordinates of a point given in units.
    pub fn to_cells(&self, p: Point) -> Point {
        Point::new(
            (p.x - self.origin.x) / self.cell,
            (p.y - self.origin.y) / self.cell,
        )
    }

    /// Unit coordinates of a point given in cells.
    pub fn to_units(&self, p: Point) -> Point {
        Point::new(
            self.origin.x + p.x * self.cell,
            self.origin.y + p.y * self.cell,
        )
    }
}

/// How many control points and scan sectors a [`Robot`] measures, and which way it faces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotOptions {
    /// Control points on the footprint's outline (the paper's distance matrix). Default 16.
    pub control_points: usize,
    /// Sectors of the polar scan. Default 16 (22.5° each).
    pub sectors: usize,
    /// The robot's heading on the grid ([`Heading`]): with it the scan, `away`
    /// and the force are in the robot's base frame (REP 103); without it (the default) in the
    /// grid's own axes, and the report says so.
    pub heading: Option<Heading>,
}

impl Default for RobotOptions {
    fn default() -> Self {
        RobotOptions {
            control_points: 16,
            sectors: 16,
            heading: None,
        }
    }
}

/// The most sectors a scan may have.
pub const MAX_SECTORS: usize = 4096;

/// A polar scan around the footprint's centre, shaped like a ROS `sensor_msgs/LaserScan`:
/// `ranges[k]` is the distance to the nearest obstacle whose bearing is within half an
/// increment of `angle_min + k · angle_increment`. It is a REP 103 / REP 117 scan only when
/// `axes` is [`Axes::Base`] (a heading was given); otherwise it is a polar scan in the grid's
/// axes (image: angles from +x towards +y, clockwise on the screen), and `axes` says which.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PolarScan {
    /// The axes of the bearings.
    pub axes: Axes,
    /// Bearing of the first sector (−π).
    pub angle_min: f32,
    /// Bearing of the last sector (π − angle_increment).
    pub angle_max: f32,
    /// Angle between sectors (2π / K).
    pub angle_increment: f32,
    /// Smallest range reported (0).
    pub range_min: f32,
    /// Largest range possible: the grid's diagonal, in units.
    pub range_max: f32,
    /// Per sector, the range in the report's units (metres with a floor map); `+inf` when the
    /// sector sees no obstacle (REP 117's "no return"), written `null` in JSON, which has no
    /// infinity.
    #[serde(serialize_with = "infinite_as_null")]
    pub ranges: Vec<f32>,
}

/// Writes `+inf` (and NaN) as JSON `null`, finite values as numbers.
fn infinite_as_null<S: serde::Serializer>(
    ranges: &[f32],
    serializer: S,
) -> std::result::Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = serializer.serialize_seq(Some(ranges.len()))?;
    for r in ranges {
        seq.serialize_element(&r.is_finite().then_some(*r))?;
    }
    seq.end()
}

/// What the robot sees in one mask.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ObstacleReport {
    /// Distance from the footprint to the nearest obstacle (0 when one touches or is inside
    /// it); `None` when the mask has no obstacle.
    pub clearance: Option<f32>,
    /// Units of every distance and point.
    pub units: Units,
    /// Whether an obstacle touches or lies inside the footprint.
    pub collision: bool,
    /// The nearest obstacle point.
    pub nearest: Option<Point>,
    /// Unit vector from the nearest obstacle towards the footprint (the direction to move
    /// away), in `axes`; `None` without an obstacle or when the obstacle is at the reference
    /// point.
    pub away: Option<Point>,
    /// The axes of `away`, the scan and the force.
    pub axes: Axes,
    /// Per control point (see [`Robot::control_points`]), the distance to its nearest
    /// obstacle; `None` without an obstacle.
    pub distances: Vec<Option<f32>>,
    /// The polar scan.
    pub scan: PolarScan,
}

impl ObstacleReport {
    /// An empty report, for [`Robot::measure_into`] to fill.
    pub fn new() -> Self {
        ObstacleReport {
            clearance: None,
            units: Units::Pixels,
            collision: false,
            nearest: None,
            away: None,
            axes: Axes::Image,
            distances: Vec::new(),
            scan: PolarScan {
                axes: Axes::Image,
                angle_min: 0.0,
                angle_max: 0.0,
                angle_increment: 0.0,
                range_min: 0.0,
                range_max: 0.0,
                ranges: Vec::new(),
            },
        }
    }
}

impl Default for ObstacleReport {
    fn default() -> Self {
        Self::new()
    }
}

/// Buffers [`Robot::measure_into`] reuses from frame to frame.
#[derive(Clone, Debug, Default)]
pub struct MeasureWorkspace {
    edt: DistanceWorkspace,
    field: DistanceField,
}

impl MeasureWorkspace {
    /// An empty workspace (buffers grow on first use).
    pub fn new() -> Self {
        Self::default()
    }

    /// The distance field of the last measured mask (for pictures). Its feature transform
    /// (`nearest`) is computed for a polygon footprint only, and empty otherwise (see
    /// [`DistanceField::has_features`]); `squared` is always there.
    pub fn field(&self) -> &DistanceField {
        &self.field
    }
}

/// The robot prepared for one grid: footprint in cells, bearing, range and clearance of every
/// cell, control points and outline samples (the expensive geometry, once; per frame only
/// look-ups).
#[derive(Clone, Debug)]
pub struct Robot {
    footprint: Footprint,
    frame: GridFrame,
    centre: Point,
    options: RobotOptions,
    basis: AxesBasis,
    /// Per cell, its bearing from the centre in sector units: `(β − angle_min) / increment`,
    /// in `[0, K)`.
    position_of: Vec<f32>,
    /// Per cell, the same in units of the force's bearings: in `[0, FORCE_BEARINGS)`.
    force_position_of: Vec<f32>,
    /// The force's bearings as unit vectors `(cos, sin)` in the robot's axes (made once: the
    /// force sums along them every frame).
    force_directions: Vec<(f32, f32)>,
    /// Per cell, its distance from the centre, in cells.
    range_of: Vec<f32>,
    /// Per cell, its distance from the footprint's outline along its bearing (the range minus
    /// the footprint's extent that way, 0 inside), in cells.
    clearance_of: Vec<f32>,
    control: Vec<Point>,
    samples: Vec<Point>,
    interior: Vec<u32>,
    bearings: Vec<f32>,
}

/// A cell closer than this to the reference point (in cells) has no bearing.
const AT_CENTRE: f32 = 1e-3;

/// The bearings the force sums over (one a degree), whatever the scan's number of sectors:
/// fine enough that the sum is within a fraction of a percent of its integral, coarse enough
/// to stay cheap (a look-up and two comparisons per obstacle cell).
pub const FORCE_BEARINGS: usize = 360;

impl Robot {
    /// Prepares `footprint` (in the frame's units) on the grid `frame`; fails on a
    /// malformed footprint, one not wholly inside the grid (one rule for every shape: the
    /// point, the whole disc, every polygon vertex), or zero or too many points or sectors.
    pub fn new(footprint: &Footprint, frame: &GridFrame, options: &RobotOptions) -> Result<Self> {
        footprint.validate()?;
        if options.sectors == 0 || options.sectors > MAX_SECTORS {
            return Err(Error::Parameter {
                name: "sectors",
                value: options.sectors.to_string(),
                expected: "from 1 to 4096 sectors",
            });
        }
        if options.control_points == 0 || options.control_points > 100_000 {
            return Err(Error::Parameter {
                name: "control points",
                value: options.control_points.to_string(),
                expected: "from 1 to 100000 control points",
            });
        }
        let (w, h) = (frame.width, frame.height);
        if w == 0 || h == 0 || !(frame.cell.is_finite() && frame.cell > 0.0) {
            return Err(Error::Shape {
                what: "obstacle grid",
                expected: "at least 1x1 cells of positive size".into(),
                got: format!("{w}x{h} cells of {}", frame.cell),
            });
        }
        let cells = footprint.transformed(|p| frame.to_cells(p), 1.0 / frame.cell);
        let (lo, hi) = cells.bounds();
        let inside =
            lo.x >= -0.5 && lo.y >= -0.5 && hi.x <= w as f32 - 0.5 && hi.y <= h as f32 - 0.5;
        if !inside {
            let (ulo, uhi) = footprint.bounds();
            let (gx, gy) = (
                frame.to_units(Point::new(-0.5, -0.5)),
                frame.to_units(Point::new(w as f32 - 0.5, h as f32 - 0.5)),
            );
            return Err(Error::Parameter {
                name: "footprint",
                value: format!(
                    "x {}..{}, y {}..{} {}, outside the grid x {}..{}, y {}..{}",
                    ulo.x,
                    uhi.x,
                    ulo.y,
                    uhi.y,
                    frame.units.symbol(),
                    gx.x,
                    gy.x,
                    gx.y,
                    gy.y
                ),
                expected: "a footprint wholly inside the grid (the point, the whole disc, every \
                           polygon vertex)",
            });
        }
        let centre = cells.centre();
        let basis = AxesBasis::new(frame, options.heading);
        let k = options.sectors;
        let inc = std::f32::consts::TAU / k as f32;
        let angle_min = -std::f32::consts::PI;
        let mut position_of = vec![0f32; w * h];
        let mut force_position_of = vec![0f32; w * h];
        let force_inc = std::f32::consts::TAU / FORCE_BEARINGS as f32;
        let mut range_of = vec![0f32; w * h];
        let mut clearance_of = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let (dx, dy) = (x as f32 - centre.x, y as f32 - centre.y);
                let (ax, ay) = basis.from_grid(dx, dy);
                let i = y * w + x;
                let b = ay.atan2(ax) - angle_min;
                let p = b / inc;
                position_of[i] = if p >= k as f32 || p < 0.0 { 0.0 } else { p };
                let q = b / force_inc;
                force_position_of[i] = if q >= FORCE_BEARINGS as f32 || q < 0.0 {
                    0.0
                } else {
                    q
                };
                let r = dx.hypot(dy);
                range_of[i] = r;
                clearance_of[i] = match &cells {
                    Footprint::Point(_) => r,
                    Footprint::Circle { radius, .. } => (r - radius).max(0.0),
                    Footprint::Polygon(_) => {
                        if cells.contains(Point::new(x as f32, y as f32)) {
                            0.0
                        } else {
                            (r - cells.extent_along(dy.atan2(dx))).max(0.0)
                        }
                    }
                };
            }
        }
        let bearings: Vec<f32> = (0..k).map(|s| angle_min + s as f32 * inc).collect();
        let force_directions = (0..FORCE_BEARINGS)
            .map(|s| {
                let a = angle_min + s as f32 * force_inc;
                (a.cos(), a.sin())
            })
            .collect();
        let control = cells.outline_points(options.control_points);
        let (samples, interior) = match &cells {
            Footprint::Polygon(_) => {
                let samples = cells.outline_samples(0.5);
                let mut interior = Vec::new();
                for y in 0..h {
                    for x in 0..w {
                        if cells.contains(Point::new(x as f32, y as f32)) {
                            interior.push((y * w + x) as u32);
                        }
                    }
                }
                (samples, interior)
            }
            _ => (Vec::new(), Vec::new()),
        };
        Ok(Robot {
            footprint: cells,
            frame: *frame,
            centre,
            options: *options,
            basis,
            position_of,
            force_position_of,
            force_directions,
            range_of,
            clearance_of,
            control,
            samples,
            interior,
            bearings,
        })
    }

    /// The grid it was prepared for.
    pub fn frame(&self) -> &GridFrame {
        &self.frame
    }

    /// The footprint in grid cells.
    pub fn footprint_cells(&self) -> &Footprint {
        &self.footprint
    }

    /// The footprint's centre, in cells.
    pub fn centre_cells(&self) -> Point {
        self.centre
    }

    /// The control points on the outline, in cells (the order of `distances`).
    pub fn control_points(&self) -> &[Point] {
        &self.control
    }

    /// Per sector, its bearing in radians, in [`Robot::axes`].
    pub fn bearings(&self) -> &[f32] {
        &self.bearings
    }

    /// The axes of the scan, `away` and the force, with their unit vectors on the grid.
    pub fn axes(&self) -> &AxesBasis {
        &self.basis
    }

    /// The options it was prepared with.
    pub fn options(&self) -> &RobotOptions {
        &self.options
    }

    /// The bearings of [`Robot::sector_push_into`]'s values as unit vectors `(cos, sin)`:
    /// [`FORCE_BEARINGS`] of them, one a degree from −π, in [`Robot::axes`].
    pub fn force_directions(&self) -> &[(f32, f32)] {
        &self.force_directions
    }

    /// Per force bearing ([`Robot::force_directions`]), the strongest repulsion
    /// `magnitude(clearance)` (clearance in units) of the obstacle cells seen around it, into
    /// `out`: each obstacle cell is seen over the angle it fills from the centre (half a cell
    /// either side of its bearing, widened by one bearing's width), and counts for every
    /// bearing it overlaps with the share of that bearing's width it covers, so that the
    /// values change continuously as obstacles move and a wall leaves no gaps between
    /// bearings however near. Cells at the reference point (no bearing) are skipped.
    /// Allocates nothing once `out` has grown.
    pub fn sector_push_into(
        &self,
        mask: &Plane<u8>,
        magnitude: impl Fn(f32) -> f32,
        out: &mut Vec<f32>,
    ) {
        let k = FORCE_BEARINGS;
        out.clear();
        out.resize(k, 0.0);
        if mask.dims() != (self.frame.width, self.frame.height) {
            return;
        }
        let cell = self.frame.cell;
        let inc_bins = std::f32::consts::TAU / k as f32;
        let quarter = 0.25 * k as f32;
        for (i, _) in mask.data().iter().enumerate().filter(|(_, m)| **m != 0) {
            if self.range_of[i] < AT_CENTRE {
                continue;
            }
            let m = magnitude(self.clearance_of[i] * cell);
            if m <= 0.0 {
                continue;
            }
            // The cell seen from the centre: half a cell either side of its bearing, widened
            // by one force bearing (so that neighbouring cells overlap: no bearing falls
            // between two of them).
            let q = self.force_position_of[i];
            let half = (0.5 / (self.range_of[i] * inc_bins) + 1.0).min(quarter);
            let (a, b) = (q - half, q + half);
            let first = (a - 0.5).ceil() as isize;
            let last = (b + 0.5).floor() as isize;
            for j in first..=last {
                // The share of bearing j's width [j − ½, j + ½] the cell covers.
                let cover = ((b.min(j as f32 + 0.5) - a.max(j as f32 - 0.5)).clamp(0.0, 1.0)) * m;
                let slot = &mut out[j.rem_euclid(k as isize) as usize];
                if cover > *slot {
                    *slot = cover;
                }
            }
        }
    }

    /// Measures `mask` (nonzero = obstacle, the grid's size) into `out`; allocates nothing
    /// once the buffers have grown.
    ///
    /// ```
    /// use wavegate::Plane;
    /// use wavegate::robot::{Footprint, GridFrame, MeasureWorkspace, ObstacleReport, Point,
    ///     Robot, RobotOptions};
    /// let mask = Plane::from_fn(40, 30, |x, _| u8::from(x == 35) * 255);
    /// let footprint = Footprint::Circle { centre: Point::new(10.0, 15.0), radius: 5.0 };
    /// let robot = Robot::new(&footprint, &GridFrame::pixels(40, 30), &RobotOptions::default())?;
    /// let (mut ws, mut report) = (MeasureWorkspace::new(), ObstacleReport::new());
    /// robot.measure_into(&mask, &mut ws, &mut report)?;
    /// assert_eq!(report.clearance, Some(20.0));
    /// assert_eq!(report.away, Some(Point::new(-1.0, 0.0)));
    /// # Ok::<(), wavegate::Error>(())
    /// ```
    pub fn measure_into(
        &self,
        mask: &Plane<u8>,
        ws: &mut MeasureWorkspace,
        out: &mut ObstacleReport,
    ) -> Result<()> {
        let (w, h) = (self.frame.width, self.frame.height);
        if mask.dims() != (w, h) {
            return Err(Error::Shape {
                what: "obstacle mask",
                expected: format!("{w}x{h} (the grid the robot was prepared for)"),
                got: format!("{}x{}", mask.width(), mask.height()),
            });
        }
        // A point or a circle asks for the nearest obstacle of 1 + N cells (centre, control
        // points): found from the squared distances by a search on a circle
        // (`DistanceField::nearest_in`), cheaper than the feature transform of every pixel. A
        // polygon asks for it at every outline sample, so it takes the feature transform.
        if matches!(self.footprint, Footprint::Polygon(_)) {
            distance_transform_into(mask, &mut ws.edt, &mut ws.field)?;
        } else {
            distance_transform_squared_into(mask, &mut ws.edt, &mut ws.field)?;
        }
        let field = &ws.field;
        let cell = self.frame.cell;
        out.units = self.frame.units;
        out.axes = self.basis.axes;
        out.collision = false;
        out.clearance = None;
        out.nearest = None;
        out.away = None;

        // Clearance, nearest point, direction away.
        let found = match &self.footprint {
            Footprint::Point(c) => nearest_to(field, mask, *c).map(|(f, d)| (*c, f, d, d)),
            Footprint::Circle { centre, radius } => nearest_to(field, mask, *centre)
                .map(|(f, d)| (*centre, f, d, (d - radius).max(0.0))),
            Footprint::Polygon(_) => self.polygon_clearance(mask, field),
        };
        if let Some((from, f, d, clearance)) = found {
            out.clearance = Some(clearance * cell);
            out.collision = clearance <= 0.0;
            out.nearest = Some(self.frame.to_units(f));
            if d > 0.0 {
                let (ax, ay) = self.basis.from_grid((from.x - f.x) / d, (from.y - f.y) / d);
                out.away = Some(Point::new(ax, ay));
            }
        }

        out.distances.clear();
        for &q in &self.control {
            out.distances
                .push(nearest_to(field, mask, q).map(|(_, d)| d * cell));
        }

        // The polar scan: the nearest obstacle cell per sector.
        let k = self.options.sectors;
        let inc = std::f32::consts::TAU / k as f32;
        out.scan.ranges.clear();
        out.scan.ranges.resize(k, f32::INFINITY);
        let best = &mut out.scan.ranges;
        for (y, row) in (0..h).map(|y| (y, mask.row(y))) {
            let base = y * w;
            for (x, &m) in row.iter().enumerate() {
                if m != 0 {
                    let i = base + x;
                    // Nearest sector: round the position (K wraps to 0).
                    let s = (self.position_of[i] + 0.5) as usize % k;
                    let r = self.range_of[i];
                    if r < best[s] {
                        best[s] = r;
                    }
                }
            }
        }
        for r in best.iter_mut() {
            *r *= cell;
        }
        out.scan.axes = self.basis.axes;
        out.scan.angle_min = -std::f32::consts::PI;
        out.scan.angle_increment = inc;
        out.scan.angle_max = std::f32::consts::PI - inc;
        out.scan.range_min = 0.0;
        out.scan.range_max = (w as f32).hypot(h as f32) * cell;
        Ok(())
    }

    /// (outline point, nearest obstacle, distance, clearance), all in cells.
    fn polygon_clearance(
        &self,
        mask: &Plane<u8>,
        field: &DistanceField,
    ) -> Option<(Point, Point, f32, f32)> {
        let data = mask.data();
        let w = self.frame.width;
        let mut inside: Option<(Point, f32)> = None;
        for &i in &self.interior {
            if data[i as usize] != 0 {
                let p = Point::new((i as usize % w) as f32, (i as usize / w) as f32);
                let d = p.distance(self.centre);
                if inside.is_none_or(|(_, best)| d < best) {
                    inside = Some((p, d));
                }
            }
        }
        if let Some((p, d)) = inside {
            return Some((self.centre, p, d, 0.0));
        }
        let mut best: Option<(Point, Point, f32, f32)> = None;
        for &s in &self.samples {
            if let Some((f, d)) = nearest_to(field, mask, s)
                && best.is_none_or(|b| d < b.2)
            {
                best = Some((s, f, d, d));
            }
        }
        best
    }
}

/// The obstacle nearest to the cell `p` falls in (clamped into the grid) and its distance
/// from `p` itself: from the feature transform when the field has it, else found from the
/// squared distances and the `mask` (the same pixel either way).
fn nearest_to(field: &DistanceField, mask: &Plane<u8>, p: Point) -> Option<(Point, f32)> {
    let (w, h) = (field.width(), field.height());
    let x = (p.x.round().max(0.0) as usize).min(w.saturating_sub(1));
    let y = (p.y.round().max(0.0) as usize).min(h.saturating_sub(1));
    let f = if field.has_features() {
        field.nearest(x, y)?
    } else {
        field.nearest_in(mask, x, y)?
    };
    let f = Point::new(f.x as f32, f.y as f32);
    Some((f, p.distance(f)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measure(mask: &Plane<u8>, fp: &Footprint, opts: &RobotOptions) -> ObstacleReport {
        let robot = Robot::new(fp, &GridFrame::pixels(mask.width(), mask.height()), opts).unwrap();
        let mut report = ObstacleReport::new();
        robot
            .measure_into(mask, &mut MeasureWorkspace::new(), &mut report)
            .unwrap();
        report
    }

    /// Slow reference: the nearest obstacle to a point by scanning every pixel.
    fn brute_nearest(mask: &Plane<u8>, p: Point) -> Option<f32> {
        let mut best: Option<f32> = None;
        for y in 0..mask.height() {
            for x in 0..mask.width() {
                if mask.get(x, y) != 0 {
                    let d = p.distance(Point::new(x as f32, y as f32));
                    best = Some(best.map_or(d, |b: f32| b.min(d)));
                }
            }
        }
        best
    }

    #[test]
    fn point_and_circle_clearances_are_exact() {
        let mut state = 7u32;
        let mask = Plane::from_fn(50, 40, |_, _| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            u8::from(state >> 24 < 3) * 255
        });
        for (cx, cy) in [(3, 4), (25, 20), (46, 36)] {
            let c = Point::new(cx as f32, cy as f32);
            let want = brute_nearest(&mask, c).unwrap();
            let r = measure(&mask, &Footprint::Point(c), &RobotOptions::default());
            assert_eq!(r.clearance, Some(want));
            let circle = Footprint::Circle {
                centre: c,
                radius: 2.5,
            };
            let r = measure(&mask, &circle, &RobotOptions::default());
            assert_eq!(r.clearance, Some((want - 2.5).max(0.0)));
            assert_eq!(r.collision, want <= 2.5);
            let n = r.nearest.unwrap();
            assert_eq!(n.distance(c), want);
            for (q, d) in circle.outline_points(16).iter().zip(&r.distances) {
                let exact = brute_nearest(&mask, *q).unwrap();
                assert!(
                    (d.unwrap() - exact).abs() <= 0.75,
                    "{q:?}: {d:?} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn scan_of_a_wall_and_an_empty_mask() {
        // A wall at x = 30 and a robot at (10, 20): the sector facing +x (bearing 0) sees it at
        // 20, the one facing -x sees nothing.
        let mask = Plane::from_fn(41, 41, |x, _| u8::from(x == 30) * 255);
        let opts = RobotOptions {
            control_points: 4,
            sectors: 8,
            heading: None,
        };
        let fp = Footprint::Circle {
            centre: Point::new(10.0, 20.0),
            radius: 4.0,
        };
        let r = measure(&mask, &fp, &opts);
        assert_eq!(r.scan.ranges.len(), 8);
        assert_eq!(r.scan.angle_min, -std::f32::consts::PI);
        assert_eq!(r.scan.ranges[4], 20.0); // bearing 0
        assert_eq!(r.scan.ranges[0], f32::INFINITY); // bearing -π: no return
        assert_eq!(r.scan.axes, Axes::Image);
        assert_eq!(r.clearance, Some(16.0));
        assert_eq!(r.away, Some(Point::new(-1.0, 0.0)));
        // Control points: +x, +y, -x, -y from the centre.
        assert_eq!(r.distances[0], Some(16.0));
        assert_eq!(r.distances[2], Some(24.0));

        let empty = measure(
            &Plane::new(20, 20),
            &Footprint::Point(Point::new(5.0, 5.0)),
            &opts,
        );
        assert_eq!(empty.clearance, None);
        assert!(empty.scan.ranges.iter().all(|r| *r == f32::INFINITY));
        assert!(empty.distances.iter().all(Option::is_none));
        assert!(!empty.collision);
    }

    #[test]
    fn polygon_clearance_is_within_one_cell_and_sees_inside_hits() {
        let fp = Footprint::Polygon(vec![
            Point::new(10.0, 10.0),
            Point::new(20.0, 10.0),
            Point::new(20.0, 16.0),
            Point::new(10.0, 16.0),
        ]);
        let mask = Plane::from_fn(40, 30, |x, y| u8::from(x == 33 || y == 27) * 255);
        let r = measure(&mask, &fp, &RobotOptions::default());
        // The wall at y = 27 is 11 px below the bottom side (the one at x = 33 is 13 px away).
        assert!((r.clearance.unwrap() - 11.0).abs() <= 1.0);
        let mut hit = mask.clone();
        hit.set(15, 12, 255);
        let r = measure(&hit, &fp, &RobotOptions::default());
        assert_eq!(r.clearance, Some(0.0));
        assert!(r.collision);
        assert_eq!(r.nearest, Some(Point::new(15.0, 12.0)));
    }

    #[test]
    fn bad_robots_are_refused() {
        let frame = GridFrame::pixels(20, 10);
        let ok = RobotOptions::default();
        for (fp, opts) in [
            (Footprint::Point(Point::new(25.0, 5.0)), ok),
            (Footprint::Point(Point::new(5.0, -1.0)), ok),
            (
                Footprint::Polygon(vec![
                    Point::new(1.0, 1.0),
                    Point::new(30.0, 1.0),
                    Point::new(1.0, 5.0),
                ]),
                ok,
            ),
            (
                Footprint::Point(Point::new(5.0, 5.0)),
                RobotOptions { sectors: 0, ..ok },
            ),
            (
                Footprint::Point(Point::new(5.0, 5.0)),
                RobotOptions {
                    control_points: 0,
                    ..ok
                },
            ),
        ] {
            assert!(Robot::new(&fp, &frame, &opts).is_err(), "{fp:?} {opts:?}");
        }
        let robot = Robot::new(&Footprint::Point(Point::new(5.0, 5.0)), &frame, &ok).unwrap();
        let mut report = ObstacleReport::new();
        let wrong = Plane::new(5, 5);
        assert!(
            robot
                .measure_into(&wrong, &mut MeasureWorkspace::new(), &mut report)
                .is_err()
        );
    }
    #[test]
    fn circle_reports_equal_those_from_the_feature_transform() {
        // A circle takes the squared-only transform and finds its nearest points by search:
        // every nearest point and distance must be those the feature transform names (ties
        // included: walls at equal distances, a sparse and a dense mask).
        let mut state = 11u32;
        let masks = [
            Plane::from_fn(41, 31, |x, _| u8::from(x == 5 || x == 35) * 255),
            Plane::from_fn(41, 31, |x, y| {
                u8::from((x + y) % 9 == 0 && y % 4 == 0) * 255
            }),
            Plane::from_fn(41, 31, |_, _| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                u8::from(state >> 24 < 20) * 255
            }),
            Plane::new(41, 31),
        ];
        for mask in &masks {
            let full = crate::robot::distance::distance_transform(mask).unwrap();
            for (cx, cy) in [
                (20.0, 15.0),
                (20.4, 15.6),
                (4.0, 4.0),
                (36.5, 26.5),
                (7.5, 22.2),
            ] {
                let centre = Point::new(cx, cy);
                let circle = Footprint::Circle {
                    centre,
                    radius: 4.0,
                };
                let r = measure(mask, &circle, &RobotOptions::default());
                let want = nearest_to(&full, mask, centre);
                assert_eq!(r.nearest, want.map(|(f, _)| f), "centre {centre:?}");
                for (q, d) in circle.outline_points(16).iter().zip(&r.distances) {
                    assert_eq!(*d, nearest_to(&full, mask, *q).map(|(_, d)| d));
                }
            }
        }
    }
}
