//! Host benchmark of one `Drive::step` (target ≤ 100 ns) and of its parts,
//! with the drive that ships ([`DriveSettings::digital`] at 5 kHz).
//!
//! `cargo bench -p erl-core`. The measurements are a precomputed steady
//! state at 100 rad/s under 10 N·m (currents rotating at ω_s, encoder counting
//! at 100 rad/s, 540 V), so the step takes its normal path: every check, the
//! observer, the outer loop, the current loop, SVM.

use std::f64::consts::TAU;
use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use erl_core::math;
use erl_core::reaching::ReachingLawSettings;
use erl_core::svm::Svm;
use erl_core::transforms::AlphaBeta;
use erl_core::{
    ControlMode, Drive, DriveSettings, Instant, Measurements, Mode, PositionReference,
    SpeedReference,
};

const T_S: f64 = 2e-4;
const CPR: f64 = 10_000.0;
const N: usize = 4096;

/// One period of steady-state measurements: (i_abc, encoder increment).
fn trace() -> Vec<([f32; 3], u32)> {
    let omega = 100.0f64;
    let i_sd = 6.1875;
    let i_sq = 10.0 / 2.7953;
    let omega_s = 2.0 * omega + 1.7318 * i_sq / 0.99;
    let mut last = 0u64;
    (0..N)
        .map(|k| {
            let t = k as f64 * T_S;
            let th = omega_s * t;
            let (ia, ib) = (
                i_sd * th.cos() - i_sq * th.sin(),
                i_sd * th.sin() + i_sq * th.cos(),
            );
            let a = ia;
            let b = -0.5 * ia + 0.5 * 3f64.sqrt() * ib;
            let count = (omega * (t + T_S) / TAU * CPR) as u64;
            let inc = (count - last) as u32;
            last = count;
            ([a as f32, b as f32, (-a - b) as f32], inc)
        })
        .collect()
}

struct Feed {
    trace: Vec<([f32; 3], u32)>,
    k: u64,
    count: u32,
}

impl Feed {
    #[inline]
    fn next(&mut self) -> Measurements {
        let (i_abc, inc) = self.trace[(self.k as usize) % N];
        self.count = self.count.wrapping_add(inc);
        let now = Instant::from_nanos(self.k * 200_000);
        self.k += 1;
        Measurements {
            now,
            i_abc: Some(i_abc),
            i_sampled_at: now,
            u_dc: Some(540.0),
            encoder_count: Some(self.count),
            ..Default::default()
        }
    }
}

fn drive_in(mode: ControlMode) -> (Drive, Feed) {
    let mut d = Drive::new(DriveSettings::digital(T_S as f32).try_build().unwrap());
    let mut feed = Feed {
        trace: trace(),
        k: 0,
        count: 0,
    };
    d.step(&feed.next()).unwrap();
    d.start_magnetized(mode).unwrap();
    d.set_speed_reference(SpeedReference {
        omega: 100.0,
        omega_dot: 0.0,
    })
    .unwrap();
    d.set_position_reference(PositionReference {
        theta: 1.0e3,
        theta_dot: 100.0,
        theta_ddot: 0.0,
    })
    .unwrap();
    // Warm up and check that the bench measures the running path.
    for _ in 0..N {
        d.step(&feed.next()).expect("no fault in the bench trace");
    }
    assert_eq!(
        d.mode(),
        match mode {
            ControlMode::Speed => Mode::Speed,
            ControlMode::Position => Mode::Position,
        }
    );
    (d, feed)
}

/// Times `iters` steps over measurements generated ahead of the clock in
/// chunks, so that only `Drive::step` (and a load per step) is measured.
fn time_steps(d: &mut Drive, feed: &mut Feed, iters: u64) -> Duration {
    const CHUNK: u64 = 8192;
    let mut total = Duration::ZERO;
    let mut buf = Vec::with_capacity(CHUNK as usize);
    let mut left = iters;
    while left > 0 {
        let n = left.min(CHUNK);
        buf.clear();
        buf.extend((0..n).map(|_| feed.next()));
        let start = std::time::Instant::now();
        for m in &buf {
            let _ = black_box(d.step(black_box(m)));
        }
        total += start.elapsed();
        left -= n;
    }
    total
}

fn bench_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("drive_step");
    for (name, mode) in [
        ("speed", ControlMode::Speed),
        ("position", ControlMode::Position),
    ] {
        let (mut d, mut feed) = drive_in(mode);
        g.bench_function(name, |b| {
            b.iter_custom(|iters| time_steps(&mut d, &mut feed, iters))
        });
        assert!(
            d.fault().is_none(),
            "the {name} bench faulted: {:?}",
            d.fault()
        );
    }
    // Idle: the checks, transforms, observer and flux model without control.
    let mut d = Drive::new(DriveSettings::digital(T_S as f32).try_build().unwrap());
    let mut feed = Feed {
        trace: trace(),
        k: 0,
        count: 0,
    };
    g.bench_function("idle", |b| {
        b.iter_custom(|iters| time_steps(&mut d, &mut feed, iters))
    });
    assert_eq!(d.mode(), Mode::Idle);
    g.finish();
}

fn bench_parts(c: &mut Criterion) {
    let mut g = c.benchmark_group("parts");
    let mut x = 0.1f32;
    g.bench_function("sin_cos", |b| {
        b.iter(|| {
            x = math::wrap_pi(x + 0.37);
            black_box(math::sin_cos(black_box(x)))
        })
    });
    g.bench_function("libm_sinf_cosf", |b| {
        b.iter(|| {
            x = math::wrap_pi(x + 0.37);
            black_box((libm::sinf(black_box(x)), libm::cosf(black_box(x))))
        })
    });
    let law = ReachingLawSettings::erl(250.0, 0.01, 3.0, 2)
        .with_boundary_layer(4.0)
        .try_build()
        .unwrap();
    let mut s = 0.0f32;
    g.bench_function("erl_term", |b| {
        b.iter(|| {
            s = if s > 3.0 { -3.0 } else { s + 0.011 };
            black_box(law.term(black_box(s)))
        })
    });
    let svm = Svm::default();
    g.bench_function("svm", |b| {
        b.iter(|| {
            x = math::wrap_pi(x + 0.37);
            let (sn, cs) = math::sin_cos(x);
            black_box(svm.modulate(AlphaBeta::new(300.0 * cs, 300.0 * sn), 540.0))
        })
    });
    g.finish();
}

criterion_group!(benches, bench_step, bench_parts);
criterion_main!(benches);
