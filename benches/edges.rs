//! criterion benchmarks (filled in with the edge core).
use criterion::{Criterion, criterion_group, criterion_main};

fn noop(c: &mut Criterion) {
    c.bench_function("plane_new_640x480", |b| {
        b.iter(|| wavegate::Plane::<f32>::new(640, 480))
    });
}

criterion_group!(benches, noop);
criterion_main!(benches);
