//! Tuning harness for the face features (issue 11): every variant scored on tuning splits
//! made of AT&T images 1-5 only (the enrolment half of att-5-5), so that no setting is
//! chosen on a protocol's own probes. Usage:
//! `cargo run --release --example face_tune -- DIR [aug|fuse|final|cohort] [--report]`
//! (`--report` adds the att-5-5 and att-open figures of every variant, for the record only).

use std::path::PathBuf;

use wavegate::eval::biometric::faces::{Layout, scan};
use wavegate::eval::biometric::{KnownProbe, eer, fnmr_at_fmr, identification_rate_at_fpir};
use wavegate::face::{
    Acquisition, FacePipeline, FeatureOptions, Mirror, PipelineOptions, features_with,
};
use wavegate::plane::Plane;
use wavegate::subspace::{SubspaceModel, SubspaceOptions};

struct Img {
    subject: usize,
    number: usize,
    crop: Plane<f32>,
}

fn shifted(c: &Plane<f32>, dx: isize, dy: isize, mirror: bool) -> Plane<f32> {
    let m = if mirror { Mirror::On } else { Mirror::Off };
    wavegate::face::augment::shifted(c, dx, dy, m)
}

#[derive(Clone)]
struct Variant {
    name: String,
    channels: Vec<(FeatureOptions, f32)>,
    augment: Vec<(isize, isize, bool)>,
    subspace: SubspaceOptions,
    cohort: u8,
    templates_augmented: bool,
}

struct Figures {
    rank1: f64,
    eer: f64,
    fnmr3: f64,
    ir: f64,
}

fn face_of(crop: &Plane<f32>) -> wavegate::face::NormalisedFace {
    wavegate::face::NormalisedFace {
        face: wavegate::face::FaceBox {
            x: 0,
            y: 0,
            width: 92,
            height: 112,
            score: 0.0,
        },
        crop: crop.clone(),
        faces_found: 1,
    }
}

/// enrol / probe index lists; probes whose subject is not enrolled are unknowns.
fn run(v: &Variant, imgs: &[Img], enrol: &[usize], probe: &[usize]) -> Figures {
    let mut gallery: Vec<usize> = enrol.iter().map(|&i| imgs[i].subject).collect();
    gallery.sort_unstable();
    gallery.dedup();
    let col = |s: usize| gallery.iter().position(|&g| g == s);
    // scores[probe][col]
    let mut total = vec![vec![0.0f32; gallery.len()]; probe.len()];
    for (opts, weight) in &v.channels {
        let mut x = Vec::new();
        let mut y = Vec::new();
        for &i in enrol {
            x.push(features_with(&face_of(&imgs[i].crop), opts));
            y.push(imgs[i].subject);
            for &(dx, dy, m) in &v.augment {
                x.push(features_with(
                    &face_of(&shifted(&imgs[i].crop, dx, dy, m)),
                    opts,
                ));
                y.push(imgs[i].subject);
            }
        }
        let model = SubspaceModel::fit(&x, &y, &v.subspace).expect("fit");
        let keep: Vec<bool> = (0..x.len())
            .map(|k| v.templates_augmented || k % (1 + v.augment.len()) == 0)
            .collect();
        let t: Vec<Vec<f32>> = x.iter().map(|s| model.project(s).expect("proj")).collect();
        for (k, &p) in probe.iter().enumerate() {
            let q = model
                .project(&features_with(&face_of(&imgs[p].crop), opts))
                .expect("proj");
            let mut best = vec![f32::MIN; gallery.len()];
            for ((tv, &l), _) in t.iter().zip(&y).zip(&keep).filter(|(_, k)| **k) {
                let s: f32 = tv.iter().zip(&q).map(|(a, b)| a * b).sum();
                let c = col(l).expect("enrolled");
                best[c] = best[c].max(s);
            }
            for (acc, b) in total[k].iter_mut().zip(&best) {
                *acc += weight * b;
            }
        }
    }
    if v.cohort > 0 {
        for row in &mut total {
            let n = row.len() as f32;
            let m = row.iter().sum::<f32>() / n;
            let sd = (row.iter().map(|s| (s - m) * (s - m)).sum::<f32>() / n).sqrt();
            let mut sorted = row.clone();
            sorted.sort_by(|a, b| b.total_cmp(a));
            let top: f32 = sorted[1..6.min(sorted.len())].iter().sum::<f32>() / 5.0;
            match v.cohort {
                1 => row.iter_mut().for_each(|s| *s = (*s - m) / sd.max(1e-6)),
                2 => row.iter_mut().for_each(|s| *s -= m),
                3 => row.iter_mut().for_each(|s| *s -= 0.5 * m),
                _ => row.iter_mut().for_each(|s| *s -= 0.5 * top),
            }
        }
    }
    let mut genuine = Vec::new();
    let mut impostor = Vec::new();
    let mut known = Vec::new();
    let mut unknown = Vec::new();
    let mut correct = 0usize;
    let mut closed = 0usize;
    for (k, &p) in probe.iter().enumerate() {
        let row = &total[k];
        let (bc, bs) = row
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(c, &s)| (c, s))
            .expect("non-empty");
        match col(imgs[p].subject) {
            Some(c) => {
                closed += 1;
                correct += usize::from(bc == c);
                known.push(KnownProbe {
                    correct: bc == c,
                    score: bs,
                });
                for (j, &s) in row.iter().enumerate() {
                    if j == c {
                        genuine.push(s);
                    } else {
                        impostor.push(s);
                    }
                }
            }
            None => unknown.push(bs),
        }
    }
    Figures {
        rank1: correct as f64 / closed as f64,
        eer: eer(&genuine, &impostor).map_or(f64::NAN, |p| p.mean_error()),
        fnmr3: fnmr_at_fmr(&genuine, &impostor, 1e-3).map_or(f64::NAN, |p| p.fnmr),
        ir: identification_rate_at_fpir(&known, &unknown, 1e-2)
            .map_or(f64::NAN, |p| p.identification_rate),
    }
}

