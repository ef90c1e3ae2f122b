//! Outputs are byte-identical across runs and across thread counts: the `simulate` CSV (through
//! the binary, `RAYON_NUM_THREADS=1` vs `=2`) and every CSV, SVG and HTML file of `reproduce`
//! (through the library, in rayon pools of one and two threads, with a small plan so the test
//! stays fast).

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use flexdyn::app::Config;
use flexdyn::app::ModelKind;
use flexdyn::app::reproduce::{Plan, reproduce};

fn simulate_csv(threads: &str) -> Vec<u8> {
    let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(["simulate", "--samples", "41"])
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.len() > 1000, "suspiciously short CSV");
    out.stdout
}

#[test]
fn simulate_csv_is_identical_across_runs_and_thread_counts() {
    let a = simulate_csv("1");
    let b = simulate_csv("2");
    let c = simulate_csv("2");
    assert!(a == b, "RAYON_NUM_THREADS=1 and =2 differ");
    assert!(b == c, "two runs differ");
}

/// Every file of a folder, by name.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// Lines that may legitimately differ between runs (wall times), removed.
fn without_wall_times(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .filter(|l| !l.to_lowercase().contains("wall"))
        .collect::<Vec<_>>()
        .join("\n")
}

fn small_plan() -> Plan {
    Plan {
        samples: 21,
        sweep_points: 3,
        frequency_points: 5,
        free_points: 3,
    }
}

fn reproduce_in_pool(threads: usize, dir: &Path) {
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| reproduce(&cfg, dir, small_plan())).unwrap();
}

#[test]
fn reproduce_outputs_are_identical_across_thread_counts() {
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    reproduce_in_pool(1, d1.path());
    reproduce_in_pool(2, d2.path());
    let (f1, f2) = (files(d1.path()), files(d2.path()));
    assert_eq!(f1.keys().collect::<Vec<_>>(), f2.keys().collect::<Vec<_>>());
    assert!(f1.keys().any(|k| k.ends_with(".csv")));
    assert!(f1.contains_key("index.html"));
    for (name, a) in &f1 {
        let b = &f2[name];
        if name.ends_with(".html") {
            assert_eq!(without_wall_times(a), without_wall_times(b), "{name}");
        } else {
            assert!(a == b, "{name} differs between 1 and 2 threads");
        }
    }
}

#[test]
fn a_failed_reproduce_leaves_no_partial_or_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    // One output path is a directory, so writing it must fail.
    std::fs::create_dir(dir.path().join("fig5.csv")).unwrap();
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
    let err = reproduce(&cfg, dir.path(), small_plan()).unwrap_err();
    assert!(err.to_string().contains("fig5.csv"), "{err}");
    // Whatever was written is complete; nothing half-written or temporary remains.
    let reference = tempfile::tempdir().unwrap();
    reproduce(&cfg, reference.path(), small_plan()).unwrap();
    let good = files(reference.path());
    for (name, bytes) in files(dir.path()) {
        if name == "fig5.csv" {
            continue;
        }
        assert!(
            !name.starts_with('.') && !name.ends_with(".tmp"),
            "left over: {name}"
        );
        let full = &good[&name];
        if name.ends_with(".html") {
            assert_eq!(
                without_wall_times(&bytes),
                without_wall_times(full),
                "{name}"
            );
        } else {
            assert!(&bytes == full, "{name} is not the complete file");
        }
    }
    assert!(dir.path().join("fig5.csv").is_dir());
}
