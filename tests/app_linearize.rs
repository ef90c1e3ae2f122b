//! `flexdyn linearize` against independent frequencies: `flexdyn modes` at rest, and the
//! derived frequency equation of a spinning link, assembled here from the basis and
//! quadrature alone (not from the generated model).
//!
//! The derivation. A link spinning at a constant rate Ω = β̇ with the hinge at rest
//! (u̇ = β̈ = 0) has, from the kinetic energy (3.4) of the model files,
//! `½ρA Ω² W²` from `(u̇ − W β̇)²`, and nothing else quadratic in the deflection: the cross term
//! `2 β̇ (u + x + L_f) Ẇ` only forces. So Lagrange's equations of the modal amplitudes read
//! `M δ̈ + (K0 − Ω² M_φ) δ = f` with `M = ρA∫φφ + ρI∫ψψ`, `M_φ = ρA∫φφ`: the frequencies are
//! the eigenvalues of `(K0 − Ω² M_φ, M)`. With exact modes `K0 = M diag(ω₀²)`. For
//! Euler–Bernoulli `M = M_φ` is diagonal and `ω_j² = ω₀j² − Ω²` exactly — (3.24) with the
//! corrected β_jL — and the critical speed is ω₀1. For Timoshenko the rotary inertia carries
//! no centrifugal softening, so each frequency falls more slowly,
//! `ω_j² ≈ ω₀j² − κ_j Ω²` with `κ_j = (M_φ)_jj / M_jj < 1`, and the critical speed,
//! `Ω_c² = λ_min(K0, M_φ)`, lies above ω₀1.

mod support;

use support::flexdyn;

use flexdyn::app::linearize::{self, Override, Request, critical_spin};
use flexdyn::app::sim;
use flexdyn::app::{Config, ModelKind};
use flexdyn_runtime::ModeShapes;
use flexdyn_runtime::basis::{Basis, Normalisation, Theory};
use flexdyn_runtime::nalgebra::{DMatrix, SymmetricEigen};
use flexdyn_runtime::quadrature::GaussLegendre;

