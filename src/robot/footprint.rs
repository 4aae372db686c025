//! The robot's footprint in the obstacle grid: a point, a circle or a simple polygon, with
//! its validation, centre, outline sampling and ray extent.

use crate::error::{Error, Result};

/// A point of the obstacle grid or of the floor, in the grid's units (pixels or metres).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Point {
    /// Horizontal coordinate (image: to the right).
    pub x: f32,
    /// Vertical coordinate (image: downwards).
    pub y: f32,
}

impl Point {
    /// The point `(x, y)`.
    pub const fn new(x: f32, y: f32) -> Self {
        Point { x, y }
    }

    /// Euclidean distance to `other`.
    pub fn distance(self, other: Point) -> f32 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

/// The robot's shape as seen in the grid.
#[derive(Clone, Debug, PartialEq)]
pub enum Footprint {
    /// A single point (a robot of no extent: distances are from this point).
    Point(Point),
    /// A disc of the given radius around its centre.
    Circle {
        /// Centre of the disc.
        centre: Point,
        /// Radius, positive.
        radius: f32,
    },
    /// A simple (not self-intersecting) polygon, its vertices in order (either winding).
    Polygon(Vec<Point>),
}

impl Footprint {
    /// Checks that the footprint is well formed: finite coordinates, a positive radius, a
    /// polygon of at least three vertices with a nonzero area and no crossing edges.
    pub fn validate(&self) -> Result<()> {
        match self {
            Footprint::Point(p) => check_finite(*p),
            Footprint::Circle { centre, radius } => {
                check_finite(*centre)?;
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(Error::Parameter {
                        name: "footprint radius",
                        value: radius.to_string(),
                        expected: "a positive, finite radius",
                    });
                }
                Ok(())
            }
            Footprint::Polygon(vertices) => validate_polygon(vertices),
        }
    }

    /// The reference point: the point itself, the circle's centre, the polygon's centroid
    /// (centre of its area). The polar scan and the force are centred here.
    pub fn centre(&self) -> Point {
        match self {
            Footprint::Point(p) => *p,
            Footprint::Circle { centre, .. } => *centre,
            Footprint::Polygon(v) => centroid(v),
        }
    }

    /// Whether `p` lies inside (or on) the footprint; a point footprint contains only itself.
    pub fn contains(&self, p: Point) -> bool {
        match self {
            Footprint::Point(c) => *c == p,
            Footprint::Circle { centre, radius } => centre.distance(p) <= *radius,
            Footprint::Polygon(v) => inside_polygon(v, p),
        }
    }

    /// `n` points equally spaced along the outline: on a circle from angle 0 (the +x
    /// direction) turning towards +y; on a polygon by arc length from the first vertex; a point
    /// footprint gives the point itself `n` times.
    pub fn outline_points(&self, n: usize) -> Vec<Point> {
        match self {
            Footprint::Point(p) => vec![*p; n],
            Footprint::Circle { centre, radius } => (0..n)
                .map(|i| {
                    let a = std::f32::consts::TAU * i as f32 / n as f32;
                    Point::new(centre.x + radius * a.cos(), centre.y + radius * a.sin())
                })
                .collect(),
            Footprint::Polygon(v) => {
                let perimeter: f32 = edges(v).map(|(a, b)| a.distance(b)).sum();
                let step = perimeter / n.max(1) as f32;
                walk_outline(v, step).take(n).collect()
            }
        }
    }

