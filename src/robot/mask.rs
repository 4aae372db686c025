//! The obstacle mask: the wavelet detector's binary edges, kept where they are strong enough
//! and belong to a long enough 8-connected chain (texture and noise are not obstacles).
//!
//! Three entries, so that a caller who already ran the wavelet transform (the HRI loop runs
//! one per frame) does not run it twice: from the grey frame
//! ([`obstacle_mask_from_frame_into`]), from an already computed [`EdgeMap`]
//! ([`obstacle_mask_from_edge_map_into`]: thinning and hysteresis, then the filter), or from
//! an already computed binary edge plane and its strength ([`obstacle_mask_from_binary_into`]:
//! the filter only).

use crate::edges::EdgeMap;
use crate::edges::hysteresis::{HysteresisScratch, ThresholdChoice, hysteresis_with};
use crate::edges::nms::non_max_suppression_into;
use crate::edges::wavelet_edges::{WaveletEdgeOptions, WaveletEdgeWorkspace, wavelet_edges_into};
use crate::error::{Error, Result};
use crate::plane::Plane;

/// Which edges count as obstacles.
#[derive(Clone, Debug, PartialEq)]
pub struct ObstacleMaskOptions {
    /// The wavelet detector's settings (the [`obstacle_mask_from_frame_into`] entry only).
    pub edges: WaveletEdgeOptions,
    /// The hysteresis thresholds of the binary edges (the frame and edge-map entries).
    pub thresholds: ThresholdChoice,
    /// An edge pixel whose strength (grey levels, the detector's scale) is below this is not
    /// an obstacle. Default 16: faint shading and sensor noise are dropped.
    pub min_strength: f32,
    /// An 8-connected chain of obstacle pixels shorter than this many pixels is dropped (fine
    /// texture, specks). Default 12; 1 keeps every chain.
    pub min_length: usize,
}

impl Default for ObstacleMaskOptions {
    fn default() -> Self {
        ObstacleMaskOptions {
            edges: WaveletEdgeOptions::boundaries(),
            thresholds: ThresholdChoice::default(),
            min_strength: 16.0,
            min_length: 12,
        }
    }
}

impl ObstacleMaskOptions {
    /// Checks every setting.
    pub fn validate(&self) -> Result<()> {
        self.edges.validate()?;
        self.thresholds.validate()?;
        if !(self.min_strength.is_finite() && self.min_strength >= 0.0) {
            return Err(Error::Parameter {
                name: "min_strength",
                value: self.min_strength.to_string(),
                expected: "a finite strength of at least 0",
            });
        }
        if self.min_length == 0 {
            return Err(Error::Parameter {
                name: "min_length",
                value: "0".into(),
                expected: "a chain length of at least 1 pixel",
            });
        }
        Ok(())
    }
}

/// What the filter kept, for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MaskStats {
    /// Binary edge pixels in the input.
    pub edge_pixels: usize,
    /// Of those, the pixels kept as obstacles.
    pub obstacle_pixels: usize,
    /// Chains kept.
    pub chains_kept: usize,
    /// Chains dropped (too short).
    pub chains_dropped: usize,
}

/// Buffers the mask entries reuse from frame to frame.
#[derive(Clone, Debug)]
pub struct ObstacleMaskWorkspace {
    edge_ws: WaveletEdgeWorkspace,
    map: EdgeMap,
    thinned: Plane<f32>,
    binary: Plane<u8>,
    hysteresis: HysteresisScratch,
    chains: ChainScratch,
}

impl Default for ObstacleMaskWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl ObstacleMaskWorkspace {
    /// An empty workspace (buffers grow on first use).
    pub fn new() -> Self {
        ObstacleMaskWorkspace {
            edge_ws: WaveletEdgeWorkspace::new(),
            map: EdgeMap::new(0, 0),
            thinned: Plane::new(0, 0),
            binary: Plane::new(0, 0),
            hysteresis: HysteresisScratch::default(),
            chains: ChainScratch::default(),
        }
    }

