//! Linear extrapolation baseline: frame t predicted as 2·f[t−1] − f[t−2], clipped to 0..=255.

use super::{Predictor, check_history};
use crate::Result;
use crate::plane::Plane;

/// Predicts each pixel by extending its change over the last two frames (no motion).
///
/// With one frame of history it repeats it. This is what "constant velocity" means with no
/// motion estimation at all: it doubles every temporal change, so on moving content it is
/// worse than repeating (the baseline that shows why motion is needed).
#[derive(Debug, Clone, Copy, Default)]
pub struct Linear;

impl Predictor for Linear {
    fn name(&self) -> &'static str {
        "linear"
    }

    fn history_len(&self) -> usize {
        2
    }

    fn predict_into(&mut self, history: &[&Plane<u8>], out: &mut Plane<u8>) -> Result<()> {
        let (width, height) = check_history(history)?;
        out.reshape(width, height, 0);
        let Some(older) = history.get(1) else {
            out.data_mut().copy_from_slice(history[0].data());
            return Ok(());
        };
        let samples = out
            .data_mut()
            .iter_mut()
            .zip(history[0].data().iter().zip(older.data()));
        for (o, (&a, &b)) in samples {
            *o = (2 * i16::from(a) - i16::from(b)).clamp(0, 255) as u8;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extrapolates_and_clips() {
        let older = Plane::from_vec(4, 1, vec![10, 200, 100, 0]).unwrap();
        let newest = Plane::from_vec(4, 1, vec![20, 250, 90, 255]).unwrap();
        let p = Linear.predict(&[&newest, &older]).unwrap();
        assert_eq!(p.data(), &[30, 255, 80, 255]);
        assert_eq!(Linear.predict(&[&newest]).unwrap(), newest);
    }
}
