//! sRGB to 8-bit CIELAB (D65): the perceptual colour space whose per-channel gradients the
//! boundary detector combines, stored as OpenCV stores 8-bit Lab (`L × 255 / 100`, `a + 128`,
//! `b + 128`, rounded and clamped).
//!
//! CIELAB is roughly perceptually uniform: a step of one unit is about as visible anywhere in
//! the space, so a gradient magnitude in it means the same contrast for every colour. That is
//! why the Pb boundary detector measures its brightness and colour gradients in L*, a* and b*
//! separately. The conversion: the sRGB transfer curve is undone (a 256-entry table), the
//! linear RGB goes to XYZ by the sRGB matrix, each of X/Xn, Y/Yn, Z/Zn goes through
//! `f(t) = t^(1/3)` (linear below `(6/29)^3`), tabulated on 4097 points of `[0, 1.1]` with
//! linear interpolation (error below 1e-4 of a unit of L*), and
//! `L = 116 f(Y) − 16`, `a = 500 (f(X) − f(Y))`, `b = 200 (f(Y) − f(Z))`.

use crate::plane::Plane;

/// The three 8-bit CIELAB planes of an image.
#[derive(Clone, Debug, PartialEq)]
pub struct Lab8 {
    /// Lightness, `round(L* × 255 / 100)`.
    pub l: Plane<u8>,
    /// Green–red, `round(a* + 128)` clamped to 0..=255.
    pub a: Plane<u8>,
    /// Blue–yellow, `round(b* + 128)` clamped to 0..=255.
    pub b: Plane<u8>,
}

impl Lab8 {
    /// Empty planes of the given size, for [`lab8_into`] to fill.
    pub fn new(width: usize, height: usize) -> Self {
        Lab8 {
            l: Plane::new(width, height),
            a: Plane::new(width, height),
            b: Plane::new(width, height),
        }
    }

    /// The three planes in the order L, a, b.
    pub fn channels(&self) -> [&Plane<u8>; 3] {
        [&self.l, &self.a, &self.b]
    }
}

/// The conversion tables, built once per process.
struct Tables {
    /// sRGB code value → linear intensity in [0, 1].
    linear: [f32; 256],
    /// `f(t)` at `t = i × F_STEP`, `i = 0 ..= F_POINTS`.
    f: Vec<f32>,
}

/// Intervals of the `f` table over `[0, F_MAX]`.
const F_POINTS: usize = 4096;
/// Upper end of the `f` table (X/Xn and Z/Zn reach 1.09 for saturated colours).
const F_MAX: f32 = 1.1;

/// D65 white point, X and Z (Y is 1).
const XN: f64 = 0.950_47;
const ZN: f64 = 1.088_83;
/// sRGB (linear) → XYZ, rows X, Y, Z, already divided by the white point.
const M: [[f32; 3]; 3] = [
    [
        (0.412_456_4 / XN) as f32,
        (0.357_576_1 / XN) as f32,
        (0.180_437_5 / XN) as f32,
    ],
    [0.212_672_9, 0.715_152_2, 0.072_175_0],
    [
        (0.019_333_9 / ZN) as f32,
        (0.119_192_0 / ZN) as f32,
        (0.950_304_1 / ZN) as f32,
    ],
];

/// The sRGB decoding curve, exact.
fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// CIELAB's `f`, exact.
fn lab_f(t: f64) -> f64 {
    const D: f64 = 6.0 / 29.0;
    if t > D * D * D {
        t.cbrt()
    } else {
        t / (3.0 * D * D) + 4.0 / 29.0
    }
}

fn tables() -> &'static Tables {
    static TABLES: std::sync::OnceLock<Tables> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        let mut linear = [0f32; 256];
        for (i, v) in linear.iter_mut().enumerate() {
            *v = srgb_to_linear(i as f64 / 255.0) as f32;
        }
        let f = (0..=F_POINTS)
            .map(|i| lab_f(i as f64 * f64::from(F_MAX) / F_POINTS as f64) as f32)
            .collect();
        Tables { linear, f }
    })
}

/// `f(t)` from the table, `t` clamped to `[0, F_MAX]`.
#[inline(always)]
fn f_lookup(f: &[f32], t: f32) -> f32 {
    let u = (t.clamp(0.0, F_MAX) * (F_POINTS as f32 / F_MAX)).min(F_POINTS as f32 - 1e-3);
    let i = u as usize;
    let frac = u - i as f32;
    match (f.get(i), f.get(i + 1)) {
        (Some(&a), Some(&b)) => a + (b - a) * frac,
        _ => 0.0,
    }
}

/// Rounds and clamps to a byte.
#[inline(always)]
fn to_u8(v: f32) -> u8 {
    (v + 0.5).clamp(0.0, 255.0) as u8
}

