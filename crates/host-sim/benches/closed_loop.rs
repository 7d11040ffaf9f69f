//! The closed loop on one core: `speed-steps` (1.3 s) with the
//! switching-level inverter, target ≥ 200× real time (≤ 6.5 ms per run).
//! `cargo bench -p host-sim`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use host_sim::scenario::Scenario;
use host_sim::sim::run_drive_with;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("closed_loop");
    g.sample_size(30);
    for (name, set) in [
        ("speed_steps_switching", vec![]),
        (
            "speed_steps_averaged",
            vec![(
                "plant.inverter.model".to_string(),
                "\"averaged\"".to_string(),
            )],
        ),
    ] {
        let sc = Scenario::load("speed-steps", &set).unwrap();
        g.bench_function(name, |b| {
            b.iter(|| black_box(run_drive_with(&sc, &mut (), false).unwrap().fault))
        });
        // With the trace recorded (what `run` does before writing files).
        if name == "speed_steps_switching" {
            g.bench_function("speed_steps_switching_recorded", |b| {
                b.iter(|| black_box(run_drive_with(&sc, &mut (), true).unwrap().rows.len()))
            });
        }
    }
    let sc = Scenario::load("position-square", &[]).unwrap();
    g.bench_function("position_square_switching", |b| {
        b.iter(|| black_box(run_drive_with(&sc, &mut (), false).unwrap().fault))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
