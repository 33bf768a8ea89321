//! One robot's 360-beam scan in the funnel with the two others in view (`cargo bench -p
//! world-sim`).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use shared_types::scenario::{parse, BUILTIN_FUNNEL};
use world_sim::adapter::world_params;
use world_sim::world::World;

fn scan(c: &mut Criterion) {
    let s = parse(BUILTIN_FUNNEL, &[]).unwrap();
    let (params, laser) = world_params(&s);
    let poses: Vec<_> = s.robots.iter().map(|r| r.pose()).collect();
    let world = World::new(&poses, s.obstacles());
    let mut out = vec![0.0f32; laser.beams];
    c.bench_function("scan: 360 beams, funnel, 3 robots", |b| {
        b.iter(|| {
            world.cast_scan(black_box(1), &params, &laser, &mut out);
            black_box(&out);
        })
    });
}

criterion_group!(benches, scan);
criterion_main!(benches);
