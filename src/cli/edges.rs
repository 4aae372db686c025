//! `wavegate edges`: writes the edge map of an image as an 8-bit grey PNG.

use super::out::outln;
use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use wavegate::edges::wavelet_edges::{WaveletEdgeOptions, wavelet_binary, wavelet_edges};
use wavegate::edges::{Method, binary, detect};
use wavegate::imageio::Limits;
use wavegate::plane::Plane;
use wavegate::wavelet::Wavelet;

/// Which quantile of the strength maps to white in the viewing scale (see [`strength_to_u8`]).
pub const VIEW_QUANTILE: f32 = 0.99;

/// The edge detectors, as spelled on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// The lifting-wavelet edge detector (grey-level strength from the detail coefficients).
    Wavelet,
    /// Sobel 3×3 gradient magnitude.
    Sobel,
    /// Prewitt 3×3 gradient magnitude.
    Prewitt,
    /// Roberts cross 2×2 gradient magnitude.
    Roberts,
    /// Canny: Gaussian smoothing, Sobel gradient, thinning, hysteresis.
    Canny,
    /// Zero-crossings of the Laplacian of Gaussian.
    Log,
    /// Colour boundaries: CIELAB wavelet gradients, levels 1-4, logistic model fitted on BSDS train.
    Boundary,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::Wavelet => Method::Wavelet,
            MethodArg::Sobel => Method::Sobel,
            MethodArg::Prewitt => Method::Prewitt,
            MethodArg::Roberts => Method::Roberts,
            MethodArg::Canny => Method::Canny,
            MethodArg::Log => Method::Log,
            MethodArg::Boundary => Method::Boundary,
        }
    }
}

/// The wavelets, as spelled on the command line (shared by `edges`, `wavelet` and `bench`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WaveletArg {
    /// Lazy wavelet: even/odd split only (the paper's fastest choice).
    Lazy,
    /// Haar.
    Haar,
    /// Daubechies 4-tap (two vanishing moments), by its lifting factorisation.
    Db2,
    /// CDF 5/3 (LeGall, JPEG 2000 reversible), bior2.2 in PyWavelets.
    Cdf53,
    /// CDF 9/7 (JPEG 2000 irreversible), bior4.4 in PyWavelets.
    Cdf97,
}

impl From<WaveletArg> for Wavelet {
    fn from(w: WaveletArg) -> Wavelet {
        match w {
            WaveletArg::Lazy => Wavelet::Lazy,
            WaveletArg::Haar => Wavelet::Haar,
            WaveletArg::Db2 => Wavelet::Db2,
            WaveletArg::Cdf53 => Wavelet::Cdf53,
            WaveletArg::Cdf97 => Wavelet::Cdf97,
        }
    }
}

/// Arguments of `wavegate edges`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Without --binary the PNG shows the grey-level edge strength: 0 is no edge, and the \
        strength is scaled linearly so that its 99th percentile becomes 255 (stronger values \
        clip to white; when that percentile is 0 the maximum is used instead). With --binary \
        it shows the thinned, hysteresis-thresholded edge map: 255 on an edge pixel, 0 elsewhere \
        (thresholds chosen automatically from the strength histogram).\n\n\
        The input is any PNG, JPEG, PGM/PPM, BMP, GIF or TIFF file; colour is converted to \
        grey (BT.601 luma). Files over the size limits (16384 x 16384 pixels, 512 MiB decoded, \
        256 MiB on disk) are refused before decoding."
)]
pub struct Args {
    /// Input image file; `-` reads one image from stdin.
    pub input: PathBuf,

    /// Output PNG file (overwritten if it exists).
    #[arg(short, long, value_name = "OUTPUT.png")]
    pub output: PathBuf,

    /// Edge detector.
    #[arg(long, value_enum, default_value_t = MethodArg::Wavelet)]
    pub method: MethodArg,

    /// Wavelet whose detail coefficients measure the edges (--method wavelet only)
    /// [default: the detector's default]
    #[arg(long, value_enum)]
    pub wavelet: Option<WaveletArg>,

