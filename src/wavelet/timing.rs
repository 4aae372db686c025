//! Release-mode timing of the transforms at 640×480 (an ignored test: run with
//! `cargo test --release --lib wavelet::timing -- --ignored --nocapture`). Never asserts a time.

#[cfg(test)]
mod tests {
    use crate::plane::Plane;
    use crate::wavelet::{Boundary, Level2d, Wavelet, dwt2_into, lwt2_into};
    use std::time::Instant;

    fn median_ms(mut f: impl FnMut(), reps: usize) -> f64 {
        f();
        let mut t: Vec<f64> = (0..reps)
            .map(|_| {
                let s = Instant::now();
                f();
                s.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t[reps / 2]
    }

    #[test]
    #[ignore = "timing; run in release with --ignored --nocapture"]
    fn transforms_640x480() {
        let img = Plane::from_fn(640, 480, |x, y| ((x * 7 + y * 13) % 256) as f32);
        let mut level = Level2d::new();
        for w in Wavelet::ALL {
            for b in [Boundary::Periodization, Boundary::Symmetric] {
                let ms = median_ms(|| lwt2_into(&img, w, b, &mut level).unwrap(), 101);
                println!("lwt2 {:6} {:13} {ms:.4} ms", w.name(), b.name());
            }
        }
        let grey = img.map(|v| v as u8);
        let mut ws = crate::edges::wavelet_edges::WaveletEdgeWorkspace::new();
        let mut map = crate::edges::EdgeMap::new(0, 0);
        use crate::edges::wavelet_edges::{
            WaveletBinaryWorkspace, WaveletEdgeOptions, wavelet_binary_into, wavelet_edges_into,
        };
        let presets = [
            ("default", WaveletEdgeOptions::default()),
            ("boundaries", WaveletEdgeOptions::boundaries()),
            (
                "haar-1",
                WaveletEdgeOptions {
                    levels: 1,
                    ..Default::default()
                },
            ),
            (
                "cdf97-2",
                WaveletEdgeOptions {
                    wavelet: Wavelet::Cdf97,
                    ..Default::default()
                },
            ),
        ];
        let mut bws = WaveletBinaryWorkspace::new();
        let mut bin = Plane::new(0, 0);
        for (name, o) in &presets {
            let ms = median_ms(
                || wavelet_edges_into(&grey, o, &mut ws, &mut map).unwrap(),
                51,
            );
            let bms = median_ms(
                || {
                    wavelet_binary_into(&grey, o, None, &mut bws, &mut bin).unwrap();
                },
                31,
            );
            println!("edges {name:10} strength {ms:.4} ms, binary {bms:.4} ms");
        }
        for w in [Wavelet::Haar, Wavelet::Db2] {
            let b = Boundary::Periodization;
            let ms = median_ms(|| dwt2_into(&img, w, b, &mut level).unwrap(), 51);
            println!("dwt2 {:6} {:13} {ms:.4} ms", w.name(), b.name());
        }
    }
}
