//! One robot's 360-beam scan in the funnel with the two others in view, and one in the middle
//! of a 256-robot lattice (`cargo bench -p world-sim`).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use shared_types::geometry::{Obstacles, Pose};
use shared_types::scenario::{parse, BUILTIN_FUNNEL};
use shared_types::shape::{Shape, ShapeKind};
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

/// Robot 200 of the 256 robots of an equilateral lattice (0.36 m): no obstacle, some twenty
/// robots within the laser's 1 m, and 255 to look at.
fn scan_256(c: &mut Criterion) {
    let s = parse(BUILTIN_FUNNEL, &[]).unwrap();
    let (params, laser) = world_params(&s);
    let shape = Shape::new(ShapeKind::Equilateral, 256, 0.36);
    let poses: Vec<Pose> = shape
        .ideal_m
        .iter()
        .map(|p| Pose::new(p.x, p.y, 0.0))
        .collect();
    let world = World::new(&poses, Obstacles::default());
    let mut out = vec![0.0f32; laser.beams];
    c.bench_function("scan: 360 beams, 256 robots in a lattice", |b| {
        b.iter(|| {
            world.cast_scan(black_box(200), &params, &laser, &mut out);
            black_box(&out);
        })
    });
}

criterion_group!(benches, scan, scan_256);
criterion_main!(benches);
