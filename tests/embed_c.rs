//! `flexdyn emit-c`: C programs compiled with `cc -Wall -Werror -std=c99 -pedantic` call the
//! built libraries and print every result with 17 digits; each must match the generated model
//! called from Rust (or, for a model written here, the interpreter and the closed-form
//! energies) to 1e-13 of the largest entry. The worked example of docs/embedding.md is
//! compiled and run as written. The libraries are built by the `flexdyn` binary in the shared
//! `target/embed-build`, so the dependencies compile once for every library.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use flexdyn::models::{compliant_3rpr as rpr, driven_oscillator as osc, spring_pendulum as sp};
use flexdyn::runtime::nalgebra::SVector;
use flexdyn::runtime::{Dynamics, GeneratedModel, Prescribed};

fn out_dir(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("embed_c")
        .join(name)
}

fn run(cmd: &mut Command) -> String {
    let out = cmd
        .stderr(Stdio::piped())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `flexdyn emit-c model -o dir`; also compiles the header alone, pedantic.
fn emit_c(model: &Path, name: &str) -> PathBuf {
    let dir = out_dir(name);
    let said = run(Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .arg("emit-c")
        .arg(model)
        .arg("-o")
        .arg(&dir));
    assert!(said.starts_with("wrote "), "{said}");
    let header = dir.join(format!("{name}.h"));
    run(Command::new("cc")
        .args([
            "-Wall",
            "-Werror",
            "-pedantic",
            "-std=c99",
            "-fsyntax-only",
            "-x",
            "c",
        ])
        .arg(&header));
    dir
}

/// Compiles `source` against the shared library of `name` in `dir` and returns the program.
fn compile(dir: &Path, name: &str, program: &str, source: &str) -> PathBuf {
    let c = dir.join(format!("{program}.c"));
    std::fs::write(&c, source).unwrap();
    let exe = dir.join(program);
    run(Command::new("cc")
        .args(["-Wall", "-Werror", "-pedantic", "-std=c99", "-I"])
        .arg(dir)
        .arg(&c)
        .arg("-L")
        .arg(dir)
        .arg(format!("-lflexdyn_{name}"))
        .arg(format!("-Wl,-rpath,{}", dir.display()))
        .arg("-lm")
        .arg("-o")
        .arg(&exe));
    exe
}

/// A C program that reads parameters, the number of integrals given (all or none) and
/// those integrals, and evaluation points from standard input, and prints mass, rhs,
/// accelerations and energies per point, then makes two bad calls. With no integrals it
/// passes NULL, 0: the library computes them from the parameters.
fn driver(name: &str) -> String {
    let up = name.to_uppercase();
    r#"#include <stdio.h>
#include "MODEL.h"

#define N UPPER_N
#define P UPPER_P

static void row(const char *what, const double *v, size_t n) {
    size_t i;
    printf("%s", what);
    for (i = 0; i < n; i++)
        printf(" %.17g", v[i]);
    printf("\n");
}

static int read_values(double *v, size_t n) {
    size_t i;
    for (i = 0; i < n; i++)
        if (scanf("%lf", &v[i]) != 1)
            return 0;
    return 1;
}

int main(void) {
    double params[UPPER_NUM_PARAMS + 1], integrals[UPPER_NUM_INTEGRALS + 1];
    double t, q[N + 1], qd[N + 1], p[3 * P + 1], mass[N * N], rhs[N], acc[N], e[2];
    double given;
    size_t n_integrals;
    MODEL_model *m = NULL;
    int32_t s;
    if (!read_values(params, UPPER_NUM_PARAMS) || !read_values(&given, 1))
        return 2;
    n_integrals = given > 0 ? UPPER_NUM_INTEGRALS : 0;
    if (!read_values(integrals, n_integrals))
        return 2;
    s = MODEL_new(params, UPPER_NUM_PARAMS, n_integrals ? integrals : NULL, n_integrals, &m);
    if (s != FLEXDYN_OK) {
        printf("new %d %s\n", (int)s, MODEL_last_error());
        return 1;
    }
    while (scanf("%lf", &t) == 1) {
        if (!read_values(q, N) || !read_values(qd, N) || !read_values(p, 3 * P))
            return 2;
        s = MODEL_mass(m, t, q, N, p, 3 * P, mass, N * N);
        if (s == FLEXDYN_OK)
            s = MODEL_rhs(m, t, q, qd, N, p, 3 * P, rhs, N);
        if (s == FLEXDYN_OK)
            s = MODEL_accelerations(m, t, q, qd, N, p, 3 * P, acc, N);
        if (s == FLEXDYN_OK)
            s = MODEL_energy(m, t, q, qd, N, p, 3 * P, &e[0], &e[1]);
        if (s != FLEXDYN_OK) {
            printf("error %d %s\n", (int)s, MODEL_last_error());
            return 1;
        }
        row("mass", mass, N * N);
        row("rhs", rhs, N);
        row("acc", acc, N);
        row("energy", e, 2);
    }
    s = MODEL_accelerations(NULL, 0.0, q, qd, N, p, 3 * P, acc, N);
    printf("null %d %s\n", (int)s, MODEL_last_error());
    s = MODEL_rhs(m, 0.0, q, qd, N + 1, p, 3 * P, rhs, N);
    printf("length %d %s\n", (int)s, MODEL_last_error());
    MODEL_free(m);
    return 0;
}
"#
    .replace("UPPER", &up)
    .replace("MODEL", name)
}

/// One evaluation point: t, q, qd, p (values, rates, accelerations).
struct Point {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    p: Vec<f64>,
}

/// The results at one point, as the C program prints them.
#[derive(Debug)]
struct Results {
    mass: Vec<f64>,
    rhs: Vec<f64>,
    acc: Vec<f64>,
    energy: Vec<f64>,
}

/// Deterministic points: a small linear congruential generator, values in `[lo, hi]`.
fn points(n: usize, np: usize, count: usize, q_scale: f64, p_scale: f64) -> Vec<Point> {
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    (0..count)
        .map(|_| Point {
            t: 0.5 * (next() + 1.0),
            q: (0..n).map(|_| q_scale * next()).collect(),
            qd: (0..n).map(|_| q_scale * next()).collect(),
            p: (0..3 * np).map(|_| p_scale * next()).collect(),
        })
        .collect()
}

fn input(params: &[f64], integrals: &[f64], pts: &[Point]) -> String {
    let mut s = String::new();
    let mut put = |v: &[f64]| {
        for x in v {
            s += &format!("{x:e}\n");
        }
    };
    put(params);
    put(&[integrals.len() as f64]);
    put(integrals);
    for pt in pts {
        put(&[pt.t]);
        put(&pt.q);
        put(&pt.qd);
        put(&pt.p);
    }
    s
}

/// Runs the driver and returns its results per point and its two bad-call lines.
fn run_driver(exe: &Path, stdin: &str) -> (Vec<Results>, Vec<String>) {
    use std::io::Write as _;
    let mut child = Command::new(exe)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(out.status.success(), "driver failed: {text}");
    let mut results = Vec::new();
    let mut bad = Vec::new();
    let mut current: Vec<Vec<f64>> = Vec::new();
    for line in text.lines() {
        let (tag, rest) = line.split_once(' ').unwrap_or((line, ""));
        if tag == "null" || tag == "length" {
            bad.push(line.to_string());
            continue;
        }
        current.push(
            rest.split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect(),
        );
        if tag == "energy" {
            let [mass, rhs, acc, energy]: [Vec<f64>; 4] =
                std::mem::take(&mut current).try_into().unwrap();
            results.push(Results {
                mass,
                rhs,
                acc,
                energy,
            });
        }
    }
    (results, bad)
}

/// `c` matches `rust` to 1e-13 of the largest magnitude in `rust`.
fn close(what: &str, c: &[f64], rust: &[f64]) {
    assert_eq!(c.len(), rust.len(), "{what}: lengths");
    let scale = rust.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
    for (k, (a, b)) in c.iter().zip(rust).enumerate() {
        assert!(
            (a - b).abs() <= 1e-13 * scale,
            "{what}[{k}]: C {a:e} vs Rust {b:e} (scale {scale:e})"
        );
    }
}

fn compare(name: &str, c: &[Results], rust: &[Results]) {
    assert_eq!(c.len(), rust.len(), "{name}: number of points");
    for (k, (a, b)) in c.iter().zip(rust).enumerate() {
        close(&format!("{name} point {k} mass"), &a.mass, &b.mass);
        close(&format!("{name} point {k} rhs"), &a.rhs, &b.rhs);
        close(&format!("{name} point {k} accelerations"), &a.acc, &b.acc);
        close(&format!("{name} point {k} energy"), &a.energy, &b.energy);
    }
}

fn bad_calls(name: &str, bad: &[String]) {
    assert_eq!(bad.len(), 2, "{bad:?}");
    assert!(
        bad[0].starts_with(&format!("null 1 {name}_accelerations: `model` is NULL")),
        "{}",
        bad[0]
    );
    assert!(
        bad[1].starts_with(&format!("length 2 {name}_rhs: q has length")),
        "{}",
        bad[1]
    );
}

/// The generated model's results from Rust, through the `Dynamics` trait.
fn rust_results<M: Dynamics<N, P>, const N: usize, const P: usize>(
    m: &M,
    pts: &[Point],
) -> Vec<Results> {
    pts.iter()
        .map(|pt| {
            let q = SVector::<f64, N>::from_column_slice(&pt.q);
            let qd = SVector::<f64, N>::from_column_slice(&pt.qd);
            let p = Prescribed::<P> {
                value: SVector::from_column_slice(&pt.p[..P]),
                rate: SVector::from_column_slice(&pt.p[P..2 * P]),
                accel: SVector::from_column_slice(&pt.p[2 * P..]),
            };
            let mm = m.mass(pt.t, &q, &p);
            let (t_kin, v_pot) = m.energy(pt.t, &q, &qd, &p);
            Results {
                mass: (0..N * N).map(|k| mm[(k / N, k % N)]).collect(),
                rhs: m.rhs(pt.t, &q, &qd, &p).iter().copied().collect(),
                acc: m
                    .accelerations(pt.t, &q, &qd, &p)
                    .unwrap()
                    .iter()
                    .copied()
                    .collect(),
                energy: vec![t_kin, v_pot],
            }
        })
        .collect()
}

fn model_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{name}.lag"))
}

