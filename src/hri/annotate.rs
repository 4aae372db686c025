//! The annotated HRI frame, for an operator following a recorded sequence from the pictures
//! alone: the camera frame in grey with the obstacle edges in red, the face box with the
//! smoothed name (green when identified, amber when the face is not recognised), the robot's
//! footprint, the nearest obstacle point, the force arrow, and a status line (frame number,
//! real / concealed / predicted, clearance, force).

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_hollow_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect;

use crate::font::{draw_text, text_width};
use crate::hri::HriFrame;
use crate::hri::link::LinkState;
use crate::plane::Plane;
use crate::robot::{ObstacleStep, Units};
use crate::robot::{draw_footprint, draw_robot_force_arrow};
use crate::teleop::FrameKind;

const EDGE: Rgb<u8> = Rgb([230, 40, 40]);
const KNOWN: Rgb<u8> = Rgb([40, 220, 60]);
const UNKNOWN: Rgb<u8> = Rgb([250, 180, 30]);
const NEAREST: Rgb<u8> = Rgb([255, 0, 255]);
const STATUS_BG: Rgb<u8> = Rgb([0, 0, 0]);
const STATUS: Rgb<u8> = Rgb([255, 255, 255]);
const SHOWN_NOT_REAL: Rgb<u8> = Rgb([255, 120, 0]);
/// Height of the name label: the font's 7 rows at scale 2.
const LABEL_HEIGHT: i64 = 14;

/// Font scale of the status line for an image `width` wide.
fn status_scale(width: u32) -> u32 {
    if width >= 480 { 2 } else { 1 }
}

/// Height of the status line's black bar.
fn status_height(width: u32) -> u32 {
    9 * status_scale(width) + 2
}

/// Draws one HRI frame (see the module): `frame` the grey picture shown, `mask` the obstacle
/// mask of the step (nonzero = obstacle edge, same size; another size is not drawn),
/// `step` the prepared obstacle step (footprint and force scale), `out` the step's result.
pub fn annotate(
    frame: &Plane<u8>,
    mask: &Plane<u8>,
    step: &ObstacleStep,
    out: &HriFrame,
) -> RgbImage {
    let (w, h) = frame.dims();
    let mut img = RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let v = frame.get(x as usize, y as usize);
        Rgb([v, v, v])
    });
    if mask.dims() == frame.dims() {
        for (i, &m) in mask.data().iter().enumerate() {
            if m != 0 {
                img.put_pixel((i % w) as u32, (i / w) as u32, EDGE);
            }
        }
    }
    if let Some(face) = out.face {
        let colour = if out.person.is_some() { KNOWN } else { UNKNOWN };
        if face.width > 0 && face.height > 0 {
            let rect = Rect::at(face.x as i32, face.y as i32).of_size(face.width, face.height);
            draw_hollow_rect_mut(&mut img, rect, colour);
            let inner = Rect::at(face.x as i32 + 1, face.y as i32 + 1).of_size(
                face.width.saturating_sub(2).max(1),
                face.height.saturating_sub(2).max(1),
            );
            draw_hollow_rect_mut(&mut img, inner, colour);
        }
        let label = match &out.person {
            Some(p) => format!("{} {:.2}", p.name, p.score),
            None => "UNKNOWN".to_string(),
        };
        // Above the box; below it when the box touches the top (the status line is there);
        // inside it as a last resort. Shifted left so that it ends inside the frame.
        let (fw, fh) = (i64::from(img.width()), i64::from(img.height()));
        let above = i64::from(face.y) - LABEL_HEIGHT - 2;
        let below = i64::from(face.y) + i64::from(face.height) + 2;
        let y = if above >= i64::from(status_height(img.width())) {
            above
        } else if below + LABEL_HEIGHT <= fh {
            below
        } else {
            i64::from(face.y) + 2
        };
        let width = i64::from(text_width(&label, 2));
        let x = i64::from(face.x).min(fw - width).max(0);
        draw_text(&mut img, x, y, &label, 2, colour);
    }
    let footprint = step.robot().footprint_cells();
    draw_footprint(&mut img, footprint);
    let centre = footprint.centre();
    if let Some(n) = out.nearest {
        draw_line_segment_mut(&mut img, (centre.x, centre.y), (n.x, n.y), NEAREST);
    }
    let max_force = step.options().force.max;
    let length = 0.25 * w.min(h) as f32;
    // The force is in the robot's axes (its base frame with a heading): drawn in the picture's.
    draw_robot_force_arrow(&mut img, step.robot(), out.force, max_force, length);
    draw_status(&mut img, out);
    img
}

fn draw_status(img: &mut RgbImage, out: &HriFrame) {
    let shown = match (out.shown, out.link) {
        (FrameKind::Real, _) => "REAL".to_string(),
        (FrameKind::Concealed { lines }, _) => format!("CONCEALED {lines} LINES"),
        (FrameKind::Predicted, LinkState::Lost) => "PREDICTED, LINK LOST".to_string(),
        (FrameKind::Predicted, _) => "PREDICTED".to_string(),
    };
    let clearance = out.clearance.map_or_else(
        || "NONE".to_string(),
        |c| match out.units {
            Units::Pixels => format!("{c:.0} PX"),
            Units::Metres => format!("{c:.2} M"),
        },
    );
    let text = format!(
        "FRAME {}  {}  CLEARANCE {}  FORCE {:.2}",
        out.frame, shown, clearance, out.force.magnitude
    );
    let scale = status_scale(img.width());
    let bar = status_height(img.width());
    let width = img.width();
    for y in 0..bar.min(img.height()) {
        for x in 0..width {
            img.put_pixel(x, y, STATUS_BG);
        }
    }
    let colour = if out.shown == FrameKind::Real {
        STATUS
    } else {
        SHOWN_NOT_REAL
    };
    draw_text(img, 2, 2, &text, scale, colour);
}
