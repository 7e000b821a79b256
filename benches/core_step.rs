//! `cargo bench --bench core_step`: the cost of one `Generator::process` at
//! 1 kHz input, per synchronization mode, on a synthetic human-like walk.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rorag_core::{Config, Generator, Sample, SyncMode};
use rorag_daemon::synth::{SynthSettings, synthesize};

fn bench(c: &mut Criterion) {
    let walk = synthesize(&SynthSettings {
        duration_s: 30.0,
        rate_hz: 1000.0,
        ..SynthSettings::default()
    })
    .expect("synthetic walk");
    let samples: Vec<Sample> = (0..walk.len())
        .map(|i| {
            rorag_core::replay::row_sample(
                walk.t_s[i],
                walk.thigh_deg[i],
                walk.knee_deg.as_ref().map_or(f64::NAN, |k| k[i]),
            )
        })
        .collect();
    let mut group = c.benchmark_group("process_1khz");
    group.throughput(Throughput::Elements(1));
    for mode in SyncMode::ALL {
        let mut cfg = Config::default();
        cfg.sync.mode = mode;
        group.bench_with_input(BenchmarkId::from_parameter(mode.name()), &cfg, |b, cfg| {
            let mut g = Generator::new(cfg).expect("valid");
            // Warm up past the first gaits, then cycle through the walk; the
            // timestamps keep increasing across laps.
            let lap_ns = samples.last().map_or(0, |s| s.t_ns) + 1_000_000;
            let (mut i, mut lap) = (0usize, 0u64);
            b.iter(|| {
                let s = samples[i];
                let out = g.process(Sample {
                    t_ns: s.t_ns + lap * lap_ns,
                    ..s
                });
                i += 1;
                if i == samples.len() {
                    i = 0;
                    lap += 1;
                }
                std::hint::black_box(out)
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