/// Builds a compiled model from values in table order, as the C library's `_new` does.
fn build<M: GeneratedModel<N, P>, const N: usize, const P: usize>(
    params: &[f64],
    integrals: &[f64],
) -> M {
    let p = M::params_from_lookup(|n| {
        M::PARAMETERS
            .iter()
            .position(|q| q.name == n)
            .map(|k| params[k])
    })
    .unwrap();
    let i = M::integrals_from_lookup(|n| {
        M::INTEGRALS
            .iter()
            .position(|x| *x == n)
            .map(|k| integrals[k])
    })
    .unwrap();
    M::build(p, i).unwrap()
}

#[test]
fn lumped_model_with_prescribed_motion_matches_rust() {
    let dir = emit_c(&model_file("driven_oscillator"), "driven_oscillator");
    let exe = compile(
        &dir,
        "driven_oscillator",
        "driver",
        &driver("driven_oscillator"),
    );
    let params = [2.5, 300.0, 1.25];
    let pts = points(osc::N, osc::P, 6, 0.3, 2.0);
    let (c, bad) = run_driver(&exe, &input(&params, &[], &pts));
    let m: osc::Model = build(&params, &[]);
    compare("driven_oscillator", &c, &rust_results(&m, &pts));
    bad_calls("driven_oscillator", &bad);
}

