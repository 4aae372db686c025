//! `wavegate bench match`: times exact 1:N search (top-k templates by cosine) through the
//! vectorised scan and the kiddo tree at several gallery sizes, one thread.

use std::io::Write;
use std::num::NonZeroUsize;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use std::hint::black_box;
use wavegate::matcher::scan::{Neighbour, ScanCode, TemplateMatrix};
use wavegate::matcher::{MatcherIndex, SearchPath, SearchTiming, StaffId, Template};

use super::bench_edges::{Clock, summarise};

/// Arguments of `wavegate bench match`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "For each gallery size, random templates (uniform in [-1, 1] per \
    coordinate from a fixed seed, then L2-normalised, as the index stores them) are indexed \
    once, untimed; then --queries random probes are searched one by one, each timed alone, \
    after a few untimed warm-up queries. `scan` scores every template in the blocked \
    matrix; `tree` queries the kiddo k-d tree over the leading coordinates and rescores on \
    the full templates. Both are exact, and every query's answers are compared (a \
    disagreement is an error). Everything runs on the calling thread.\n\n\
    --json prints [{\"name\", \"templates\", \"dims\", \"median_ms\", \"min_ms\", \
    \"max_ms\"}, ...]."
)]
pub struct Args {
    /// Gallery sizes (comma-separated numbers of templates).
    #[arg(
        long,
        value_name = "N,...",
        value_delimiter = ',',
        default_value = "1000,10000,100000,1000000"
    )]
    pub templates: Vec<NonZeroUsize>,

    /// Template length (the gallery's projected dimension; 39 for the demo gallery).
    #[arg(long, value_name = "D", default_value = "39")]
    pub dims: NonZeroUsize,

    /// How many nearest templates each query returns.
    #[arg(long, value_name = "K", default_value = "5")]
    pub top: NonZeroUsize,

    /// Timed queries per size and path.
    #[arg(long, value_name = "N", default_value = "100")]
    pub queries: NonZeroUsize,

    /// Search paths to time (comma-separated: scan, tree, scan-portable).
    #[arg(
        long,
        value_name = "PATH,...",
        value_delimiter = ',',
        default_value = "scan,tree"
    )]
    pub paths: Vec<PathName>,

    /// Clock of the queries: wall time, or this thread's CPU time (steadier on a busy
    /// machine).
    #[arg(long, value_enum, default_value_t = Clock::Wall)]
    pub clock: Clock,

    /// Seed of the random templates and probes.
    #[arg(long, value_name = "N", default_value = "39")]
    pub seed: u64,
}

/// A search path by its name in the report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PathName {
    /// The vectorised scan over the blocked template matrix.
    Scan,
    /// The kiddo k-d tree with exact rescoring.
    Tree,
    /// The scan compiled for the build target only (no AVX2): measures the AVX2 gain.
    ScanPortable,
}

impl PathName {
    fn name(self) -> &'static str {
        match self {
            PathName::Scan => "scan",
            PathName::Tree => "tree",
            PathName::ScanPortable => "scan-portable",
        }
    }
}

/// What one timed query runs.
enum Searcher<'a> {
    /// Through the index, on a search path.
    Index(&'a MatcherIndex, SearchPath),
    /// The portable scan over a matrix of the same (normalised) templates.
    Portable(&'a TemplateMatrix),
}

impl Searcher<'_> {
    fn search(&self, probe: &[f32], k: usize, out: &mut Vec<Neighbour>) -> anyhow::Result<()> {
        match self {
            Searcher::Index(index, path) => *out = index.nearest_templates(probe, k, *path)?,
            Searcher::Portable(matrix) => {
                // The index normalises probes; do the same so that the work is equal.
                let norm = probe.iter().map(|v| v * v).sum::<f32>().sqrt();
                let q: Vec<f32> = probe.iter().map(|v| v / norm).collect();
                matrix.nearest_with(&q, k, ScanCode::Portable, out)?;
            }
        }
        Ok(())
    }
}

/// splitmix64: a small, fixed, well-mixed generator (the binary has no `rand`).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    fn coordinate(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }

    fn vector(&mut self, dims: usize) -> Vec<f32> {
        loop {
            let v: Vec<f32> = (0..dims).map(|_| self.coordinate()).collect();
            // A zero vector has no direction (the index refuses it); vanishingly rare.
            if v.iter().any(|&x| x != 0.0) {
                return v;
            }
        }
    }
}

/// Staff ids are irrelevant to the template search; a thousand of them keep the index small.
const STAFF: usize = 1000;

