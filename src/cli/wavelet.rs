//! `wavegate wavelet`: writes the multi-level 2-D wavelet decomposition of an image as the
//! classic mosaic picture (8-bit grey PNG).

use super::out::outln;
use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use wavegate::imageio::Limits;
use wavegate::wavelet::{Boundary, MosaicOptions, Wavelet, mosaic, wavedec2};

use super::edges::WaveletArg;

/// Boundary modes, as spelled on the command line (PyWavelets' mode names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BoundaryArg {
    /// Periodic extension: ceil(n/2) coefficients per band (the mosaic is about the image size).
    Periodization,
    /// Half-sample mirror: slightly redundant bands for wavelets longer than Haar.
    Symmetric,
}

impl From<BoundaryArg> for Boundary {
    fn from(b: BoundaryArg) -> Boundary {
        match b {
            BoundaryArg::Periodization => Boundary::Periodization,
            BoundaryArg::Symmetric => Boundary::Symmetric,
        }
    }
}

/// Arguments of `wavegate wavelet`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "The picture puts the coarsest approximation in the top-left corner \
    and each level's detail bands around it (H top-right, V bottom-left, D bottom-right), \
    finest level outermost, with a white line between quadrants. The approximation is \
    stretched from its minimum to its maximum; each detail band shows sqrt(|c| / max|c|) of \
    its own coefficients, so that faint edges stay visible at every level.\n\n\
    --levels may be at most log2 of the image's smaller side."
)]
pub struct Args {
    /// Input image file (PNG, JPEG, PGM/PPM, BMP, GIF or TIFF; colour is converted to grey); `-` reads one image from stdin.
    pub input: PathBuf,

    /// Output PNG file (overwritten if it exists).
    #[arg(short, long, value_name = "OUT.png")]
    pub output: PathBuf,

    /// Wavelet of the lifting transform.
    #[arg(long, value_enum, default_value_t = WaveletArg::Haar)]
    pub wavelet: WaveletArg,

    /// Number of decomposition levels.
    #[arg(long, value_name = "N", default_value = "3")]
    pub levels: NonZeroUsize,

    /// How the transform extends the image beyond its borders.
    #[arg(long, value_enum, default_value_t = BoundaryArg::Periodization)]
    pub boundary: BoundaryArg,

    /// Width in pixels of the white lines between quadrants (0 for none, at most 32).
    #[arg(long, value_name = "PIXELS", default_value_t = 1,
          value_parser = clap::value_parser!(u8).range(0..=32))]
    pub gap: u8,
}

/// What was written, for the `--json` summary.
#[derive(Debug, serde::Serialize)]
struct Summary<'a> {
    input: &'a std::path::Path,
    output: &'a std::path::Path,
    wavelet: &'static str,
    boundary: &'static str,
    levels: usize,
    /// Size of the input image.
    width: usize,
    height: usize,
    /// Size of the mosaic picture.
    mosaic_width: usize,
    mosaic_height: usize,
}

/// The deepest decomposition that still leaves at least one sample per band side.
fn max_levels(width: usize, height: usize) -> usize {
    width.min(height).max(1).ilog2() as usize
}

/// Runs `wavegate wavelet`.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    super::picture::check_output(&args.output, json)?;
    let wavelet = Wavelet::from(args.wavelet);
    let boundary = Boundary::from(args.boundary);
    let levels = args.levels.get();
    let grey = super::input::read_grey_input(&args.input, &Limits::default())?;
    let (width, height) = grey.dims();
    let deepest = max_levels(width, height);
    if levels > deepest {
        bail!(
            "{}: --levels {levels} is too deep for a {width}x{height} image (at most {deepest})",
            args.input.display()
        );
    }
    let dec = wavedec2(&grey.to_f32(), wavelet, boundary, levels)?;
    let picture = mosaic(
        &dec,
        &MosaicOptions {
            gap: usize::from(args.gap),
        },
    );
    super::picture::write_grey(&picture, &args.output)?;
    if super::picture::on_stdout(&args.output) {
        return Ok(ExitCode::SUCCESS);
    }

    let summary = Summary {
        input: &args.input,
        output: &args.output,
        wavelet: wavelet.name(),
        boundary: boundary.name(),
        levels,
        width,
        height,
        mosaic_width: picture.width(),
        mosaic_height: picture.height(),
    };
    if json {
        outln!("{}", serde_json::to_string(&summary)?);
    } else {
        outln!(
            "wrote {} ({}x{} mosaic, {} levels of {} / {})",
            args.output.display(),
            picture.width(),
            picture.height(),
            levels,
            summary.wavelet,
            summary.boundary
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deepest_level_leaves_one_sample() {
        assert_eq!(max_levels(481, 321), 8); // 321 / 2^8 ≈ 1.25
        assert_eq!(max_levels(640, 480), 8);
        assert_eq!(max_levels(1, 100), 0);
        assert_eq!(max_levels(2, 2), 1);
        assert_eq!(max_levels(0, 5), 0);
    }
}