    /// Number of decomposition levels the wavelet detector combines (--method wavelet only)
    /// [default: the detector's default]
    #[arg(long, value_name = "N")]
    pub levels: Option<NonZeroUsize>,

    /// Finest decomposition level the wavelet detector uses, 1 = the finest (--method wavelet
    /// only) [default: the detector's default]
    #[arg(long, value_name = "N")]
    pub first_level: Option<NonZeroUsize>,

    /// Write the binary edge map (0/255, thinned + hysteresis) instead of the grey strength.
    #[arg(long)]
    pub binary: bool,
}

/// What was written, for the `--json` summary.
#[derive(Debug, serde::Serialize)]
struct Summary<'a> {
    input: &'a std::path::Path,
    output: &'a std::path::Path,
    method: &'static str,
    /// The wavelet detector's settings (wavelet method only).
    #[serde(skip_serializing_if = "Option::is_none")]
    wavelet: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    levels: Option<usize>,
    width: usize,
    height: usize,
    /// "strength" or "binary".
    map: &'static str,
    /// The strength that maps to 255 (strength maps only).
    #[serde(skip_serializing_if = "Option::is_none")]
    white_at: Option<f32>,
    /// Fraction of pixels marked as edges (binary maps only).
    #[serde(skip_serializing_if = "Option::is_none")]
    edge_fraction: Option<f64>,
}

