//! Inverse perspective mapping: an image-to-floor homography carries the obstacle mask onto a
//! bird's-eye floor grid of square cells, so that distances come out in metres.
//!
//! Conventions: pixel `(x, y)` is the point `(x, y)` of the image (the centre of that pixel,
//! as OpenCV's `findHomography` and `warpPerspective` take it); the homography `H` maps it to
//! the floor point `(X, Y) = (h₀x + h₁y + h₂, h₃x + h₄y + h₅) / (h₆x + h₇y + h₈)` in metres.
//! Cell `(i, j)` of the grid is the square of side `cell` whose centre is
//! `(x_min + (i + ½)·cell, y_min + (j + ½)·cell)`: grid columns follow the floor's X, rows
//! its Y. The floor frame is taken as right-handed with Z up (seen from above, +X turns
//! counter-clockwise to +Y), as [`crate::robot::frames`] needs for the robot's heading.
//!
//! # The camera's side of the horizon
//! `H` and `−H` are the same map; which sign is "in front of the camera" (w > 0) is decided
//! at a pixel known to see the floor ([`FloorPixel`], by default the bottom centre of the
//! image: a downward camera sees floor everywhere, a forward one at the bottom). Pixels on
//! or above the horizon line (w ≤ 0) are clipped: they have no floor point. With the horizon
//! in view the image's floor footprint is unbounded, so the grid needs a rectangle
//! ([`FloorExtent::Rect`]), which may hold the robot even where the camera does not see
//! (nothing is known there: no obstacle).
//!
//! # Ground contact
//! The homography is only right for points on the floor. An obstacle's edges above its foot
//! (a table's top) would be projected beyond it, reported farther than its foot: the unsafe
//! direction. With [`GroundContact::LowestInColumn`] only the lowest obstacle pixel of each
//! image column (below the horizon) is projected: where the obstacle meets the floor, the
//! nearest point along that column's ray. [`GroundContact::Auto`] (the default) takes it for
//! a perspective homography and projects every pixel for an affine one (a camera looking
//! straight down, where every obstacle pixel is where it is).
//!
//! The warp marks a cell when an obstacle pixel's centre falls in it (forward: no gaps where
//! pixels are larger than cells, in the distance) or when the pixel nearest to the cell's
//! centre is an obstacle (inverse: no gaps where cells are larger than pixels, nearby). Both
//! look-ups are computed once, in [`FloorMap::new`]; a frame's warp is two passes of table
//! look-ups.

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::plane::Plane;
use crate::robot::footprint::Point;
use crate::robot::obstacles::{GridFrame, Units};

/// Cell index of a pixel (or pixel index of a cell) that has none: on or above the horizon.
const NONE: u32 = u32::MAX;

/// Cell index of a pixel below the horizon whose floor point lies outside the grid.
const OUTSIDE: u32 = u32::MAX - 1;

/// A pixel on the horizon: |w| below this fraction of the largest |w| at the image corners.
const HORIZON: f64 = 1e-9;

/// The largest floor grid, in cells (16 million: 4096 × 4096).
pub const MAX_FLOOR_CELLS: usize = 1 << 24;

/// An image-to-floor homography (3×3, row-major), validated: finite and non-singular.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography {
    forward: Matrix3<f64>,
    inverse: Matrix3<f64>,
}

impl Homography {
    /// Builds it from nine row-major coefficients; fails when one is not finite or the matrix
    /// is singular (its determinant below 1e-12 of the cube of its largest coefficient).
    pub fn new(h: [f64; 9]) -> Result<Self> {
        let described = || {
            h.iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        };
        if h.iter().any(|v| !v.is_finite()) {
            return Err(Error::Parameter {
                name: "homography",
                value: described(),
                expected: "nine finite numbers",
            });
        }
        // H and −H are the same map; provisionally take the sign that gives w > 0 at the
        // image origin; `FloorMap::new` re-orients it at a pixel known to see the floor
        // (`oriented_at`), which is what decides for a forward camera.
        let sign = if h[8] < 0.0 { -1.0 } else { 1.0 };
        let forward = Matrix3::from_row_slice(&h) * sign;
        let scale = h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let det = forward.determinant();
        if scale == 0.0 || det.abs() <= 1e-12 * scale.powi(3) {
            return Err(Error::Parameter {
                name: "homography",
                value: described(),
                expected: "an invertible 3x3 matrix (this one is singular)",
            });
        }
        let inverse = forward.try_inverse().ok_or_else(|| Error::Parameter {
            name: "homography",
            value: described(),
            expected: "an invertible 3x3 matrix (this one is singular)",
        })?;
        Ok(Homography { forward, inverse })
    }