#[test]
fn timoshenko_3rpr_model_with_given_or_computed_integrals_matches_rust() {
    use flexdyn::app::{Config, ModelKind};
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
    let values = cfg.model_params().unwrap();
    let params: Vec<f64> = <rpr::Model as GeneratedModel<{ rpr::N }, { rpr::P }>>::PARAMETERS
        .iter()
        .map(|q| values[q.name])
        .collect();
    let modes = <rpr::Model as GeneratedModel<{ rpr::N }, { rpr::P }>>::MODES;
    let basis = flexdyn::app::sim::basis(&cfg, ModelKind::TIMOSHENKO, modes).unwrap();
    let p = rpr::Params::from_lookup(|n| values.get(n).copied()).unwrap();
    let ints = rpr::Integrals::compute(&p, &basis).unwrap();
    let integrals: Vec<f64> = rpr::Integrals::NAMES
        .iter()
        .map(|n| ints.get(n).unwrap())
        .collect();
    assert!(!integrals.is_empty());

    let dir = emit_c(&model_file("compliant_3rpr"), "compliant_3rpr");
    let exe = compile(&dir, "compliant_3rpr", "driver", &driver("compliant_3rpr"));
    let pts = points(rpr::N, rpr::P, 4, 1e-4, 0.5);
    let (c, bad) = run_driver(&exe, &input(&params, &integrals, &pts));
    let m = rpr::Model::new(p, ints).unwrap();
    let rust = rust_results(&m, &pts);
    compare("compliant_3rpr", &c, &rust);
    bad_calls("compliant_3rpr", &bad);

    // No integrals: the library computes them from L, rho1, rhoI, EI, KAG (the runtime's
    // shape recipe, with density 1), and matches the model whose integrals came from the
    // application's basis of the physical link (E, G, ρ, A, I).
    let (c, bad) = run_driver(&exe, &input(&params, &[], &pts));
    compare("compliant_3rpr (integrals computed)", &c, &rust);
    bad_calls("compliant_3rpr", &bad);
    // A link length the mode shapes refuse is a parameter error naming it.
    let mut short = params.clone();
    let l = <rpr::Model as GeneratedModel<{ rpr::N }, { rpr::P }>>::PARAMETERS
        .iter()
        .position(|q| q.name == "L")
        .unwrap();
    short[l] = -0.1;
    let Err(e) = flexdyn_capi::wrapper::build::<rpr::Model, { rpr::N }, { rpr::P }>(&short, &[])
    else {
        panic!("a negative length is refused");
    };
    assert_eq!(e.status, flexdyn_capi::Status::Parameter, "{e:?}");
    assert!(
        e.message.contains("mode shapes: invalid link parameter"),
        "{}",
        e.message
    );
}