    /// Points along the outline at most `spacing` apart (all vertices included); a point
    /// footprint gives itself.
    pub fn outline_samples(&self, spacing: f32) -> Vec<Point> {
        match self {
            Footprint::Point(p) => vec![*p],
            Footprint::Circle { radius, .. } => {
                let n = ((std::f32::consts::TAU * radius / spacing).ceil() as usize).max(8);
                self.outline_points(n)
            }
            Footprint::Polygon(v) => {
                let mut out = Vec::new();
                for (a, b) in edges(v) {
                    let len = a.distance(b);
                    let n = ((len / spacing).ceil() as usize).max(1);
                    for i in 0..n {
                        let t = i as f32 / n as f32;
                        out.push(Point::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)));
                    }
                }
                out
            }
        }
    }

    /// Distance from [`Footprint::centre`] to the outline along the ray at `angle` (radians,
    /// from +x towards +y): 0 for a point, the radius for a circle, the farthest crossing of
    /// the ray with the polygon's edges for a polygon.
    pub fn extent_along(&self, angle: f32) -> f32 {
        match self {
            Footprint::Point(_) => 0.0,
            Footprint::Circle { radius, .. } => *radius,
            Footprint::Polygon(v) => {
                let c = centroid(v);
                let (dx, dy) = (angle.cos(), angle.sin());
                let mut best = 0.0f32;
                for (a, b) in edges(v) {
                    // Solve c + t·d = a + s·(b − a), t ≥ 0, s in [0, 1].
                    let (ex, ey) = (b.x - a.x, b.y - a.y);
                    let det = dx * (-ey) - dy * (-ex);
                    if det.abs() < 1e-12 {
                        continue;
                    }
                    let (rx, ry) = (a.x - c.x, a.y - c.y);
                    let t = (rx * (-ey) - ry * (-ex)) / det;
                    let s = (dx * ry - dy * rx) / det;
                    if t >= 0.0 && (-1e-6..=1.0 + 1e-6).contains(&s) {
                        best = best.max(t);
                    }
                }
                best
            }
        }
    }

    /// The footprint with every coordinate mapped by `point` and the radius scaled by
    /// `scale` (for a change of units, such as metres to grid cells).
    pub fn transformed(&self, point: impl Fn(Point) -> Point, scale: f32) -> Footprint {
        match self {
            Footprint::Point(p) => Footprint::Point(point(*p)),
            Footprint::Circle { centre, radius } => Footprint::Circle {
                centre: point(*centre),
                radius: radius * scale,
            },
            Footprint::Polygon(v) => Footprint::Polygon(v.iter().map(|&p| point(p)).collect()),
        }
    }

    /// The smallest axis-aligned box holding the whole footprint: `(min, max)` corners (the
    /// point itself; the disc's centre ± radius; the polygon's vertices' extremes).
    pub fn bounds(&self) -> (Point, Point) {
        match self {
            Footprint::Point(p) => (*p, *p),
            Footprint::Circle { centre, radius } => (
                Point::new(centre.x - radius, centre.y - radius),
                Point::new(centre.x + radius, centre.y + radius),
            ),
            Footprint::Polygon(v) => v.iter().fold(
                (
                    Point::new(f32::MAX, f32::MAX),
                    Point::new(f32::MIN, f32::MIN),
                ),
                |(lo, hi), p| {
                    (
                        Point::new(lo.x.min(p.x), lo.y.min(p.y)),
                        Point::new(hi.x.max(p.x), hi.y.max(p.y)),
                    )
                },
            ),
        }
    }
}

fn check_finite(p: Point) -> Result<()> {
    if p.is_finite() {
        Ok(())
    } else {
        Err(Error::Parameter {
            name: "footprint point",
            value: format!("({}, {})", p.x, p.y),
            expected: "finite coordinates",
        })
    }
}

/// Consecutive vertex pairs, closing the polygon.
fn edges(v: &[Point]) -> impl Iterator<Item = (Point, Point)> + '_ {
    (0..v.len()).map(move |i| (v[i], v[(i + 1) % v.len()]))
}

/// Signed area (shoelace formula; positive when the vertices turn from +x towards +y).
fn signed_area(v: &[Point]) -> f64 {
    edges(v)
        .map(|(a, b)| f64::from(a.x) * f64::from(b.y) - f64::from(b.x) * f64::from(a.y))
        .sum::<f64>()
        * 0.5
}

fn centroid(v: &[Point]) -> Point {
    let area = signed_area(v);
    if area.abs() < 1e-12 {
        let n = v.len().max(1) as f32;
        let (sx, sy) = v.iter().fold((0.0, 0.0), |(x, y), p| (x + p.x, y + p.y));
        return Point::new(sx / n, sy / n);
    }
    let (mut cx, mut cy) = (0.0f64, 0.0f64);
    for (a, b) in edges(v) {
        let (ax, ay, bx, by) = (
            f64::from(a.x),
            f64::from(a.y),
            f64::from(b.x),
            f64::from(b.y),
        );
        let cross = ax * by - bx * ay;
        cx += (ax + bx) * cross;
        cy += (ay + by) * cross;
    }
    Point::new((cx / (6.0 * area)) as f32, (cy / (6.0 * area)) as f32)
}

