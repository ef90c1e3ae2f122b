//! The Rayleigh-damped 3-RPR model (`models/compliant_3rpr_damped.lag`) against the theory of
//! stiffness-proportional damping: with `C = bR K0`, every undamped mode of `(M, K0)` with
//! frequency `ω_j` keeps its frequency as the modulus of its eigenvalue and gains the damping
//! ratio `ζ_j = bR ω_j / 2`. The undamped frequencies come from the undamped model
//! (`compliant_3rpr`), the damped eigenvalues from `linearize` of the damped one, each from its
//! own generated code; bR is set for 1 % at the first mode, as the benchmarks use it.

use std::collections::BTreeMap;

use flexdyn::app::{Config, ModelKind, sim};
use flexdyn::models::{compliant_3rpr as undamped, compliant_3rpr_damped as damped};
use flexdyn_runtime::Prescribed;
use flexdyn_runtime::linearize::{Inputs, Mode, linearize, modes};
use flexdyn_runtime::nalgebra::SVector;

/// The modes of a model at rest with the rigid motion at rest (`K(t) = 0`), as (ω, ζ) from
/// the eigenvalues, sorted by ω.
fn modes_at_rest<S: flexdyn_runtime::Dynamics<9, 9>>(model: &S) -> Vec<(f64, f64)> {
    let z = SVector::<f64, 9>::zeros();
    let ss = linearize(
        model,
        0.0,
        &z,
        &z,
        &Prescribed::zero(),
        Inputs::Accelerations,
        &[],
    )
    .expect("linearisation at rest");
    let mut out: Vec<(f64, f64)> = modes(&ss.a)
        .expect("modes")
        .iter()
        .map(|m: &Mode| {
            let w = m.re.hypot(m.im);
            (w, -m.re / w)
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

fn params() -> (BTreeMap<&'static str, f64>, flexdyn_runtime::basis::Basis) {
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).expect("default configuration");
    let params = cfg.model_params().expect("model parameters");
    let shapes = sim::basis(&cfg, ModelKind::TIMOSHENKO, 3).expect("basis");
    (params, shapes)
}

#[test]
fn every_mode_has_the_damping_ratio_of_stiffness_proportional_damping() {
    let (params, shapes) = params();
    let p = undamped::Params::from_lookup(|k| params.get(k).copied()).expect("parameters");
    let i = undamped::Integrals::compute(&p, &shapes).expect("integrals");
    let reference = modes_at_rest(&undamped::Model::new(p, i).expect("model"));
    assert_eq!(reference.len(), 9, "{reference:?}");
    for (w, z) in &reference {
        assert!(*w > 1e3 && z.abs() < 1e-12, "undamped mode ({w}, {z})");
    }
    let omega1 = reference[0].0;
    let b_r = 0.02 / omega1;
    let lookup = |k: &str| {
        if k == "bR" {
            Some(b_r)
        } else {
            params.get(k).copied()
        }
    };
    let p = damped::Params::from_lookup(lookup).expect("parameters");
    let i = damped::Integrals::compute(&p, &shapes).expect("integrals");
    let got = modes_at_rest(&damped::Model::new(p, i).expect("model"));
    assert_eq!(got.len(), reference.len(), "{got:?}");
    for ((w, z), (w0, _)) in got.iter().zip(&reference) {
        let zeta = b_r * w0 / 2.0;
        assert!(zeta < 1.0, "mode {w0} rad/s would be overdamped");
        assert!((w - w0).abs() <= 1e-9 * w0, "|λ| {w} vs ω {w0}");
        assert!(
            (z - zeta).abs() <= 1e-9 * zeta,
            "ζ {z} vs bR ω / 2 = {zeta} at ω = {w0}"
        );
    }
    // 1 % at the first mode, and more above it (proportional to ω).
    assert!((got[0].1 - 0.01).abs() < 1e-9, "{:?}", got[0]);
    assert!(got[8].1 > got[0].1 * 2.0, "{got:?}");
}
