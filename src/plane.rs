//! A plane: one flat row-major channel of samples, the type all hot code works on.

use crate::error::{Error, Result};

/// A width × height grid of samples stored row-major in one `Vec`.
///
/// Inner loops walk `row(y)` slices so that the compiler vectorises them.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane<T> {
    width: usize,
    height: usize,
    data: Vec<T>,
}

impl<T: Copy + Default> Plane<T> {
    /// A plane filled with `T::default()` (zero for numbers).
    pub fn new(width: usize, height: usize) -> Self {
        Self::filled(width, height, T::default())
    }
}

impl<T: Copy> Plane<T> {
    /// A plane with every sample set to `value`.
    pub fn filled(width: usize, height: usize, value: T) -> Self {
        Plane {
            width,
            height,
            data: vec![value; width * height],
        }
    }

    /// Wraps row-major samples; fails when `data.len() != width * height`.
    pub fn from_vec(width: usize, height: usize, data: Vec<T>) -> Result<Self> {
        if data.len() != width * height {
            return Err(Error::Shape {
                what: "plane samples",
                expected: format!("{}", width * height),
                got: format!("{}", data.len()),
            });
        }
        Ok(Plane {
            width,
            height,
            data,
        })
    }

    /// Builds a plane from a function of (x, y).
    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> T) -> Self {
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Plane {
            width,
            height,
            data,
        }
    }

    /// Width in samples.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in samples.
    pub fn height(&self) -> usize {
        self.height
    }

    /// `(width, height)`.
    pub fn dims(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// All samples, row-major.
    pub fn data(&self) -> &[T] {
        &self.data
    }

    /// All samples, row-major, mutable.
    pub fn data_mut(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// Gives the samples back.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }

    /// Row `y` as a slice. Panics if `y >= height` (a caller bug, not an input error).
    #[track_caller]
    pub fn row(&self, y: usize) -> &[T] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// Row `y` as a mutable slice.
    #[track_caller]
    pub fn row_mut(&mut self, y: usize) -> &mut [T] {
        &mut self.data[y * self.width..(y + 1) * self.width]
    }

    /// The sample at (x, y). Out of range is a caller bug: it panics (for `x`, in builds with
    /// debug assertions, as the tests run; release builds keep the hot loops unchecked).
    #[track_caller]
    pub fn get(&self, x: usize, y: usize) -> T {
        debug_assert!(x < self.width, "x {x} out of range of width {}", self.width);
        self.data[y * self.width + x]
    }

    /// Sets the sample at (x, y).
    #[track_caller]
    pub fn set(&mut self, x: usize, y: usize, value: T) {
        debug_assert!(x < self.width, "x {x} out of range of width {}", self.width);
        self.data[y * self.width + x] = value;
    }

    /// Resizes to `width × height`, reusing the allocation; contents are unspecified
    /// afterwards except that every sample is a valid `T` (filled with `value` when grown).
    pub fn reshape(&mut self, width: usize, height: usize, value: T) {
        self.width = width;
        self.height = height;
        self.data.clear();
        self.data.resize(width * height, value);
    }

    /// Applies `f` to every sample, giving a new plane.
    pub fn map<U: Copy>(&self, f: impl FnMut(T) -> U) -> Plane<U> {
        Plane {
            width: self.width,
            height: self.height,
            data: self.data.iter().copied().map(f).collect(),
        }
    }
}

impl Plane<u8> {
    /// Converts to `f32` in 0..=255.
    pub fn to_f32(&self) -> Plane<f32> {
        self.map(f32::from)
    }
}

impl Plane<f32> {
    /// Converts to 8-bit grey, scaling so that `max` maps to 255 (values clamp).
    pub fn to_u8_scaled(&self, max: f32) -> Plane<u8> {
        let scale = if max > 0.0 { 255.0 / max } else { 0.0 };
        self.map(|v| (v * scale).round().clamp(0.0, 255.0) as u8)
    }

    /// Converts to 8-bit grey by rounding and clamping to 0..=255.
    pub fn to_u8_clamped(&self) -> Plane<u8> {
        self.map(|v| v.round().clamp(0.0, 255.0) as u8)
    }

    /// The largest sample (0 for an empty plane; NaN is ignored).
    pub fn max_value(&self) -> f32 {
        self.data.iter().copied().fold(0.0, f32::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_row_major() {
        let p = Plane::from_fn(3, 2, |x, y| (y * 10 + x) as u8);
        assert_eq!(p.row(1), &[10, 11, 12]);
        assert_eq!(p.get(2, 0), 2);
    }

    #[test]
    fn from_vec_checks_length() {
        assert!(Plane::from_vec(2, 2, vec![0u8; 3]).is_err());
        assert!(Plane::from_vec(2, 2, vec![0u8; 4]).is_ok());
    }
}