    /// The binary edges of the last frame or edge-map call (0/255, before the filter).
    pub fn binary_edges(&self) -> &Plane<u8> {
        &self.binary
    }
}

/// Scratch of the chain filter: a padded candidate map, the walk stack, the current chain.
#[derive(Clone, Debug, Default)]
struct ChainScratch {
    padded: Vec<u8>,
    stack: Vec<u32>,
    chain: Vec<u32>,
}

/// The obstacle mask (0/255) of a grey frame: the wavelet edges, thinned, hysteresis, then
/// the strength and length filter.
///
/// ```
/// use wavegate::Plane;
/// use wavegate::robot::{ObstacleMaskOptions, ObstacleMaskWorkspace,
///     obstacle_mask_from_frame_into};
/// let frame = Plane::from_fn(64, 48, |x, _| if x >= 32 { 200u8 } else { 40 });
/// let (mut ws, mut mask) = (ObstacleMaskWorkspace::new(), Plane::new(0, 0));
/// let stats = obstacle_mask_from_frame_into(&frame, &ObstacleMaskOptions::default(),
///     &mut ws, &mut mask)?;
/// assert!(stats.obstacle_pixels >= 40 && mask.get(31, 24) == 255);
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn obstacle_mask_from_frame_into(
    grey: &Plane<u8>,
    options: &ObstacleMaskOptions,
    ws: &mut ObstacleMaskWorkspace,
    out: &mut Plane<u8>,
) -> Result<MaskStats> {
    options.validate()?;
    wavelet_edges_into(grey, &options.edges, &mut ws.edge_ws, &mut ws.map)?;
    binary_and_filter(options, ws, None, out)
}

/// The obstacle mask of an already computed edge map (thinning, hysteresis, filter); the
/// map's strength is the one `min_strength` applies to.
pub fn obstacle_mask_from_edge_map_into(
    map: &EdgeMap,
    options: &ObstacleMaskOptions,
    ws: &mut ObstacleMaskWorkspace,
    out: &mut Plane<u8>,
) -> Result<MaskStats> {
    options.validate()?;
    check_same(
        "edge map gradient",
        map.strength.dims(),
        map.gx.dims(),
        map.gy.dims(),
    )?;
    binary_and_filter(options, ws, Some(map), out)
}

/// Shared tail of the frame and edge-map entries: `map` is `ws.map` when `None`.
fn binary_and_filter(
    options: &ObstacleMaskOptions,
    ws: &mut ObstacleMaskWorkspace,
    map: Option<&EdgeMap>,
    out: &mut Plane<u8>,
) -> Result<MaskStats> {
    let map = map.unwrap_or(&ws.map);
    non_max_suppression_into(map, &mut ws.thinned);
    let t = options.thresholds.resolve(&ws.thinned);
    hysteresis_with(&ws.thinned, t, &mut ws.hysteresis, &mut ws.binary);
    filter_chains(&ws.binary, &map.strength, options, &mut ws.chains, out)
}

/// The obstacle mask of an already computed binary edge plane (nonzero = edge) and the
/// edge strength of the same frame: the strength and length filter only.
pub fn obstacle_mask_from_binary_into(
    binary: &Plane<u8>,
    strength: &Plane<f32>,
    options: &ObstacleMaskOptions,
    ws: &mut ObstacleMaskWorkspace,
    out: &mut Plane<u8>,
) -> Result<MaskStats> {
    options.validate()?;
    if binary.dims() != strength.dims() {
        return Err(Error::Shape {
            what: "edge strength beside the binary edges",
            expected: format!("{}x{}", binary.width(), binary.height()),
            got: format!("{}x{}", strength.width(), strength.height()),
        });
    }
    filter_chains(binary, strength, options, &mut ws.chains, out)
}