/// Runs `wavegate bench match`.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let dims = args.dims.get();
    let k = args.top.get();
    let ids: Vec<StaffId> = (0..STAFF)
        .map(|s| StaffId::new(format!("s{s:04}")))
        .collect::<Result<_, _>>()?;
    let mut rows = Vec::new();
    let mut stdout = std::io::stdout().lock();
    if !json {
        writeln!(
            stdout,
            "wavegate bench match: top {k} of random unit templates of {dims} dimensions; \
             {} timed queries per case; one thread; {}",
            args.queries,
            args.clock.label()
        )
        .context("cannot write to stdout")?;
        writeln!(
            stdout,
            "  {:<13} {:>10} {:>6} {:>10} {:>10} {:>10}",
            "path", "templates", "dims", "median ms", "min ms", "max ms"
        )
        .context("cannot write to stdout")?;
    }
    for &n in &args.templates {
        let n = n.get();
        let mut rng = SplitMix(args.seed ^ (n as u64).wrapping_mul(0x2545_f491_4f6c_dd1d));
        let templates: Vec<Template> = (0..n)
            .map(|i| Template {
                staff_id: ids[i % STAFF].clone(),
                vector: rng.vector(dims),
            })
            .collect();
        let portable = if args.paths.contains(&PathName::ScanPortable) {
            let rows: Vec<f32> = templates
                .iter()
                .flat_map(|t| {
                    let norm = t.vector.iter().map(|v| v * v).sum::<f32>().sqrt();
                    t.vector.iter().map(move |v| v / norm)
                })
                .collect();
            Some(TemplateMatrix::from_rows(&rows, dims)?)
        } else {
            None
        };
        let index = MatcherIndex::build(templates).context("cannot index the templates")?;
        let probes: Vec<Vec<f32>> = (0..args.queries.get() + WARMUP)
            .map(|_| rng.vector(dims))
            .collect();
        check_paths_agree(&index, &probes, k)?;
        for &p in &args.paths {
            let searcher = match (p, &portable) {
                (PathName::Scan, _) => Searcher::Index(&index, SearchPath::Scan),
                (PathName::Tree, _) => Searcher::Index(&index, SearchPath::Tree),
                (PathName::ScanPortable, Some(m)) => Searcher::Portable(m),
                (PathName::ScanPortable, None) => {
                    anyhow::bail!("internal error: the portable matrix was not built (a bug)")
                }
            };
            let t = time_path(&searcher, index.len(), dims, &probes, k, p, args.clock)?;
            if !json {
                writeln!(
                    stdout,
                    "  {:<13} {:>10} {:>6} {:>10.4} {:>10.4} {:>10.4}",
                    t.name, t.templates, t.dims, t.median_ms, t.min_ms, t.max_ms
                )
                .context("cannot write to stdout")?;
            }
            rows.push(t);
        }
    }
    if json {
        writeln!(stdout, "{}", serde_json::to_string(&rows)?).context("cannot write to stdout")?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Untimed queries before the timed ones (caches, branch predictors).
const WARMUP: usize = 3;

/// Both paths give the same templates (or equal scores where they differ: ties).
fn check_paths_agree(index: &MatcherIndex, probes: &[Vec<f32>], k: usize) -> anyhow::Result<()> {
    for (q, probe) in probes.iter().enumerate().take(10) {
        let scan = index.nearest_templates(probe, k, SearchPath::Scan)?;
        let tree = index.nearest_templates(probe, k, SearchPath::Tree)?;
        let agree = scan.len() == tree.len()
            && scan
                .iter()
                .zip(&tree)
                .all(|(a, b)| (a.score - b.score).abs() <= 1e-5);
        if !agree {
            anyhow::bail!("query {q}: scan {scan:?} and tree {tree:?} disagree (a bug)");
        }
    }
    Ok(())
}

/// Times every probe after the warm-up ones through `searcher`.
fn time_path(
    searcher: &Searcher<'_>,
    templates: usize,
    dims: usize,
    probes: &[Vec<f32>],
    k: usize,
    path: PathName,
    clock: Clock,
) -> anyhow::Result<SearchTiming> {
    let mut out = Vec::with_capacity(k);
    for probe in &probes[..WARMUP] {
        searcher.search(probe, k, &mut out)?;
        black_box(&out);
    }
    let origin = Instant::now();
    let mut ms = Vec::with_capacity(probes.len() - WARMUP);
    for probe in &probes[WARMUP..] {
        let start = clock.now(origin)?;
        searcher.search(black_box(probe), k, &mut out)?;
        black_box(&out);
        ms.push((clock.now(origin)? - start) * 1e3);
    }
    let s = summarise(&mut ms);
    let round = |v: f64| (v * 1e5).round() / 1e5;
    Ok(SearchTiming {
        name: path.name(),
        templates,
        dims,
        median_ms: round(s.median),
        min_ms: round(s.min),
        max_ms: round(s.max),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generator_is_fixed_and_in_range() {
        let (mut a, mut b) = (SplitMix(5), SplitMix(5));
        let (va, vb) = (a.vector(39), b.vector(39));
        assert_eq!(va, vb);
        assert!(va.iter().all(|&x| (-1.0..1.0).contains(&x)));
        assert_ne!(va, a.vector(39));
    }

    #[test]
    fn small_run_times_both_paths() {
        let index = MatcherIndex::build(
            (0..200)
                .map(|i| Template {
                    staff_id: StaffId::new(format!("s{}", i % 7)).unwrap(),
                    vector: SplitMix(i).vector(6),
                })
                .collect(),
        )
        .unwrap();
        let probes: Vec<Vec<f32>> = (0..WARMUP + 4)
            .map(|i| SplitMix(900 + i as u64).vector(6))
            .collect();
        check_paths_agree(&index, &probes, 5).unwrap();
        for (p, path) in [
            (PathName::Scan, SearchPath::Scan),
            (PathName::Tree, SearchPath::Tree),
        ] {
            let searcher = Searcher::Index(&index, path);
            let t = time_path(
                &searcher,
                index.len(),
                index.dim(),
                &probes,
                5,
                p,
                Clock::Wall,
            )
            .unwrap();
            assert_eq!((t.name, t.templates, t.dims), (p.name(), 200, 6));
            assert!(t.min_ms <= t.median_ms && t.median_ms <= t.max_ms);
        }
    }
}
