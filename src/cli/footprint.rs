//! The robot's footprint and heading on the command line: one parser for every command that
//! takes a robot (`--robot X,Y[,R]`, `--footprint X1,Y1,...`, `--heading DEG`).

use anyhow::{Context, bail};
use wavegate::robot::{Footprint, Heading, Point};

/// The robot's shape and heading, as `obstacles` (and `hri`) spell them.
#[derive(Debug, Clone, clap::Args)]
pub struct FootprintArgs {
    /// A point or circular robot: X,Y or X,Y,R (pixels, or metres with --homography).
    #[arg(
        long,
        value_name = "X,Y[,R]",
        allow_hyphen_values = true,
        required_unless_present = "footprint",
        conflicts_with = "footprint"
    )]
    pub robot: Option<String>,

    /// A polygonal robot: X1,Y1,X2,Y2,X3,Y3,... (at least three vertices, in order).
    #[arg(long, value_name = "X1,Y1,...", allow_hyphen_values = true)]
    pub footprint: Option<String>,

    /// The robot's heading: the angle of its forward axis, counter-clockwise as seen from
    /// above, from the image's +x (right; 90 = up the image) or the floor's +X (90 = +Y).
    /// With it the scan, `away` and the force are in the robot's base frame (REP 103: x
    /// forward, y left); without it in the image's (or floor's) axes.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub heading: Option<f32>,
}

impl FootprintArgs {
    /// The footprint of `--robot` or `--footprint` (well formed; its place in the image is
    /// checked when the image size is known).
    pub fn footprint(&self) -> anyhow::Result<Footprint> {
        let footprint = parse(self.robot.as_deref(), self.footprint.as_deref())?;
        footprint.validate()?;
        Ok(footprint)
    }

    /// The heading of `--heading`, if given.
    pub fn heading(&self) -> anyhow::Result<Option<Heading>> {
        self.heading
            .map(|d| {
                Heading::from_degrees(d)
                    .with_context(|| format!("--heading {d}: expected an angle in degrees"))
            })
            .transpose()
    }
}

/// Comma-separated numbers of an option (`flag` and `expected` name them in errors).
pub fn numbers(flag: &str, text: &str, expected: &str) -> anyhow::Result<Vec<f32>> {
    text.split(',')
        .map(|t| {
            t.trim()
                .parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| {
                    format!(
                        "{flag} {text:?}: {:?} is not a number (expected {expected})",
                        t.trim()
                    )
                })
        })
        .collect()
}

/// The footprint of `--robot X,Y[,R]` (a point or a circle) or `--footprint X1,Y1,...` (a
/// polygon): exactly one of them.
pub fn parse(robot: Option<&str>, polygon: Option<&str>) -> anyhow::Result<Footprint> {
    match (robot, polygon) {
        (Some(_), Some(_)) => bail!("give either --robot or --footprint, not both"),
        (Some(text), None) => {
            let v = numbers("--robot", text, "X,Y or X,Y,R")?;
            match v.as_slice() {
                [x, y] => Ok(Footprint::Point(Point::new(*x, *y))),
                [x, y, r] => Ok(Footprint::Circle {
                    centre: Point::new(*x, *y),
                    radius: *r,
                }),
                _ => bail!(
                    "--robot {text:?}: expected X,Y or X,Y,R (got {} numbers)",
                    v.len()
                ),
            }
        }
        (None, Some(text)) => {
            let v = numbers("--footprint", text, "X1,Y1,X2,Y2,...")?;
            if v.len() % 2 != 0 || v.len() < 6 {
                bail!(
                    "--footprint {text:?}: expected at least three X,Y vertices (an even count \
                     of six or more numbers, got {})",
                    v.len()
                );
            }
            Ok(Footprint::Polygon(
                v.chunks_exact(2).map(|p| Point::new(p[0], p[1])).collect(),
            ))
        }
        (None, None) => bail!("give the robot as --robot X,Y[,R] or --footprint X1,Y1,X2,Y2,..."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_parser_for_points_circles_and_polygons() {
        assert_eq!(
            parse(Some("3,4"), None).unwrap(),
            Footprint::Point(Point::new(3.0, 4.0))
        );
        assert_eq!(
            parse(Some(" 3, 4 ,5"), None).unwrap(),
            Footprint::Circle {
                centre: Point::new(3.0, 4.0),
                radius: 5.0
            }
        );
        assert!(matches!(
            parse(None, Some("0,0,4,0,0,3")).unwrap(),
            Footprint::Polygon(v) if v.len() == 3
        ));
        for (robot, polygon, needle) in [
            (Some("1"), None, "--robot"),
            (Some("1,x"), None, "--robot"),
            (Some("1,2,3,4"), None, "--robot"),
            (None, Some("0,0,1,1"), "--footprint"),
            (None, Some("0,0,1,1,2"), "--footprint"),
            (None, None, "--robot"),
            (Some("1,2"), Some("0,0,4,0,0,3"), "not both"),
        ] {
            let err = parse(robot, polygon).unwrap_err().to_string();
            assert!(err.contains(needle), "{robot:?} {polygon:?}: {err}");
        }
    }
}