/// A model nobody shipped: a bob on a rod of length a hinged to a spring-held slider on a
/// prescribed sled. Mass, rhs and accelerations against the interpreter, energies against
/// their closed forms.
#[test]
fn model_written_here_matches_interpreter_and_closed_form() {
    let text = r#"model sled "a pendulum hinged to a spring-held slider on a prescribed sled"
param m [kg] "bob mass"
param k [N/m] "spring stiffness"
param a [m] "rod length"
param g [m/s^2] "gravity"
prescribed s [m] "sled position"
coord x [m] "slider position on the sled"
coord th [rad] "rod angle from the downward vertical"
kinetic = 1/2 * m * ((der(s) + der(x) + a * cos(th) * der(th))^2 + (a * sin(th) * der(th))^2)
potential = 1/2 * k * x^2 - m * g * a * cos(th)
"#;
    let dir = out_dir("sled");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("sled.lag");
    std::fs::write(&file, text).unwrap();
    let dir = emit_c(&file, "sled");
    let exe = compile(&dir, "sled", "driver", &driver("sled"));
    let params = [0.75, 120.0, 0.4, 9.81];
    let mut pts = points(2, 1, 6, 1.0, 1.5);
    for pt in &mut pts {
        pt.q[1] = 0.3 + 0.5 * pt.q[1].abs(); // away from th = 0, where the mass is singular
    }
    let (c, bad) = run_driver(&exe, &input(&params, &[], &pts));

    let d = flexdyn_codegen::derive(
        "sled.lag",
        text,
        &flexdyn_codegen::GenerateOptions::default(),
    )
    .unwrap_or_else(|f| panic!("{}", f.rendered));
    let [m, k, a, g] = params;
    let rust: Vec<Results> = pts
        .iter()
        .map(|pt| {
            let v: BTreeMap<String, f64> = [
                ("m", m),
                ("k", k),
                ("a", a),
                ("g", g),
                ("t", pt.t),
                ("x", pt.q[0]),
                ("th", pt.q[1]),
                ("x_dot", pt.qd[0]),
                ("th_dot", pt.qd[1]),
                ("s", pt.p[0]),
                ("s_dot", pt.p[1]),
                ("s_ddot", pt.p[2]),
            ]
            .into_iter()
            .map(|(n, x)| (n.to_string(), x))
            .collect();
            let e = flexdyn_codegen::evaluate(&d, &v).unwrap();
            let (x, th, xd, thd, sd) = (pt.q[0], pt.q[1], pt.qd[0], pt.qd[1], pt.p[1]);
            let kinetic =
                0.5 * m * ((sd + xd + a * th.cos() * thd).powi(2) + (a * th.sin() * thd).powi(2));
            let potential = 0.5 * k * x * x - m * g * a * th.cos();
            Results {
                mass: (0..4).map(|i| e.mass[(i / 2, i % 2)]).collect(),
                rhs: e.rhs.iter().copied().collect(),
                acc: e.qddot.iter().copied().collect(),
                energy: vec![kinetic, potential],
            }
        })
        .collect();
    compare("sled", &c, &rust);
    bad_calls("sled", &bad);
}