/// The 8-bit CIELAB planes of an sRGB image (see the module docs).
///
/// ```
/// use wavegate::Plane;
/// use wavegate::edges::colour::lab8;
/// let white = lab8(&Plane::filled(2, 2, [255u8, 255, 255]));
/// assert_eq!((white.l.get(0, 0), white.a.get(0, 0), white.b.get(0, 0)), (255, 128, 128));
/// ```
pub fn lab8(rgb: &Plane<[u8; 3]>) -> Lab8 {
    let mut out = Lab8::new(0, 0);
    lab8_into(rgb, &mut out);
    out
}

/// [`lab8`] into caller-kept planes (resized to the input's size).
pub fn lab8_into(rgb: &Plane<[u8; 3]>, out: &mut Lab8) {
    let (w, h) = rgb.dims();
    for p in [&mut out.l, &mut out.a, &mut out.b] {
        crate::edges::fit(p, w, h, 0);
    }
    let t = tables();
    for y in 0..h {
        let src = rgb.row(y);
        let (l, a, b) = (out.l.row_mut(y), out.a.row_mut(y), out.b.row_mut(y));
        for (i, px) in src.iter().enumerate() {
            let r = t.linear[usize::from(px[0])];
            let g = t.linear[usize::from(px[1])];
            let bl = t.linear[usize::from(px[2])];
            let fx = f_lookup(&t.f, M[0][0] * r + M[0][1] * g + M[0][2] * bl);
            let fy = f_lookup(&t.f, M[1][0] * r + M[1][1] * g + M[1][2] * bl);
            let fz = f_lookup(&t.f, M[2][0] * r + M[2][1] * g + M[2][2] * bl);
            l[i] = to_u8((116.0 * fy - 16.0) * 2.55);
            a[i] = to_u8(500.0 * (fx - fy) + 128.0);
            b[i] = to_u8(200.0 * (fy - fz) + 128.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook conversion in f64, with no tables.
    fn reference(px: [u8; 3]) -> [f64; 3] {
        let c = px.map(|v| srgb_to_linear(f64::from(v) / 255.0));
        let x = (0.412_456_4 * c[0] + 0.357_576_1 * c[1] + 0.180_437_5 * c[2]) / XN;
        let y = 0.212_672_9 * c[0] + 0.715_152_2 * c[1] + 0.072_175_0 * c[2];
        let z = (0.019_333_9 * c[0] + 0.119_192_0 * c[1] + 0.950_304_1 * c[2]) / ZN;
        let (fx, fy, fz) = (lab_f(x), lab_f(y), lab_f(z));
        [
            (116.0 * fy - 16.0) * 2.55,
            500.0 * (fx - fy) + 128.0,
            200.0 * (fy - fz) + 128.0,
        ]
    }

    #[test]
    fn matches_the_textbook_conversion_on_a_colour_cube() {
        let mut pixels = Vec::new();
        for r in (0..=255).step_by(15) {
            for g in (0..=255).step_by(17) {
                for b in (0..=255).step_by(13) {
                    pixels.push([r as u8, g as u8, b as u8]);
                }
            }
        }
        let n = pixels.len();
        let img = Plane::from_vec(n, 1, pixels.clone()).unwrap();
        let lab = lab8(&img);
        for (i, px) in pixels.iter().enumerate() {
            let want = reference(*px);
            for (c, plane) in lab.channels().iter().enumerate() {
                let got = f64::from(plane.get(i, 0));
                let exact = want[c].clamp(0.0, 255.0);
                // Rounded to a byte: within half a unit, plus the table's tiny error.
                assert!(
                    (got - exact).abs() <= 0.5 + 1e-3,
                    "{px:?} channel {c}: {got} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn known_colours() {
        // Black, pure sRGB red (L 53.24, a 80.09, b 67.20), pure blue (32.30, 79.19, -107.86).
        let img = Plane::from_vec(3, 1, vec![[0u8, 0, 0], [255, 0, 0], [0, 0, 255]]).unwrap();
        let lab = lab8(&img);
        assert_eq!(
            (lab.l.get(0, 0), lab.a.get(0, 0), lab.b.get(0, 0)),
            (0, 128, 128)
        );
        assert_eq!(
            (lab.l.get(1, 0), lab.a.get(1, 0), lab.b.get(1, 0)),
            (136, 208, 195)
        );
        assert_eq!(
            (lab.l.get(2, 0), lab.a.get(2, 0), lab.b.get(2, 0)),
            (82, 207, 20)
        );
    }

    #[test]
    fn into_resizes_and_empty_is_fine() {
        let mut out = Lab8::new(5, 5);
        lab8_into(&Plane::filled(3, 2, [10u8, 20, 30]), &mut out);
        assert_eq!(out.l.dims(), (3, 2));
        lab8_into(&Plane::new(0, 0), &mut out);
        assert_eq!(out.b.dims(), (0, 0));
    }
}