    /// Parses nine numbers separated by white space, commas or semicolons (a row-major
    /// matrix, as `numpy.savetxt` writes it), `#` starting a comment line; `name` names the
    /// source in errors.
    pub fn parse(text: &str, name: &std::path::Path) -> Result<Self> {
        let mut values = Vec::with_capacity(9);
        for line in text.lines() {
            let line = line.split('#').next().unwrap_or("");
            for token in line.split(|c: char| c.is_whitespace() || c == ',' || c == ';') {
                let token = token.trim_matches(|c| c == '[' || c == ']');
                if token.is_empty() {
                    continue;
                }
                let v: f64 = token.parse().map_err(|_| Error::Corrupt {
                    path: name.to_path_buf(),
                    reason: format!("{token:?} is not a number (expected nine numbers)"),
                })?;
                values.push(v);
            }
        }
        let h: [f64; 9] = values.as_slice().try_into().map_err(|_| Error::Corrupt {
            path: name.to_path_buf(),
            reason: format!(
                "holds {} numbers, expected nine (a 3x3 matrix)",
                values.len()
            ),
        })?;
        Homography::new(h).map_err(|e| Error::Corrupt {
            path: name.to_path_buf(),
            reason: e.to_string(),
        })
    }

    /// This homography with the sign that puts image point `(x, y)` in front of the camera
    /// (w > 0): that point is known to see the floor. Fails when it lies on the horizon.
    pub fn oriented_at(&self, x: f64, y: f64) -> Result<Self> {
        let w = (self.forward * Vector3::new(x, y, 1.0)).z;
        let scale = self.forward.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let size = 1.0 + x.abs() + y.abs();
        if !w.is_finite() || w.abs() <= HORIZON * scale * size {
            return Err(Error::Parameter {
                name: "floor pixel",
                value: format!("({x}, {y}), on the homography's horizon"),
                expected: "a pixel that sees the floor, below the horizon",
            });
        }
        if w > 0.0 {
            return Ok(*self);
        }
        Ok(Homography {
            forward: -self.forward,
            inverse: -self.inverse,
        })
    }

    /// Whether the homography is affine (no perspective: a camera looking straight down).
    pub fn is_affine(&self) -> bool {
        let f = &self.forward;
        let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        f[(2, 0)].abs() <= 1e-12 * scale && f[(2, 1)].abs() <= 1e-12 * scale
    }

    /// The floor point of image point `(x, y)`; `None` on or beyond the horizon.
    pub fn image_to_floor(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        apply(&self.forward, x, y)
    }

    /// The image point of floor point `(x, y)`; `None` when it is behind the camera.
    pub fn floor_to_image(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        apply(&self.inverse, x, y)
    }
}

fn apply(m: &Matrix3<f64>, x: f64, y: f64) -> Option<(f64, f64)> {
    let v = m * Vector3::new(x, y, 1.0);
    // Points at or beyond the horizon (w ≤ 0, with the sign convention of a camera looking
    // down at the floor) have no floor image.
    (v.z > 1e-12).then(|| (v.x / v.z, v.y / v.z))
}

/// The floor grid's cell size and extent, the pixel that decides the horizon's side and
/// the ground-contact rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorGridOptions {
    /// Side of one square cell, in metres (positive).
    pub cell: f64,
    /// Which part of the floor the grid covers.
    pub extent: FloorExtent,
    /// A pixel known to see the floor (decides which side of the horizon is floor).
    pub floor_pixel: FloorPixel,
    /// Which obstacle pixels are projected.
    pub contact: GroundContact,
}

impl FloorGridOptions {
    /// Cells of `cell` metres over `extent`, the bottom-centre pixel as the floor pixel,
    /// [`GroundContact::Auto`].
    pub fn new(cell: f64, extent: FloorExtent) -> Self {
        FloorGridOptions {
            cell,
            extent,
            floor_pixel: FloorPixel::BottomCentre,
            contact: GroundContact::Auto,
        }
    }
}