/// Even-odd rule, with points on an edge counted as inside.
fn inside_polygon(v: &[Point], p: Point) -> bool {
    let mut inside = false;
    for (a, b) in edges(v) {
        if on_segment(a, b, p) {
            return true;
        }
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

fn orient(a: Point, b: Point, c: Point) -> f64 {
    (f64::from(b.x) - f64::from(a.x)) * (f64::from(c.y) - f64::from(a.y))
        - (f64::from(b.y) - f64::from(a.y)) * (f64::from(c.x) - f64::from(a.x))
}

fn on_segment(a: Point, b: Point, p: Point) -> bool {
    orient(a, b, p).abs() < 1e-9
        && p.x >= a.x.min(b.x)
        && p.x <= a.x.max(b.x)
        && p.y >= a.y.min(b.y)
        && p.y <= a.y.max(b.y)
}

fn segments_cross(a: Point, b: Point, c: Point, d: Point) -> bool {
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return true;
    }
    on_segment(a, b, c) || on_segment(a, b, d) || on_segment(c, d, a) || on_segment(c, d, b)
}

fn validate_polygon(v: &[Point]) -> Result<()> {
    let described = || {
        v.iter()
            .map(|p| format!("({}, {})", p.x, p.y))
            .collect::<Vec<_>>()
            .join(" ")
    };
    if v.len() < 3 {
        return Err(Error::Parameter {
            name: "footprint polygon",
            value: described(),
            expected: "at least three vertices",
        });
    }
    for p in v {
        check_finite(*p)?;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for p in v {
        (x0, y0, x1, y1) = (x0.min(p.x), y0.min(p.y), x1.max(p.x), y1.max(p.y));
    }
    let diag2 = f64::from(x1 - x0).powi(2) + f64::from(y1 - y0).powi(2);
    if signed_area(v).abs() <= 1e-6 * diag2 || diag2 == 0.0 {
        return Err(Error::Parameter {
            name: "footprint polygon",
            value: described(),
            expected: "a polygon with a nonzero area (not all vertices on one line)",
        });
    }
    let n = v.len();
    for i in 0..n {
        if v[i] == v[(i + 1) % n] {
            return Err(Error::Parameter {
                name: "footprint polygon",
                value: described(),
                expected: "distinct consecutive vertices",
            });
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            // Adjacent edges share a vertex: skip them.
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            let (a, b) = (v[i], v[(i + 1) % n]);
            let (c, d) = (v[j], v[(j + 1) % n]);
            if segments_cross(a, b, c, d) {
                return Err(Error::Parameter {
                    name: "footprint polygon",
                    value: described(),
                    expected: "a simple polygon (edges that do not cross)",
                });
            }
        }
    }
    Ok(())
}

/// Points every `step` along the closed outline, starting at the first vertex.
fn walk_outline(v: &[Point], step: f32) -> impl Iterator<Item = Point> + '_ {
    let mut edge = 0usize;
    let mut along = 0.0f32; // distance already walked on the current edge
    std::iter::from_fn(move || {
        while edge < v.len() {
            let (a, b) = (v[edge], v[(edge + 1) % v.len()]);
            let len = a.distance(b);
            if along <= len || edge == v.len() - 1 {
                let t = if len > 0.0 {
                    (along / len).min(1.0)
                } else {
                    0.0
                };
                along += step;
                return Some(Point::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)));
            }
            along -= len;
            edge += 1;
        }
        None
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Footprint {
        Footprint::Polygon(vec![
            Point::new(10.0, 10.0),
            Point::new(30.0, 10.0),
            Point::new(30.0, 30.0),
            Point::new(10.0, 30.0),
        ])
    }

    #[test]
    fn polygon_geometry() {
        let sq = square();
        sq.validate().unwrap();
        assert_eq!(sq.centre(), Point::new(20.0, 20.0));
        assert!(sq.contains(Point::new(15.0, 25.0)));
        assert!(sq.contains(Point::new(10.0, 20.0)));
        assert!(!sq.contains(Point::new(31.0, 20.0)));
        assert!((sq.extent_along(0.0) - 10.0).abs() < 1e-4);
        let diag = std::f32::consts::FRAC_PI_4;
        assert!((sq.extent_along(diag) - 200f32.sqrt()).abs() < 1e-3);
        let pts = sq.outline_points(8);
        assert_eq!(pts.len(), 8);
        assert_eq!(pts[0], Point::new(10.0, 10.0));
        assert!(pts[1].distance(Point::new(20.0, 10.0)) < 1e-4);
        assert!(pts[2].distance(Point::new(30.0, 10.0)) < 1e-4);
        assert!(pts[7].distance(Point::new(10.0, 20.0)) < 1e-4);
        let samples = sq.outline_samples(0.5);
        assert_eq!(samples.len(), 160);
        assert!(samples.iter().all(|&p| sq.contains(p)));
    }

    #[test]
    fn circle_geometry() {
        let c = Footprint::Circle {
            centre: Point::new(5.0, 5.0),
            radius: 2.0,
        };
        c.validate().unwrap();
        let pts = c.outline_points(4);
        assert!(pts[1].distance(Point::new(5.0, 7.0)) < 1e-5);
        assert!(
            pts.iter()
                .all(|p| (p.distance(c.centre()) - 2.0).abs() < 1e-5)
        );
        assert_eq!(c.extent_along(1.0), 2.0);
        assert!(c.contains(Point::new(6.0, 6.0)) && !c.contains(Point::new(7.0, 7.0)));
    }

    #[test]
    fn bad_footprints_are_refused() {
        let p = Point::new;
        for bad in [
            Footprint::Circle {
                centre: p(1.0, 1.0),
                radius: 0.0,
            },
            Footprint::Circle {
                centre: p(1.0, 1.0),
                radius: -3.0,
            },
            Footprint::Point(p(f32::NAN, 1.0)),
            Footprint::Polygon(vec![p(0.0, 0.0), p(1.0, 1.0)]),
            Footprint::Polygon(vec![p(0.0, 0.0), p(1.0, 1.0), p(2.0, 2.0)]),
            Footprint::Polygon(vec![p(0.0, 0.0), p(0.0, 0.0), p(2.0, 2.0), p(0.0, 3.0)]),
            // A bow tie: edges cross.
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
        // A bow tie with a nonzero area: refused because its edges cross.
        let tie = Footprint::Polygon(vec![p(0.0, 0.0), p(30.0, 10.0), p(30.0, 0.0), p(0.0, 20.0)]);
        let err = tie.validate().unwrap_err().to_string();
        assert!(err.contains("simple polygon"), "{err}");
    }
}