/// The `## C` example of docs/embedding.md, compiled as written, against the generated
/// `spring_pendulum` called from Rust; linked statically too.
#[test]
fn documented_example_runs_and_matches_rust() {
    let doc = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/embedding.md"),
    )
    .unwrap();
    let section = &doc[doc
        .find("\n## C\n")
        .expect("docs/embedding.md has a `## C` section")..];
    let start = section.find("```c\n").unwrap() + 5;
    let source = &section[start..start + section[start..].find("```").unwrap()];
    let dir = emit_c(&model_file("spring_pendulum"), "spring_pendulum");
    let exe = compile(&dir, "spring_pendulum", "pendulum", source);
    let printed = run(&mut Command::new(&exe));

    let c = dir.join("pendulum.c");
    let static_exe = dir.join("pendulum_static");
    run(Command::new("cc")
        .args(["-Wall", "-Werror", "-std=c99", "-I"])
        .arg(&dir)
        .arg(&c)
        .arg(dir.join("libflexdyn_spring_pendulum.a"))
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&static_exe));
    assert_eq!(run(&mut Command::new(&static_exe)), printed);

    let m: sp::Model = build(&[1.5, 40.0, 0.5, 9.81], &[]);
    let q = SVector::from([0.6, 0.3]);
    let qd = SVector::from([0.1, -0.2]);
    let p = Prescribed::zero();
    let acc = m.accelerations(0.0, &q, &qd).unwrap();
    let (t_kin, v_pot) = Dynamics::energy(&m, 0.0, &q, &qd, &p);
    let values: BTreeMap<&str, f64> = printed
        .lines()
        .filter_map(|l| l.split_once(' '))
        .filter_map(|(k, v)| Some((k, v.parse().ok()?)))
        .collect();
    close("r_ddot", &[values["r_ddot"]], &[acc[0]]);
    close("theta_ddot", &[values["theta_ddot"]], &[acc[1]]);
    close("T", &[values["T"]], &[t_kin]);
    close("V", &[values["V"]], &[v_pot]);
    assert!(
        printed.contains(
            "status 4: spring_pendulum_accelerations: the mass matrix is not symmetric positive definite at t = 0 s"
        ),
        "{printed}"
    );
}

/// The header written from the derived model equals the one written from the compiled
/// model's `GeneratedModel` tables.
#[test]
fn header_from_derivation_equals_header_from_compiled_tables() {
    let path = model_file("compliant_3rpr");
    let source = std::fs::read_to_string(&path).unwrap();
    let d = flexdyn_codegen::derive("compliant_3rpr.lag", &source, &Default::default())
        .unwrap_or_else(|f| panic!("{}", f.rendered));
    let derived = flexdyn::embed::c::model_info(&d);
    let compiled = flexdyn_capi::CModelInfo::of::<rpr::Model, { rpr::N }, { rpr::P }>();
    assert_eq!(derived, compiled);
    assert_eq!(
        flexdyn_capi::header(&derived),
        flexdyn_capi::header(&compiled)
    );
}

/// A closed chain with a run-time input (the slider-crank) is refused by `emit-c`, not built
/// into a library that would integrate it without constraint forces and with its input at
/// zero; `fmu` builds it (Co-Simulation only, `tests/fmu_fmpy.rs`) but only with its
/// independent coordinates named. Nothing is written on refusal.
#[test]
fn closed_chain_is_refused_by_every_route() {
    let model = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/slider_crank.lag");
    let dir = out_dir("refused");
    let _ = std::fs::remove_dir_all(&dir);
    let fmu = out_dir("refused.fmu");
    for (command, out, says) in [
        (
            "emit-c",
            &dir,
            "model `slider_crank` has constraints (pin_x, pin_y) and run-time inputs (tau): \
             the C library of it would integrate M q̈ = rhs without constraint forces",
        ),
        (
            "fmu",
            &fmu,
            "model `slider_crank` has 3 coordinates and 2 constraints (pin_x, pin_y), so 1 \
             coordinate(s) are independent: name them with `--free NAME,…`",
        ),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
            .arg(command)
            .arg(&model)
            .arg("-o")
            .arg(out)
            .output()
            .unwrap();
        let err = one_line(&String::from_utf8_lossy(&o.stderr));
        assert_eq!(o.status.code(), Some(1), "{command}: {err}");
        assert!(err.contains(says), "{command}: {err}");
        assert!(!out.exists(), "{command}: nothing written on refusal");
    }
}

/// An error report as one line: miette's frame (`×`, `│`) and line breaks removed.
fn one_line(report: &str) -> String {
    report
        .replace(['×', '│'], " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}