/// A pixel known to see the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FloorPixel {
    /// The bottom centre of the image (any upright camera that sees the floor at all).
    BottomCentre,
    /// A given pixel.
    At {
        /// Column.
        x: f64,
        /// Row.
        y: f64,
    },
}

/// Which obstacle pixels the warp projects onto the floor (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GroundContact {
    /// [`GroundContact::LowestInColumn`] for a perspective homography,
    /// [`GroundContact::EveryPixel`] for an affine one.
    Auto,
    /// Only the lowest obstacle pixel of each image column, below the horizon.
    LowestInColumn,
    /// Every obstacle pixel below the horizon.
    EveryPixel,
}

/// Which part of the floor the grid covers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FloorExtent {
    /// The bounding box of the image's floor footprint (the four image corners, which must
    /// all lie below the horizon: with the horizon in view, give a rectangle).
    Image,
    /// A given rectangle of the floor, in metres.
    Rect {
        /// Smallest X.
        x_min: f64,
        /// Smallest Y.
        y_min: f64,
        /// Largest X.
        x_max: f64,
        /// Largest Y.
        y_max: f64,
    },
}

/// A floor map before the image size is known: the homography and the grid's settings
/// (what a loop keeps until its first frame, then [`FloorSpec::map`]s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorSpec {
    /// Image to floor.
    pub homography: Homography,
    /// The grid.
    pub grid: FloorGridOptions,
}

impl FloorSpec {
    /// The floor map of `width × height` images.
    pub fn map(&self, width: usize, height: usize) -> Result<FloorMap> {
        FloorMap::new(&self.homography, width, height, &self.grid)
    }
}

/// The prepared warp of one image size onto one floor grid.
#[derive(Clone, Debug)]
pub struct FloorMap {
    homography: Homography,
    image: (usize, usize),
    grid: GridFrame,
    /// Per image pixel, the cell its centre falls in.
    cell_of_pixel: Vec<u32>,
    /// Per cell, the image pixel nearest to its centre.
    pixel_of_cell: Vec<u32>,
    /// The ground-contact rule, resolved.
    lowest_only: bool,
}

/// What [`FloorMap::warp_into`] reuses from frame to frame: the contact row of each column.
#[derive(Clone, Debug, Default)]
pub struct FloorWorkspace {
    lowest: Vec<u32>,
}

impl FloorWorkspace {
    /// An empty workspace (it grows on first use).
    pub fn new() -> Self {
        Self::default()
    }
}