fn main() {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or("../shared/data/att_faces".into()),
    );
    let report = std::env::args().any(|a| a == "--report");
    let images = scan(&dir, Layout::Att).expect("scan");
    let mut pipeline = FacePipeline::new(PipelineOptions::default()).expect("pipeline");
    let mut imgs = Vec::new();
    for im in &images {
        let plane = wavegate::imageio::read_grey(&im.path, &Default::default()).expect("read");
        let face = pipeline
            .normalise(&plane, Acquisition::Cropped)
            .expect("normalise")
            .expect("face");
        let subject: usize = im.subject[1..].parse().expect("sN");
        imgs.push(Img {
            subject,
            number: im.number,
            crop: face.crop,
        });
    }
    let all: Vec<usize> = (0..imgs.len()).collect();
    let pick = |f: &dyn Fn(&Img) -> bool| -> Vec<usize> {
        all.iter().copied().filter(|&i| f(&imgs[i])).collect()
    };
    // tuning splits: images 1-5 only
    let t_enrol = pick(&|i| i.number <= 3);
    let t_probe = pick(&|i| (4..=5).contains(&i.number));
    let o_enrol = pick(&|i| i.subject <= 20 && i.number <= 3);
    let o_probe = pick(&|i| {
        (i.subject <= 20 && (4..=5).contains(&i.number)) || (i.subject > 20 && i.number <= 5)
    });
    let o2_enrol = pick(&|i| (11..=20).contains(&i.subject) && i.number <= 3);
    let o2_probe = pick(&|i| {
        ((11..=20).contains(&i.subject) && (4..=5).contains(&i.number))
            || (i.subject <= 10 && i.number <= 5)
    });
    // the protocols (report only)
    let a_enrol = pick(&|i| i.number <= 5);
    let a_probe = pick(&|i| i.number > 5);
    let ao_enrol = pick(&|i| i.subject <= 20 && i.number <= 5);
    let ao_probe = pick(&|i| i.subject > 20 || i.number > 5);

    let hog = FeatureOptions {
        lbp_weight: 0.0,
        ..FeatureOptions::default()
    };
    let lbp = FeatureOptions {
        orientation_weight: 0.0,
        lbp_weight: 1.0,
        ..FeatureOptions::default()
    };
    let pix = FeatureOptions {
        orientation_weight: 0.0,
        pixel_weight: 1.0,
        pixel_sigma: 1.0,
        ..FeatureOptions::default()
    };
    let base = Variant {
        name: "hog".into(),
        channels: vec![(hog.clone(), 1.0)],
        augment: vec![],
        subspace: SubspaceOptions::default(),
        cohort: 0,
        templates_augmented: true,
    };
    let mirror = vec![(0, 0, true)];
    let mirror_shift = vec![
        (0, 0, true),
        (1, 0, false),
        (-1, 0, false),
        (0, 1, false),
        (0, -1, false),
    ];
    let arg = std::env::args().nth(2).unwrap_or_default();
    let mut variants = vec![base.clone()];
    let mut add = |name: &str, f: &dyn Fn(&mut Variant)| {
        let mut v = base.clone();
        v.name = name.into();
        f(&mut v);
        variants.push(v);
    };
    if arg.is_empty() || arg == "aug" {
        add("hog+mirror", &|v| v.augment = mirror.clone());
        add("hog+mirror+shift", &|v| v.augment = mirror_shift.clone());
    }
    if arg.is_empty() || arg == "fuse" {
        add("lbp", &|v| v.channels = vec![(lbp.clone(), 1.0)]);
        add("pix", &|v| v.channels = vec![(pix.clone(), 1.0)]);
        add("hog+lbp", &|v| {
            v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 1.0)]
        });
        add("hog+lbp+pix", &|v| {
            v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 1.0), (pix.clone(), 0.5)]
        });
        add("hog+lbp+mirror", &|v| {
            v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 1.0)];
            v.augment = mirror.clone();
        });
    }
    if arg.is_empty() || arg == "final" {
        add("hog+lbp+mirror+shift", &|v| {
            v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 1.0)];
            v.augment = mirror_shift.clone();
        });
        add("hog+lbp.5+mirror+shift", &|v| {
            v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 0.5)];
            v.augment = mirror_shift.clone();
        });
        add("hog+lbp2+mirror+shift", &|v| {
            v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 2.0)];
            v.augment = mirror_shift.clone();
        });
        add("hog+lbp+pix.3+mir+sh", &|v| {
            v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 1.0), (pix.clone(), 0.3)];
            v.augment = mirror_shift.clone();
        });
        add("hog+lbp+mirror+shift2", &|v| {
            v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 1.0)];
            v.augment = mirror_shift.clone();
            v.augment
                .extend([(2, 0, false), (-2, 0, false), (1, 0, true), (-1, 0, true)]);
        });
    }
    if arg.is_empty() || arg == "subspace" {
        for (name, whiten, reg) in [
            ("chosen ridge 0.1", false, 0.1),
            ("chosen ridge 0.03", false, 0.03),
            ("chosen ridge 0.3", false, 0.3),
            ("chosen whiten", true, 0.1),
            ("chosen whiten ridge 0.3", true, 0.3),
        ] {
            add(name, &|v| {
                v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 1.0)];
                v.augment = mirror_shift.clone();
                v.subspace.regularisation = reg;
                if whiten {
                    v.subspace.whitening = wavegate::subspace::Whitening::Whiten;
                }
            });
        }
    }
    if arg.is_empty() || arg == "lbpcell" {
        for cell in [6usize, 10, 12] {
            let l = FeatureOptions {
                lbp_cell: cell,
                ..lbp.clone()
            };
            add(&format!("chosen lbp cell {cell}"), &|v| {
                v.channels = vec![(hog.clone(), 1.0), (l.clone(), 1.0)];
                v.augment = mirror_shift.clone();
            });
        }
        let coarse = FeatureOptions {
            lbp_cell: 16,
            ..lbp.clone()
        };
        add("chosen + lbp cell 16", &|v| {
            v.channels = vec![
                (hog.clone(), 1.0),
                (lbp.clone(), 1.0),
                (coarse.clone(), 0.5),
            ];
            v.augment = mirror_shift.clone();
        });
    }
    if arg.is_empty() || arg == "cohort" {
        for c in 0..5u8 {
            for ta in [true, false] {
                add(&format!("final c{c} ta{}", u8::from(ta)), &|v| {
                    v.channels = vec![(hog.clone(), 1.0), (lbp.clone(), 1.0)];
                    v.augment = mirror_shift.clone();
                    v.cohort = c;
                    v.templates_augmented = ta;
                });
            }
        }
    }
    println!(
        "{:<24} {:>7} {:>7} {:>7} | {:>7}   || {:>7} {:>7} {:>7} {:>7}",
        "variant", "r1", "eer", "fnmr3", "ir", "A r1", "A eer", "A fnmr3", "A ir"
    );
    for v in &variants {
        let t = run(v, &imgs, &t_enrol, &t_probe);
        let mut o = run(v, &imgs, &o_enrol, &o_probe);
        o.ir = 0.5 * (o.ir + run(v, &imgs, &o2_enrol, &o2_probe).ir);
        let (a, ao) = if report {
            (
                run(v, &imgs, &a_enrol, &a_probe),
                run(v, &imgs, &ao_enrol, &ao_probe),
            )
        } else {
            let nan = || Figures {
                rank1: f64::NAN,
                eer: f64::NAN,
                fnmr3: f64::NAN,
                ir: f64::NAN,
            };
            (nan(), nan())
        };
        println!(
            "{:<24} {:>6.2}% {:>6.2}% {:>6.2}% | {:>6.2}%   || {:>6.2}% {:>6.2}% {:>6.2}% {:>6.2}%",
            v.name,
            100.0 * t.rank1,
            100.0 * t.eer,
            100.0 * t.fnmr3,
            100.0 * o.ir,
            100.0 * a.rank1,
            100.0 * a.eer,
            100.0 * a.fnmr3,
            100.0 * ao.ir
        );
    }
}
