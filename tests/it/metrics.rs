//! Integration tests: PSNR and SSIM against scikit-image fixtures
//! (`scripts/ssim_fixtures.py` writes `tests/data/ssim/fixtures.json`).

use serde_json::Value;
use wavegate::Plane;
use wavegate::metrics::{Ssim, psnr, ssim};

fn plane(case: &Value, key: &str) -> Plane<u8> {
    let w = case["width"].as_u64().expect("width") as usize;
    let h = case["height"].as_u64().expect("height") as usize;
    let data = case[key]
        .as_array()
        .expect("samples")
        .iter()
        .map(|v| v.as_u64().expect("sample") as u8)
        .collect();
    Plane::from_vec(w, h, data).expect("fixture size")
}

#[test]
fn ssim_and_psnr_match_scikit_image() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ssim/fixtures.json");
    let text = std::fs::read_to_string(path).expect("tests/data/ssim/fixtures.json is committed");
    let fixtures: Value = serde_json::from_str(&text).expect("valid JSON");
    let cases = fixtures["cases"].as_array().expect("cases");
    assert!(cases.len() >= 5);
    let mut kept = Ssim::new();
    for case in cases {
        let name = case["name"].as_str().expect("name");
        let (a, b) = (plane(case, "a"), plane(case, "b"));
        let want = case["ssim"].as_f64().expect("ssim");
        let got = ssim(&a, &b).unwrap();
        assert!(
            (got - want).abs() < 1e-4,
            "{name}: ssim {got}, skimage {want}"
        );
        // The kept workspace gives the same number whatever size it saw before.
        assert_eq!(kept.compute(&a, &b).unwrap(), got, "{name}: kept workspace");
        let want_psnr = case["psnr"].as_f64().expect("psnr");
        let got_psnr = psnr(&a, &b).unwrap();
        assert!(
            (got_psnr - want_psnr).abs() < 1e-9,
            "{name}: psnr {got_psnr}, skimage {want_psnr}"
        );
    }
}
