//! Parallel efficiency of `flexdyn sweep`: the same sweep (16 values of the link height, the
//! default simulation at each, the metric max_w_mid) on a rayon pool of 1 and of 2 threads,
//! side by side in one run. The speed-up is the ratio of the two times.
//!
//! On a shared machine the ratio only means something when the second core was free, so
//! before the timing the bench prints the load average and, for each pool, wall time against
//! the process's CPU time (user + system, from `/proc/self/stat`) over a few sweeps: with two
//! threads the CPU time should be about twice the wall time; if it is not, the threads waited
//! (for the core, or for each other) and the ratio understates the code's speed-up.

use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use flexdyn::app::points::{Axis, Points, linspace};
use flexdyn::app::sim::Settings;
use flexdyn::app::sweep::{Metric, sweep_points};
use flexdyn::app::{Config, ModelKind};
use indicatif::ProgressBar;

const POINTS: usize = 16;

fn the_sweep() -> (Config, Points, Settings) {
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).expect("defaults");
    let axis = Axis {
        key: "link.h".into(),
        values: linspace(0.002, 0.004, POINTS),
    };
    let points = Points::grid(&[axis]).expect("grid");
    let settings = Settings::from_config(&cfg);
    (cfg, points, settings)
}

fn run(cfg: &Config, points: &Points, settings: &Settings) -> f64 {
    let t = sweep_points(
        cfg,
        points,
        Metric::MaxWMid,
        settings,
        &ProgressBar::hidden(),
    )
    .expect("sweep");
    t.column("max_w_mid_m").expect("metric")[POINTS - 1]
}

/// The process's user + system CPU time, from `/proc/self/stat` (in clock ticks of 10 ms;
/// Linux only, `None` elsewhere).
fn cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The fields after the command name, which is in parentheses and may hold spaces.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the whole line, 12 and 13 after `) `.
    let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10))
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

fn sweep_threads(c: &mut Criterion) {
    let (cfg, points, settings) = the_sweep();
    let reference = run(&cfg, &points, &settings);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    eprintln!(
        "sweep_threads: {POINTS} points; load average (1, 5, 15 min) before timing: {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    // What two free cores would give, from one thread's timings: the serial part (every
    // point's configuration, built before the parallel loop) plus the longer of half the
    // work and the costliest point (Amdahl with the imbalance of whole points).
    let t0 = Instant::now();
    let configs: Vec<Config> = (0..POINTS)
        .map(|k| points.apply(&cfg, k).expect("point"))
        .collect();
    let serial = t0.elapsed().as_secs_f64();
    let each: Vec<f64> = configs
        .iter()
        .map(|c| {
            let s = Settings {
                t_end: c.t_end(),
                ..settings
            };
            let t = Instant::now();
            Metric::MaxWMid.eval(c, &s).expect("point");
            t.elapsed().as_secs_f64()
        })
        .collect();
    let work: f64 = each.iter().sum();
    let longest = each.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "sweep_threads: serial setup {:.3} ms, work {:.2} ms over {POINTS} points (longest \
         {:.2} ms): two free cores would give at most {:.2}x",
        serial * 1e3,
        work * 1e3,
        longest * 1e3,
        (serial + work) / (serial + (work / 2.0).max(longest))
    );
    for threads in [1, 2] {
        let p = pool(threads);
        let (wall0, cpu0) = (Instant::now(), cpu_time());
        let reps = 20;
        for _ in 0..reps {
            // The same numbers whatever the pool: the sweep is deterministic.
            assert_eq!(p.install(|| run(&cfg, &points, &settings)), reference);
        }
        let wall = wall0.elapsed();
        if let (Some(a), Some(b)) = (cpu0, cpu_time()) {
            let cpu = b - a;
            eprintln!(
                "sweep_threads: {threads} thread(s), {reps} sweeps: wall {:.3} s, CPU {:.2} s, \
                 CPU/wall {:.2}",
                wall.as_secs_f64(),
                cpu.as_secs_f64(),
                cpu.as_secs_f64() / wall.as_secs_f64()
            );
        }
    }
    let mut g = c.benchmark_group("sweep_threads");
    g.warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);
    for threads in [1, 2] {
        let p = pool(threads);
        g.bench_with_input(BenchmarkId::from_parameter(threads), &threads, |b, _| {
            b.iter(|| p.install(|| run(&cfg, &points, &settings)))
        });
    }
    g.finish();
}

criterion_group!(benches, sweep_threads);
criterion_main!(benches);