impl FloorMap {
    /// Prepares the warp of `width × height` images with `homography` onto the grid of
    /// `options` (the expensive part, once).
    pub fn new(
        homography: &Homography,
        width: usize,
        height: usize,
        options: &FloorGridOptions,
    ) -> Result<Self> {
        let cell = options.cell;
        if !(cell.is_finite() && cell > 0.0) {
            return Err(Error::Parameter {
                name: "floor cell",
                value: cell.to_string(),
                expected: "a positive cell size in metres",
            });
        }
        if width == 0 || height == 0 {
            return Err(Error::Shape {
                what: "image for the floor map",
                expected: "at least 1x1 pixels".into(),
                got: format!("{width}x{height}"),
            });
        }
        let (px, py) = match options.floor_pixel {
            FloorPixel::BottomCentre => (((width - 1) / 2) as f64, (height - 1) as f64),
            FloorPixel::At { x, y } => (x, y),
        };
        let homography = &homography.oriented_at(px, py)?;
        let lowest_only = match options.contact {
            GroundContact::Auto => !homography.is_affine(),
            GroundContact::LowestInColumn => true,
            GroundContact::EveryPixel => false,
        };
        let (x_min, y_min, x_max, y_max) = match options.extent {
            FloorExtent::Rect {
                x_min,
                y_min,
                x_max,
                y_max,
            } => {
                let finite = [x_min, y_min, x_max, y_max].iter().all(|v| v.is_finite());
                if !(finite && x_max > x_min && y_max > y_min) {
                    return Err(Error::Parameter {
                        name: "floor extent",
                        value: format!("x {x_min}..{x_max}, y {y_min}..{y_max}"),
                        expected: "finite ranges with min < max",
                    });
                }
                (x_min, y_min, x_max, y_max)
            }
            FloorExtent::Image => {
                let (w, h) = ((width - 1) as f64, (height - 1) as f64);
                let mut b = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
                for (x, y) in [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)] {
                    let (fx, fy) =
                        homography
                            .image_to_floor(x, y)
                            .ok_or_else(|| Error::Parameter {
                                name: "homography",
                                value: format!("image corner ({x}, {y})"),
                                expected: "every image corner below the horizon (mapped onto \
                                       the floor in front of the camera); with the horizon in \
                                       view give the floor rectangle (--floor-rect)",
                            })?;
                    b = (b.0.min(fx), b.1.min(fy), b.2.max(fx), b.3.max(fy));
                }
                b
            }
        };
        let gw = ((x_max - x_min) / cell).ceil().max(1.0);
        let gh = ((y_max - y_min) / cell).ceil().max(1.0);
        if gw * gh > MAX_FLOOR_CELLS as f64 {
            return Err(Error::Parameter {
                name: "floor cell",
                value: format!("{cell} m (a grid of {gw}x{gh} cells)"),
                expected: "a cell large enough for at most 4096x4096 cells over the floor",
            });
        }
        let (gw, gh) = (gw as usize, gh as usize);
        let grid = GridFrame {
            width: gw,
            height: gh,
            units: Units::Metres,
            cell: cell as f32,
            origin: Point::new((x_min + 0.5 * cell) as f32, (y_min + 0.5 * cell) as f32),
        };
        let mut cell_of_pixel = vec![NONE; width * height];
        for y in 0..height {
            for x in 0..width {
                if let Some((fx, fy)) = homography.image_to_floor(x as f64, y as f64) {
                    let (i, j) = ((fx - x_min) / cell, (fy - y_min) / cell);
                    cell_of_pixel[y * width + x] =
                        if i >= 0.0 && j >= 0.0 && i < gw as f64 && j < gh as f64 {
                            (j as usize * gw + i as usize) as u32
                        } else {
                            OUTSIDE
                        };
                }
            }
        }
        let mut pixel_of_cell = vec![NONE; gw * gh];
        for j in 0..gh {
            for i in 0..gw {
                let (fx, fy) = (
                    x_min + (i as f64 + 0.5) * cell,
                    y_min + (j as f64 + 0.5) * cell,
                );
                if let Some((x, y)) = homography.floor_to_image(fx, fy) {
                    let (x, y) = (x.round(), y.round());
                    if x >= 0.0 && y >= 0.0 && x < width as f64 && y < height as f64 {
                        pixel_of_cell[j * gw + i] = (y as usize * width + x as usize) as u32;
                    }
                }
            }
        }
        Ok(FloorMap {
            homography: *homography,
            image: (width, height),
            grid,
            cell_of_pixel,
            pixel_of_cell,
            lowest_only,
        })
    }

    /// Whether only the lowest obstacle pixel of each column is projected.
    pub fn lowest_in_column(&self) -> bool {
        self.lowest_only
    }

    /// The floor grid (size, cell, origin, units = metres).
    pub fn grid(&self) -> &GridFrame {
        &self.grid
    }

    /// The homography it was built from.
    pub fn homography(&self) -> &Homography {
        &self.homography
    }

    /// The image size it was built for.
    pub fn image_size(&self) -> (usize, usize) {
        self.image
    }

    /// Warps an image obstacle mask (nonzero = obstacle) onto the floor grid (0/255): every
    /// obstacle pixel below the horizon, or only each column's lowest one (see the module
    /// docs). Allocates nothing once `ws` and `out` have grown.
    pub fn warp_into(
        &self,
        mask: &Plane<u8>,
        ws: &mut FloorWorkspace,
        out: &mut Plane<u8>,
    ) -> Result<()> {
        if mask.dims() != self.image {
            return Err(Error::Shape {
                what: "obstacle mask for the floor map",
                expected: format!("{}x{}", self.image.0, self.image.1),
                got: format!("{}x{}", mask.width(), mask.height()),
            });
        }
        crate::edges::fit(out, self.grid.width, self.grid.height, 0);
        let cells = out.data_mut();
        cells.fill(0);
        let (w, h) = self.image;
        if !self.lowest_only {
            for (&m, &c) in mask.data().iter().zip(&self.cell_of_pixel) {
                if m != 0 && c < OUTSIDE {
                    cells[c as usize] = 255;
                }
            }
            let pixels = mask.data();
            for (o, &p) in cells.iter_mut().zip(&self.pixel_of_cell) {
                if p != NONE && pixels[p as usize] != 0 {
                    *o = 255;
                }
            }
            return Ok(());
        }
        // The contact row of every column: its lowest obstacle pixel below the horizon.
        ws.lowest.clear();
        ws.lowest.resize(w, NONE);
        for y in (0..h).rev() {
            let row = mask.row(y);
            let of = &self.cell_of_pixel[y * w..(y + 1) * w];
            for ((lowest, &m), &c) in ws.lowest.iter_mut().zip(row).zip(of) {
                if *lowest == NONE && m != 0 && c != NONE {
                    *lowest = y as u32;
                }
            }
        }
        for (x, &y) in ws.lowest.iter().enumerate() {
            if y != NONE {
                let c = self.cell_of_pixel[y as usize * w + x];
                if c < OUTSIDE {
                    cells[c as usize] = 255;
                }
            }
        }
        for (o, &p) in cells.iter_mut().zip(&self.pixel_of_cell) {
            if p != NONE && ws.lowest[p as usize % w] == (p as usize / w) as u32 {
                *o = 255;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn singular_and_bad_homographies_are_refused() {
        assert!(Homography::new([1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0]).is_err());
        assert!(Homography::new([0.0; 9]).is_err());
        assert!(Homography::new([1.0, 0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0, 1.0]).is_err());
        let p = std::path::Path::new("h.txt");
        assert!(Homography::parse("1 0 0\n0 1 0", p).is_err());
        assert!(Homography::parse("1 0 0\n0 1 0\n0 0 x", p).is_err());
        let h = Homography::parse("# a scale\n[0.5, 0, 1]\n0 0.5 2\n0 0 1\n", p).unwrap();
        assert_eq!(h.image_to_floor(2.0, 4.0), Some((2.0, 4.0)));
        assert_eq!(h.floor_to_image(2.0, 4.0), Some((2.0, 4.0)));
        assert_eq!(h.image_to_floor(0.0, 0.0), Some((1.0, 2.0)));
    }

    #[test]
    fn a_scaling_maps_pixels_onto_cells() {
        // 1 px = 1 cm, cell = 1 cm: the warp is the identity.
        let h = Homography::new([0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 1.0]).unwrap();
        let opts = FloorGridOptions::new(
            0.01,
            FloorExtent::Rect {
                x_min: -0.005,
                y_min: -0.005,
                x_max: 0.195,
                y_max: 0.095,
            },
        );
        let map = FloorMap::new(&h, 20, 10, &opts).unwrap();
        assert_eq!((map.grid().width, map.grid().height), (20, 10));
        assert!(
            !map.lowest_in_column(),
            "an affine map projects every pixel"
        );
        let mask = Plane::from_fn(20, 10, |x, y| u8::from((x * 7 + y * 3) % 5 == 0) * 255);
        let (mut ws, mut out) = (FloorWorkspace::new(), Plane::new(0, 0));
        map.warp_into(&mask, &mut ws, &mut out).unwrap();
        assert_eq!(out, mask);
        assert!(map.warp_into(&Plane::new(3, 3), &mut ws, &mut out).is_err());
    }

    #[test]
    fn bad_grids_are_refused() {
        let h = Homography::new([0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 1.0]).unwrap();
        for cell in [0.0, -1.0, f64::NAN, 1e-9] {
            let opts = FloorGridOptions::new(cell, FloorExtent::Image);
            assert!(FloorMap::new(&h, 20, 10, &opts).is_err(), "{cell}");
        }
        // The top of the image beyond the horizon.
        let tilted = Homography::new([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -0.2, 1.0]).unwrap();
        let opts = FloorGridOptions::new(0.1, FloorExtent::Image);
        assert!(FloorMap::new(&tilted, 20, 10, &opts).is_err());
    }
}