fn check_same(
    what: &'static str,
    a: (usize, usize),
    b: (usize, usize),
    c: (usize, usize),
) -> Result<()> {
    if a != b || a != c {
        return Err(Error::Shape {
            what,
            expected: format!("{}x{} like the strength", a.0, a.1),
            got: format!("{}x{} and {}x{}", b.0, b.1, c.0, c.1),
        });
    }
    Ok(())
}

/// Candidate = edge and strong enough; chains of candidates (8-connected) shorter than
/// `min_length` are dropped.
fn filter_chains(
    binary: &Plane<u8>,
    strength: &Plane<f32>,
    options: &ObstacleMaskOptions,
    s: &mut ChainScratch,
    out: &mut Plane<u8>,
) -> Result<MaskStats> {
    let (w, h) = binary.dims();
    crate::edges::fit(out, w, h, 0);
    out.data_mut().fill(0);
    let mut stats = MaskStats::default();
    if w == 0 || h == 0 {
        return Ok(stats);
    }
    // A one-pixel border of zeros so that the walk needs no bounds tests.
    let pw = w + 2;
    s.padded.clear();
    s.padded.resize(pw * (h + 2), 0);
    let min = options.min_strength;
    for y in 0..h {
        let row = &mut s.padded[(y + 1) * pw + 1..(y + 1) * pw + 1 + w];
        for ((c, &b), &st) in row.iter_mut().zip(binary.row(y)).zip(strength.row(y)) {
            stats.edge_pixels += usize::from(b != 0);
            // `st >= min` is false for NaN: a NaN strength is not an obstacle.
            *c = u8::from(b != 0 && st >= min);
        }
    }
    let offsets = [
        1isize,
        -1,
        pw as isize,
        -(pw as isize),
        pw as isize + 1,
        pw as isize - 1,
        -(pw as isize) + 1,
        -(pw as isize) - 1,
    ];
    for seed in pw..pw * (h + 1) {
        if s.padded[seed] != 1 {
            continue;
        }
        s.padded[seed] = 2; // visited
        s.stack.clear();
        s.chain.clear();
        s.stack.push(seed as u32);
        while let Some(i) = s.stack.pop() {
            s.chain.push(i);
            for o in offsets {
                // The border is never 1, so a candidate's neighbours are all in range.
                let j = (i as isize + o) as usize;
                if s.padded[j] == 1 {
                    s.padded[j] = 2;
                    s.stack.push(j as u32);
                }
            }
        }
        if s.chain.len() >= options.min_length {
            stats.chains_kept += 1;
            stats.obstacle_pixels += s.chain.len();
            let data = out.data_mut();
            for &i in &s.chain {
                let (py, px) = (i as usize / pw, i as usize % pw);
                data[(py - 1) * w + (px - 1)] = 255;
            }
        } else {
            stats.chains_dropped += 1;
        }
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Slow reference: label components by repeated relaxation, then count sizes.
    fn reference(
        binary: &Plane<u8>,
        strength: &Plane<f32>,
        min_s: f32,
        min_len: usize,
    ) -> Plane<u8> {
        let (w, h) = binary.dims();
        let cand = |x: usize, y: usize| binary.get(x, y) != 0 && strength.get(x, y) >= min_s;
        let mut label: Vec<usize> = (0..w * h).collect();
        loop {
            let mut changed = false;
            for y in 0..h {
                for x in 0..w {
                    if !cand(x, y) {
                        continue;
                    }
                    for dy in -1i64..=1 {
                        for dx in -1i64..=1 {
                            let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                            if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                                continue;
                            }
                            let (nx, ny) = (nx as usize, ny as usize);
                            if cand(nx, ny) && label[ny * w + nx] < label[y * w + x] {
                                label[y * w + x] = label[ny * w + nx];
                                changed = true;
                            }
                        }
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let mut size = vec![0usize; w * h];
        for y in 0..h {
            for x in 0..w {
                if cand(x, y) {
                    size[label[y * w + x]] += 1;
                }
            }
        }
        Plane::from_fn(w, h, |x, y| {
            if cand(x, y) && size[label[y * w + x]] >= min_len {
                255
            } else {
                0
            }
        })
    }

    #[test]
    fn filter_equals_reference_on_random_planes() {
        let mut state = 99u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            state >> 8
        };
        let mut ws = ObstacleMaskWorkspace::new();
        let mut out = Plane::new(0, 0);
        for (w, h) in [(1, 1), (13, 7), (30, 22), (5, 40)] {
            let binary = Plane::from_fn(w, h, |_, _| if next() % 3 == 0 { 255u8 } else { 0 });
            let strength = Plane::from_fn(w, h, |_, _| (next() % 100) as f32);
            for (min_s, min_len) in [(0.0, 1), (20.0, 3), (50.0, 6)] {
                let options = ObstacleMaskOptions {
                    min_strength: min_s,
                    min_length: min_len,
                    ..Default::default()
                };
                let stats =
                    obstacle_mask_from_binary_into(&binary, &strength, &options, &mut ws, &mut out)
                        .unwrap();
                let want = reference(&binary, &strength, min_s, min_len);
                assert_eq!(out, want, "{w}x{h} {min_s} {min_len}");
                let on = want.data().iter().filter(|&&v| v != 0).count();
                assert_eq!(stats.obstacle_pixels, on);
            }
        }
    }

    #[test]
    fn texture_is_dropped_and_walls_kept() {
        // A long strong line, a weak long line and isolated strong specks.
        let binary = Plane::from_fn(40, 20, |x, y| {
            u8::from(y == 5 || y == 12 || (y == 17 && x % 4 == 0)) * 255
        });
        let strength = Plane::from_fn(40, 20, |_, y| if y == 12 { 5.0 } else { 100.0 });
        let mut ws = ObstacleMaskWorkspace::new();
        let mut out = Plane::new(0, 0);
        let stats = obstacle_mask_from_binary_into(
            &binary,
            &strength,
            &ObstacleMaskOptions::default(),
            &mut ws,
            &mut out,
        )
        .unwrap();
        assert!((0..40).all(|x| out.get(x, 5) == 255));
        assert!((0..40).all(|x| out.get(x, 12) == 0 && out.get(x, 17) == 0));
        assert_eq!(stats.chains_kept, 1);
        assert_eq!(stats.chains_dropped, 10);
    }

    #[test]
    fn entries_agree_and_bad_options_are_refused() {
        let frame = Plane::from_fn(48, 40, |x, y| if x > 20 && y > 10 { 220u8 } else { 30 });
        let options = ObstacleMaskOptions::default();
        let mut ws = ObstacleMaskWorkspace::new();
        let (mut a, mut b, mut c) = (Plane::new(0, 0), Plane::new(0, 0), Plane::new(0, 0));
        obstacle_mask_from_frame_into(&frame, &options, &mut ws, &mut a).unwrap();
        let map = crate::edges::wavelet_edges::wavelet_edges(&frame, &options.edges).unwrap();
        obstacle_mask_from_edge_map_into(&map, &options, &mut ws, &mut b).unwrap();
        let binary = ws.binary_edges().clone();
        obstacle_mask_from_binary_into(&binary, &map.strength, &options, &mut ws, &mut c).unwrap();
        assert_eq!(a, b);
        assert_eq!(a, c);
        assert!(a.data().contains(&255));
        for bad in [
            ObstacleMaskOptions {
                min_length: 0,
                ..Default::default()
            },
            ObstacleMaskOptions {
                min_strength: -1.0,
                ..Default::default()
            },
        ] {
            assert!(obstacle_mask_from_frame_into(&frame, &bad, &mut ws, &mut a).is_err());
        }
        let short = Plane::<f32>::new(3, 3);
        assert!(
            obstacle_mask_from_binary_into(&binary, &short, &options, &mut ws, &mut c).is_err()
        );
    }
}