fn json(args: &[&str]) -> serde_json::Value {
    let (ok, out, err) = flexdyn(args);
    assert!(ok, "flexdyn {args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

fn omegas(v: &serde_json::Value) -> Vec<f64> {
    v["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["omega_rad_s"].as_f64().unwrap())
        .collect()
}

/// At rest (t = 0: the trajectory (5.4) starts with zero rate and acceleration) the links are
/// three identical clamped–clamped beams: every frequency of `flexdyn modes` three times.
#[test]
fn at_rest_the_frequencies_are_those_of_flexdyn_modes_three_times_each() {
    for (model, theory, sets) in [
        ("compliant_3rpr", "timoshenko", vec![]),
        ("compliant_3rpr_full", "timoshenko", vec![]),
        ("compliant_3rpr_eb", "euler-bernoulli", vec![]),
        ("compliant_3rpr", "timoshenko", vec!["G=2.67e10", "L=0.04"]),
    ] {
        let mut lin_args = vec!["linearize", "--model", model, "--json"];
        let mut modes_args = vec!["modes", "--theory", theory, "--count", "3", "--json"];
        for s in &sets {
            lin_args.extend(["--set", s]);
            modes_args.extend(["--set", s]);
        }
        let lin = json(&lin_args);
        let reference = omegas(&json(&modes_args));
        let got = omegas(&lin);
        assert_eq!(got.len(), 9, "{model}");
        for (k, w) in got.iter().enumerate() {
            let w0 = reference[k / 3];
            assert!(
                (w / w0 - 1.0).abs() < 1e-9,
                "{model} {sets:?}: mode {} = {w} rad/s, modes says {w0}",
                k + 1
            );
        }
        for m in lin["modes"].as_array().unwrap() {
            assert!(m["damping_ratio"].as_f64().unwrap().abs() < 1e-9, "{m}");
            let f = m["freq_hz"].as_f64().unwrap();
            let w = m["omega_rad_s"].as_f64().unwrap();
            assert!((f * 2.0 * std::f64::consts::PI / w - 1.0).abs() < 1e-14);
        }
        // The documented shape.
        assert_eq!(lin["model"], model);
        assert_eq!(lin["t"], 0.0);
        assert_eq!(lin["state"].as_array().unwrap().len(), 18);
        assert_eq!(lin["state"][9], "delta_1_1_dot");
        assert_eq!(lin["inputs"].as_array().unwrap().len(), 9);
        assert_eq!(lin["inputs"][3], "beta_1_ddot");
        let outputs: Vec<&str> = lin["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(
            &outputs[9..],
            ["w1_mid", "w2_mid", "w3_mid", "w1_l5", "w2_l5", "w3_l5"]
        );
        assert_eq!(lin["A"].as_array().unwrap().len(), 18);
        assert_eq!(lin["B"][0].as_array().unwrap().len(), 9);
        assert_eq!(lin["C"].as_array().unwrap().len(), 15);
        assert!(
            lin["D"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|r| r.as_array().unwrap())
                .all(|v| v.as_f64() == Some(0.0))
        );
    }
}

/// The derived frequencies of a link spinning at `rate`: eigenvalues of `(K0 − Ω² M_φ, M)`
/// from the basis's own shapes, integrated here, with `K0 = M diag(ω₀²)`.
fn derived_spinning(cfg: &Config, kind: ModelKind, rate: f64) -> Vec<f64> {
    let theory = kind.theory();
    let b = Basis::new(&sim::link_properties(cfg), theory, 3, Normalisation::MaxPhi).unwrap();
    let l = cfg.get("link.L");
    let rho = cfg.get("link.rho");
    let (rho_a, rho_i) = (rho * cfg.area(), rho * cfg.second_moment());
    let q = GaussLegendre::new(30).unwrap();
    let int = |f: &dyn Fn(f64) -> f64| q.integrate_composite(f, 0.0, l, 16);
    let n = 3;
    let mut m = DMatrix::zeros(n, n);
    let mut m_phi = DMatrix::zeros(n, n);
    for j in 0..n {
        for k in 0..n {
            let pp = int(&|x| b.shape(0, j + 1, 0, x) * b.shape(0, k + 1, 0, x));
            m_phi[(j, k)] = rho_a * pp;
            m[(j, k)] = rho_a * pp;
            if theory == Theory::Timoshenko {
                m[(j, k)] += rho_i * int(&|x| b.shape(1, j + 1, 0, x) * b.shape(1, k + 1, 0, x));
            }
        }
    }
    let w0 = DMatrix::from_diagonal(
        &(1..=n)
            .map(|j| b.omega(j).powi(2))
            .collect::<Vec<_>>()
            .into(),
    );
    let k0 = &m * w0;
    let k0 = (&k0 + k0.transpose()) * 0.5;
    let chol = m.cholesky().unwrap();
    let linv = chol.l().try_inverse().unwrap();
    let s = &linv * (k0 - m_phi * rate * rate) * linv.transpose();
    let mut w2: Vec<f64> = SymmetricEigen::new((&s + s.transpose()) * 0.5)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    w2.sort_by(f64::total_cmp);
    w2
}

fn spin_link_1(cfg: &Config, rate: f64) -> Vec<f64> {
    let l = linearize::linearize(
        cfg,
        &Request {
            overrides: vec![Override {
                coordinate: "beta_1".into(),
                derivative: 1,
                value: rate,
            }],
            ..Request::at_rest()
        },
    )
    .unwrap();
    l.modes.iter().map(|m| m.omega_rad_s).collect()
}

/// Spinning link 1 lowers its three frequencies as derived; links 2 and 3 keep theirs.
#[test]
fn a_spinning_link_follows_the_derived_frequency_equation() {
    for kind in [
        ModelKind::EULER_BERNOULLI,
        ModelKind::TIMOSHENKO,
        ModelKind::parse("compliant_3rpr_full").unwrap(),
    ] {
        let cfg = Config::defaults(kind).unwrap();
        let at_rest = derived_spinning(&cfg, kind, 0.0);
        let w01 = at_rest[0].sqrt();
        let mut previous = at_rest.clone();
        for fraction in [0.1, 0.3, 0.6, 0.9] {
            let rate = fraction * w01;
            let derived = derived_spinning(&cfg, kind, rate);
            let got = spin_link_1(&cfg, rate);
            assert_eq!(got.len(), 9);
            // Link 1's three frequencies are the lowest of their triples.
            let mut spun = Vec::new();
            let mut still: Vec<f64> = Vec::new();
            for triple in got.chunks(3) {
                spun.push(triple[0]);
                still.extend(&triple[1..]);
            }
            for (j, (w, d)) in spun.iter().zip(&derived).enumerate() {
                assert!(
                    (w * w - d).abs() < 1e-9 * at_rest[j],
                    "{kind} at {rate} rad/s, mode {}: ω² = {} vs derived {d}",
                    j + 1,
                    w * w
                );
                assert!(*d < previous[j], "{kind}: mode {} falls", j + 1);
                if kind == ModelKind::EULER_BERNOULLI {
                    // (3.24), corrected: ω² = ω₀² − β̇².
                    assert!((w * w - (at_rest[j] - rate * rate)).abs() < 1e-9 * at_rest[j]);
                } else {
                    // Slower than (3.24): the rotary inertia is not softened.
                    assert!(w * w > at_rest[j] - rate * rate, "{kind}");
                }
            }
            for (k, w) in still.iter().enumerate() {
                let w0 = at_rest[k / 2].sqrt();
                assert!((w / w0 - 1.0).abs() < 1e-9, "{kind}: links 2, 3 unchanged");
            }
            previous = derived;
        }
    }
}

/// The critical speed: ω₀1 for Euler–Bernoulli, `√λ_min(K0, M_φ)` (above ω₀1) for Timoshenko.
#[test]
fn the_critical_speed_is_where_the_derived_first_frequency_vanishes() {
    for kind in [ModelKind::EULER_BERNOULLI, ModelKind::TIMOSHENKO] {
        let cfg = Config::defaults(kind).unwrap();
        let w01 = derived_spinning(&cfg, kind, 0.0)[0].sqrt();
        let rc = critical_spin(&cfg).unwrap().unwrap();
        // The derived zero: bisect the derived lowest eigenvalue (monotone in Ω²).
        let (mut lo, mut hi) = (0.5 * w01, 2.0 * w01);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if derived_spinning(&cfg, kind, mid)[0] > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        assert!((rc / lo - 1.0).abs() < 1e-9, "{kind}: {rc} vs derived {lo}");
        if kind == ModelKind::EULER_BERNOULLI {
            assert!((rc / w01 - 1.0).abs() < 1e-9, "{rc} vs ω₀1 = {w01}");
        } else {
            assert!(rc > w01 * (1.0 + 1e-6), "{rc} vs ω₀1 = {w01}");
        }
        // Past it, the lowest mode no longer oscillates: a real eigenvalue pair, one growing.
        let l = linearize::spinning(&cfg, 1.01 * rc).unwrap();
        assert!(l.1 < 0.0);
        assert_eq!(l.0[0].damping_ratio.abs(), 1.0);
    }
}

#[test]
fn the_matrix_files_hold_what_the_json_holds() {
    let dir = tempfile::tempdir().unwrap();
    let mat = dir.path().join("ss.m");
    let (ok, out, err) = flexdyn(&[
        "linearize",
        "--t",
        "5e-4",
        "--inputs",
        "all",
        "--format",
        "mat",
        "--output",
        mat.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.is_empty(), "{out}");
    let v = json(&["linearize", "--t", "5e-4", "--inputs", "all", "--json"]);
    assert_eq!(v["inputs"].as_array().unwrap().len(), 27);
    assert_eq!(v["inputs"][0], "u_1");
    assert_eq!(v["inputs"][9], "u_1_dot");
    assert_eq!(v["inputs"][18], "u_1_ddot");
    let text = std::fs::read_to_string(&mat).unwrap();
    // Read A back from the script and compare it, bit for bit, with the JSON's.
    let a_block = text
        .split("A = [\n")
        .nth(1)
        .unwrap()
        .split("];")
        .next()
        .unwrap();
    let a: Vec<Vec<f64>> = a_block
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    let a_json: Vec<Vec<f64>> = serde_json::from_value(v["A"].clone()).unwrap();
    // serde_json's default parser may be one unit in the last place off; the script's numbers
    // are Rust's own shortest round-trip form.
    assert_eq!(a.len(), a_json.len());
    for (r, rj) in a.iter().zip(&a_json) {
        for (x, y) in r.iter().zip(rj) {
            assert!((x - y).abs() <= 2.0 * f64::EPSILON * x.abs(), "{x} vs {y}");
        }
    }
    assert!(text.contains("inputs = {'u_1', 'u_2'"), "{text}");
    assert!(text.contains("omega_rad_s = ["), "{text}");
    // Along the motion the frequencies have shifted (by little) from those at rest.
    let rest = omegas(&json(&["linearize", "--json"]));
    let moving = omegas(&v);
    assert!(rest.iter().zip(&moving).any(|(a, b)| a != b));

    let csv_dir = dir.path().join("csv");
    let (ok, _, err) = flexdyn(&[
        "linearize",
        "--format",
        "csv",
        "--output",
        csv_dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    for f in ["A.csv", "B.csv", "C.csv", "D.csv", "modes.csv"] {
        assert!(csv_dir.join(f).exists(), "{f}");
    }
    let b = std::fs::read_to_string(csv_dir.join("B.csv")).unwrap();
    let header = b.lines().next().unwrap();
    assert!(header.starts_with("row,u_1_ddot,u_2_ddot"), "{header}");
    assert_eq!(b.lines().count(), 19);
    let modes = std::fs::read_to_string(csv_dir.join("modes.csv")).unwrap();
    assert_eq!(modes.lines().count(), 10);
}

#[test]
fn bad_input_is_explained() {
    let err = |args: &[&str]| {
        let (ok, _, e) = flexdyn(args);
        assert!(!ok, "{args:?} succeeded");
        // miette wraps the message at 80 columns behind `│`: join it back into one line.
        e.replace(['│', '×'], " ")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    };
    let e = err(&["linearize", "--t", "-1"]);
    assert!(e.contains("`--t` = -1 s is out of range [0, 1e3]"), "{e}");
    let e = err(&["linearize", "--t", "inf"]);
    assert!(e.contains("`--t`"), "{e}");
    let e = err(&["linearize", "--set", "beta_1_dto=1"]);
    assert!(e.contains("did you mean `beta_1_dot`"), "{e}");
    let e = err(&["linearize", "--set", "Gg=1"]);
    assert!(e.contains("did you mean `G`"), "{e}");
    let e = err(&["linearize", "--set", "G=-1"]);
    assert!(e.contains("out of range"), "{e}");
    let e = err(&["linearize", "--model", "compliant_3rp"]);
    assert!(e.contains("did you mean `compliant_3rpr`"), "{e}");
    let e = err(&["linearize", "--format", "mat"]);
    assert!(e.contains("--output"), "{e}");
    let e = err(&["linearize", "--inputs", "values"]);
    assert!(e.contains("accel") && e.contains("all"), "{e}");
}
