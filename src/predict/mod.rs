//! Frame predictors: frame t from frames t-1, t-2, ... (for concealment on a lossy link).
//!
//! Every predictor implements [`Predictor`]. A live link predicts every frame, so a
//! predictor keeps its workspace between calls; [`Predictor::predict_into`] writes into a
//! plane the caller keeps, and [`Predictor::predict`] is the allocating convenience.
//!
//! History order: `history[0]` is the newest frame (t-1), `history[1]` is t-2, and so on.

use crate::plane::Plane;
use crate::{Error, Result};

mod block;
mod estimate;
mod field;
mod linear;
mod method;
mod pyramid;
mod repeat;
mod robust;
mod wavelet;

pub use block::{BlockMatch, BlockOptions, BlockSearch, BlockSize, MotionVector};
pub use linear::Linear;
pub use method::Method;
pub use repeat::Repeat;
pub use robust::RobustLoss;
pub use wavelet::{WaveletOptions, WaveletPredictor, WaveletReport};

/// A predictor of the next grey frame from the frames before it.
pub trait Predictor {
    /// A short stable name (`repeat`, `linear`, `block`, `wavelet`), used on the command
    /// line and in JSON.
    fn name(&self) -> &'static str;

    /// How many past frames the predictor uses at most; it must still work (falling back
    /// to repeating `history[0]`) with fewer, down to one.
    fn history_len(&self) -> usize;

    /// Predicts frame t into `out` (resized to the frames' size) from `history`, newest
    /// first (`history[0]` is t-1). Errors if `history` is empty or its frames differ in
    /// size.
    fn predict_into(&mut self, history: &[&Plane<u8>], out: &mut Plane<u8>) -> Result<()>;

    /// Allocating twin of [`Predictor::predict_into`].
    fn predict(&mut self, history: &[&Plane<u8>]) -> Result<Plane<u8>> {
        let mut out = Plane::new(0, 0);
        self.predict_into(history, &mut out)?;
        Ok(out)
    }
}

/// Checks that `history` is not empty and that all its frames have one size; returns it.
pub(crate) fn check_history(history: &[&Plane<u8>]) -> Result<(usize, usize)> {
    // `ok_or_else`: the error's String is built only on the error path (the check runs
    // once per predicted frame, which must not allocate).
    let first = history.first().ok_or_else(|| Error::Parameter {
        name: "history",
        value: "0 frames".into(),
        expected: "at least one past frame",
    })?;
    let dims = first.dims();
    for frame in &history[1..] {
        if frame.dims() != dims {
            return Err(Error::Shape {
                what: "frame in prediction history",
                expected: format!("{}x{}", dims.0, dims.1),
                got: format!("{}x{}", frame.width(), frame.height()),
            });
        }
    }
    Ok(dims)
}
