//! Sweeps run in parallel give exactly what one simulation per value gives.

use flexdyn::app::sim::{self, Settings};
use flexdyn::app::sweep::{Metric, sweep, with_value};
use flexdyn::app::{Config, ModelKind, SolverKind};
use indicatif::ProgressBar;

#[test]
fn a_parallel_sweep_equals_one_simulation_per_value() {
    let cfg = Config::defaults(ModelKind::EULER_BERNOULLI).unwrap();
    let settings = Settings {
        solver: SolverKind::Rkf45,
        rtol: 1e-6,
        atol: 1e-14,
        t_end: cfg.t_end(),
        samples: 51,
        rho_inf: 0.8,
    };
    let values = [0.002, 0.003, 0.004];
    let table = sweep(
        &cfg,
        "h",
        &values,
        Metric::MaxW1Mid,
        &settings,
        &ProgressBar::hidden(),
    )
    .unwrap();
    assert_eq!(table.column("link.h").unwrap(), values);
    let swept = table.column("max_w1_mid_m").unwrap();
    for (k, &h) in values.iter().enumerate() {
        let one = sim::simulate(&with_value(&cfg, "link.h", h).unwrap(), &settings).unwrap();
        assert_eq!(swept[k], one.max_w_mid()[0], "h = {h}");
    }
    // A thinner link deflects more under the same motion.
    assert!(swept[0] > swept[1] && swept[1] > swept[2], "{swept:?}");
}

#[test]
fn an_out_of_range_value_fails_before_any_work() {
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
    let settings = Settings::from_config(&cfg);
    let e = sweep(
        &cfg,
        "h",
        &[0.003, -0.001],
        Metric::MaxWMid,
        &settings,
        &ProgressBar::hidden(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("`link.h` = -0.001 m is out of range"), "{e}");
}
