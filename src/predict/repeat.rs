//! The frame-repeat baseline: frame t is predicted as frame t-1.

use super::{Predictor, check_history};
use crate::Result;
use crate::plane::Plane;

/// Predicts frame t as a copy of frame t-1 (what a plain decoder shows on loss).
#[derive(Debug, Clone, Copy, Default)]
pub struct Repeat;

impl Predictor for Repeat {
    fn name(&self) -> &'static str {
        "repeat"
    }

    fn history_len(&self) -> usize {
        1
    }

    fn predict_into(&mut self, history: &[&Plane<u8>], out: &mut Plane<u8>) -> Result<()> {
        let (width, height) = check_history(history)?;
        out.reshape(width, height, 0);
        out.data_mut().copy_from_slice(history[0].data());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeat_copies_the_newest_frame() {
        let older = Plane::filled(3, 2, 7u8);
        let newest = Plane::from_fn(3, 2, |x, y| (x + 10 * y) as u8);
        let predicted = Repeat.predict(&[&newest, &older]).unwrap();
        assert_eq!(predicted, newest);
    }

    #[test]
    fn empty_or_mismatched_history_is_an_error() {
        assert!(Repeat.predict(&[]).is_err());
        let a = Plane::filled(3, 2, 0u8);
        let b = Plane::filled(2, 3, 0u8);
        assert!(Repeat.predict(&[&a, &b]).is_err());
    }
}