/// Runs `wavegate edges`.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    super::picture::check_output(&args.output, json)?;
    let method = Method::from(args.method);
    if method != Method::Wavelet
        && (args.wavelet.is_some() || args.levels.is_some() || args.first_level.is_some())
    {
        bail!(
            "--wavelet, --levels and --first-level apply to --method wavelet only (got --method {})",
            method.name()
        );
    }
    let mut options = WaveletEdgeOptions::default();
    if let Some(w) = args.wavelet {
        options.wavelet = w.into();
    }
    if let Some(n) = args.levels {
        options.levels = n.get();
    }
    if let Some(n) = args.first_level {
        options.first_level = n.get();
    }
    options.validate()?;

    let grey = super::input::read_grey_input(&args.input, &Limits::default())?;
    let (width, height) = grey.dims();
    let (picture, white_at, edge_fraction) = if args.binary {
        let map = binary_map(method, &grey, &options)?;
        let on = map.data().iter().filter(|&&v| v != 0).count();
        let fraction = on as f64 / map.data().len().max(1) as f64;
        (map, None, Some(fraction))
    } else {
        let strength = strength_map(method, &grey, &options)?;
        let view = strength_to_u8(&strength, VIEW_QUANTILE);
        (view.picture, Some(view.white_at), None)
    };
    super::picture::write_grey(&picture, &args.output)?;
    if super::picture::on_stdout(&args.output) {
        return Ok(ExitCode::SUCCESS);
    }

    let summary = Summary {
        input: &args.input,
        output: &args.output,
        method: method.name(),
        wavelet: (method == Method::Wavelet).then(|| options.wavelet.name()),
        levels: (method == Method::Wavelet).then_some(options.levels),
        width,
        height,
        map: if args.binary { "binary" } else { "strength" },
        white_at,
        edge_fraction,
    };
    if json {
        outln!("{}", serde_json::to_string(&summary)?);
    } else {
        outln!(
            "wrote {} ({}x{}, {} {} map)",
            args.output.display(),
            width,
            height,
            summary.method,
            summary.map
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The grey-level edge strength of `method` (default settings, `options` for the wavelet).
fn strength_map(
    method: Method,
    grey: &Plane<u8>,
    options: &WaveletEdgeOptions,
) -> wavegate::Result<Plane<f32>> {
    Ok(match method {
        Method::Wavelet => wavelet_edges(grey, options)?.strength,
        other => detect(other, grey)?.strength,
    })
}

/// The 0/255 edge map of `method` (default settings, `options` for the wavelet, whose
/// thresholds come from the histogram of its thinned strength).
fn binary_map(
    method: Method,
    grey: &Plane<u8>,
    options: &WaveletEdgeOptions,
) -> wavegate::Result<Plane<u8>> {
    match method {
        Method::Wavelet => wavelet_binary(grey, options, None),
        other => binary(other, grey),
    }
}

/// An 8-bit picture of a strength plane and the strength that became white.
#[derive(Debug)]
pub struct ViewScale {
    /// The picture: `round(255 · s / white_at)`, clamped to 0..=255.
    pub picture: Plane<u8>,
    /// The strength mapped to 255.
    pub white_at: f32,
}

/// Scales strength for viewing: the `quantile` (in 0..=1) of all samples maps to 255, larger
/// values clip; when that quantile is 0 (mostly flat images) the maximum is used instead,
/// and an all-zero plane stays black. Non-finite samples are treated as 0.
pub fn strength_to_u8(strength: &Plane<f32>, quantile: f32) -> ViewScale {
    let mut values: Vec<f32> = strength
        .data()
        .iter()
        .map(|&v| if v.is_finite() { v.max(0.0) } else { 0.0 })
        .collect();
    let mut white_at = 0.0;
    if !values.is_empty() {
        let q = quantile.clamp(0.0, 1.0);
        let k = ((values.len() - 1) as f32 * q).round() as usize;
        let (_, kth, _) = values.select_nth_unstable_by(k, f32::total_cmp);
        white_at = *kth;
        if white_at <= 0.0 {
            white_at = values.iter().copied().fold(0.0, f32::max);
        }
    }
    let picture = strength.map(|v| {
        if v.is_finite() && white_at > 0.0 {
            (v * 255.0 / white_at).round().clamp(0.0, 255.0) as u8
        } else {
            0
        }
    });
    ViewScale { picture, white_at }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Slow obvious reference: sort everything, take the quantile's index.
    fn reference_white(values: &[f32], q: f32) -> f32 {
        let mut v: Vec<f32> = values.iter().map(|&x| x.max(0.0)).collect();
        v.sort_by(f32::total_cmp);
        let k = ((v.len() - 1) as f32 * q).round() as usize;
        if v[k] > 0.0 { v[k] } else { *v.last().unwrap() }
    }

    #[test]
    fn view_scale_matches_sorted_quantile() {
        // A fixed pseudo-random plane (LCG) with a few huge outliers.
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1 << 24) as f32
        };
        let mut p = Plane::from_fn(37, 23, |_, _| next() * 100.0);
        p.set(3, 4, 1e6);
        p.set(30, 20, 5e5);
        for q in [0.5, 0.9, 0.99, 1.0] {
            let view = strength_to_u8(&p, q);
            let want = reference_white(p.data(), q);
            assert_eq!(view.white_at, want, "quantile {q}");
            for (&s, &g) in p.data().iter().zip(view.picture.data()) {
                let expect = (s * 255.0 / want).round().clamp(0.0, 255.0) as u8;
                assert_eq!(g, expect);
            }
        }
        // The outliers clip to white instead of darkening the rest.
        let view = strength_to_u8(&p, 0.99);
        assert_eq!(view.picture.get(3, 4), 255);
        assert!(view.white_at < 1000.0);
    }

    #[test]
    fn view_scale_flat_and_sparse_planes() {
        let zero = Plane::<f32>::new(5, 4);
        let view = strength_to_u8(&zero, 0.99);
        assert_eq!(view.white_at, 0.0);
        assert!(view.picture.data().iter().all(|&v| v == 0));

        // One edge pixel in a flat image: the 99th percentile is 0, so the maximum is used.
        let mut sparse = Plane::<f32>::new(20, 20);
        sparse.set(7, 7, 3.0);
        sparse.set(8, 7, f32::NAN);
        let view = strength_to_u8(&sparse, 0.99);
        assert_eq!(view.white_at, 3.0);
        assert_eq!(view.picture.get(7, 7), 255);
        assert_eq!(view.picture.get(8, 7), 0);
    }
}
