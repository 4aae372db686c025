//! The floor map options (`--homography`, `--cell`, ...), shared by `obstacles` and `hri`:
//! with them the obstacles are mapped onto a bird's-eye floor grid and every distance is in
//! metres.

use std::path::PathBuf;

use anyhow::bail;
use wavegate::robot::{
    FloorExtent, FloorGridOptions, FloorPixel, FloorSpec, GroundContact, Homography,
};

use super::footprint::numbers;

/// The ground-contact rule, as spelled on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ContactArg {
    /// `lowest` for a perspective homography, `every` for an affine one (a camera looking
    /// straight down).
    Auto,
    /// Only the lowest obstacle pixel of each image column (where an obstacle meets the floor).
    Lowest,
    /// Every obstacle pixel below the horizon.
    Every,
}

/// The floor map's options.
#[derive(Debug, Clone, clap::Args)]
pub struct FloorArgs {
    /// Image-to-floor homography file (nine numbers); distances become metres.
    #[arg(long, value_name = "FILE", requires = "cell")]
    pub homography: Option<PathBuf>,

    /// Side of one floor grid cell in metres (with --homography).
    #[arg(
        long,
        value_name = "M",
        requires = "homography",
        allow_hyphen_values = true
    )]
    pub cell: Option<f64>,

    /// The floor rectangle the grid covers, X0,Y0,X1,Y1 in metres (with --homography;
    /// default: the image's floor footprint, which needs the horizon out of view). It may
    /// hold the robot where the camera does not see.
    #[arg(
        long,
        value_name = "X0,Y0,X1,Y1",
        requires = "homography",
        allow_hyphen_values = true
    )]
    pub floor_rect: Option<String>,

    /// A pixel known to see the floor, X,Y (with --homography; default: the bottom centre):
    /// it decides which side of the horizon is floor.
    #[arg(
        long,
        value_name = "X,Y",
        requires = "homography",
        allow_hyphen_values = true
    )]
    pub floor_pixel: Option<String>,

    /// Which obstacle pixels are projected onto the floor (with --homography).
    #[arg(long, value_enum, default_value_t = ContactArg::Auto, requires = "homography")]
    pub ground_contact: ContactArg,
}

impl FloorArgs {
    /// The checks that need no file.
    pub fn check(&self) -> anyhow::Result<()> {
        if let Some(cell) = self.cell {
            floor_options(self, cell)?;
        }
        Ok(())
    }

    /// The floor map's homography (read from its file) and grid; `None` without
    /// --homography.
    pub fn spec(&self) -> anyhow::Result<Option<FloorSpec>> {
        let (Some(path), Some(cell)) = (&self.homography, self.cell) else {
            return Ok(None);
        };
        let text = std::fs::read_to_string(path).map_err(|e| wavegate::Error::io(path, e))?;
        Ok(Some(FloorSpec {
            homography: Homography::parse(&text, path)?,
            grid: floor_options(self, cell)?,
        }))
    }
}

/// The floor grid of `--cell`, `--floor-rect`, `--floor-pixel` and `--ground-contact`.
fn floor_options(args: &FloorArgs, cell: f64) -> anyhow::Result<FloorGridOptions> {
    let extent = match &args.floor_rect {
        None => FloorExtent::Image,
        Some(text) => match numbers("--floor-rect", text, "X0,Y0,X1,Y1")?.as_slice() {
            &[x0, y0, x1, y1] if x1 > x0 && y1 > y0 => FloorExtent::Rect {
                x_min: f64::from(x0),
                y_min: f64::from(y0),
                x_max: f64::from(x1),
                y_max: f64::from(y1),
            },
            _ => bail!("--floor-rect {text:?}: expected X0,Y0,X1,Y1 with X0 < X1 and Y0 < Y1"),
        },
    };
    let mut options = FloorGridOptions::new(cell, extent);
    if let Some(text) = &args.floor_pixel {
        match numbers("--floor-pixel", text, "X,Y")?.as_slice() {
            &[x, y] => {
                options.floor_pixel = FloorPixel::At {
                    x: f64::from(x),
                    y: f64::from(y),
                }
            }
            _ => bail!("--floor-pixel {text:?}: expected X,Y (a pixel that sees the floor)"),
        }
    }
    options.contact = match args.ground_contact {
        ContactArg::Auto => GroundContact::Auto,
        ContactArg::Lowest => GroundContact::LowestInColumn,
        ContactArg::Every => GroundContact::EveryPixel,
    };
    Ok(options)
}
