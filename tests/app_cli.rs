//! The `flexdyn simulate`, `sweep` and `reproduce` commands end to end, and their errors.

mod support;

use support::flexdyn;

use flexdyn::app::reproduce::{Plan, reproduce, reproduce_with_control};
use flexdyn::app::table::Table;
use flexdyn::app::{Config, ModelKind};

#[test]
fn simulate_writes_the_documented_columns() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sim.csv");
    let (ok, _, err) = flexdyn(&[
        "simulate",
        "--samples",
        "21",
        "--rtol",
        "1e-6",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let t = Table::from_csv(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut expected = vec!["t".to_string()];
    for i in 1..=3 {
        for j in 1..=3 {
            expected.push(format!("delta_{i}_{j}"));
        }
    }
    for i in 1..=3 {
        expected.push(format!("w{i}_mid"));
    }
    for i in 1..=3 {
        expected.push(format!("w{i}_l5"));
    }
    assert_eq!(t.names(), expected.as_slice());
    assert_eq!(t.rows(), 21);
    let time = t.column("t").unwrap();
    assert_eq!(time[0], 0.0);
    assert!((time[20] - 1e-3).abs() < 1e-15);
}

#[test]
fn simulate_json_summarises_the_run() {
    let (ok, out, err) = flexdyn(&[
        "simulate",
        "--model",
        "compliant_3rpr_eb",
        "--solver",
        "perturbation",
        "--samples",
        "11",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["model"], "compliant_3rpr_eb");
    assert_eq!(v["solver"], "perturbation");
    assert_eq!(v["max_abs_w_mid_m"].as_array().unwrap().len(), 3);
    assert!(v["perturbation"]["epsilon"].is_number(), "{v}");
    // The error estimates: one size per order, the truncation estimate (the bound on the next
    // order when that stopped the series, else the last order's size), and the interpolation
    // bound, all within the default tolerance of the solution.
    let pert = &v["perturbation"];
    let terms = pert["order_terms_m"].as_array().unwrap();
    assert_eq!(
        terms.len(),
        pert["orders"].as_u64().unwrap() as usize + 1,
        "{v}"
    );
    let truncation = &pert["truncation_estimate_m"];
    assert!(
        truncation == terms.last().unwrap() || truncation == &pert["next_order_bound_m"],
        "{v}"
    );
    let peak = terms[0].as_f64().unwrap();
    assert!(truncation.as_f64().unwrap() <= 1e-8 * peak, "{v}");
    assert!(
        pert["interpolation_estimate_m"].as_f64().unwrap() <= 1e-8 * peak,
        "{v}"
    );
    assert!(v["wall_time_s"].as_f64().unwrap() >= 0.0);
}

/// Each bad command line fails with a message containing `expected`.
fn check_error(args: &[&str], expected: &str) {
    let (ok, _, err) = flexdyn(args);
    assert!(!ok, "{args:?} should fail");
    assert!(
        err.contains(expected),
        "{args:?}: `{expected}` not in {err}"
    );
}

#[test]
fn bad_input_is_a_clear_error() {
    check_error(&["simulate", "--set", "Gg=1"], "did you mean `G`");
    check_error(&["simulate", "--set", "link.h=-0.003"], "`link.h`");
    check_error(&["simulate", "--set", "link.K=2"], "(0, 1]");
    check_error(
        &["simulate", "--model", "compliant_3rp"],
        "did you mean `compliant_3rpr`",
    );
    check_error(&["simulate", "--solver", "rk45"], "did you mean");
    check_error(&["simulate", "--samples", "1"], "solver.samples");
    check_error(
        &["sweep", "link.hh", "0.001", "0.002", "2"],
        "did you mean `link.h`",
    );
    check_error(
        &["sweep", "h", "0.001", "0.002", "2", "--metric", "freq"],
        "metric",
    );
    check_error(
        &["simulate", "--config", "/no/such/file.toml"],
        "/no/such/file.toml",
    );
}

fn freq1_ratio(model: &str) -> f64 {
    let (ok, out, err) = flexdyn(&[
        "sweep", "h", "0.002", "0.004", "3", "--metric", "freq1", "--model", model,
    ]);
    assert!(ok, "{err}");
    let t = Table::from_csv(&out).unwrap();
    assert_eq!(t.names(), ["link.h", "freq1_hz"]);
    assert_eq!(t.column("link.h").unwrap(), [0.002, 0.003, 0.004]);
    let f = t.column("freq1_hz").unwrap();
    assert!(f[0] < f[1] && f[1] < f[2], "{f:?}");
    f[2] / f[0]
}

#[test]
fn sweep_of_the_height_scales_the_first_frequency() {
    // Euler–Bernoulli: ω = (βL)² √(EI/ρA) / L² and I/A = h²/12, so doubling h doubles ω
    // exactly.
    let eb = freq1_ratio("compliant_3rpr_eb");
    assert!((eb - 2.0).abs() < 1e-9, "{eb}");
    // Timoshenko: shear and rotary inertia soften the deeper section more, so less than 2.
    let tb = freq1_ratio("compliant_3rpr");
    assert!(tb > 1.0 && tb < 2.0 - 1e-3, "{tb}");
}

/// The closed chain's figures under the configuration's gains and under stiffer ones: the
/// stiffer controller holds the platform closer to (5.4) at every hinge stiffness (the
/// tracking error is first order in 1/k_p, tests/compliant_3rpr_free.rs), and the report
/// names the gains it ran.
#[test]
fn reproduce_runs_the_closed_chain_under_the_gains_given() {
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
    let plan = Plan {
        samples: 21,
        sweep_points: 3,
        frequency_points: 3,
        free_points: 3,
    };
    let tracking = |control: &Config| {
        let dir = tempfile::tempdir().unwrap();
        let reports = reproduce_with_control(&cfg, control, dir.path(), plan).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("fig10b.csv")).unwrap();
        let table = Table::from_csv(&csv).unwrap();
        let text = reports
            .iter()
            .find(|r| r.id == "fig10b")
            .map(|r| r.measured.join(" "))
            .unwrap();
        (table.column("max_tracking_error_m").unwrap().to_vec(), text)
    };
    let base = cfg.for_model(ModelKind::FREE).unwrap();
    let kp = base.get("control.kp");
    let mut stiff = base.clone();
    stiff.set_value("control.kp", 10.0 * kp).unwrap();
    let (soft_err, soft_text) = tracking(&base);
    let (stiff_err, stiff_text) = tracking(&stiff);
    assert!(
        soft_text.contains(&format!("k_p = {kp:.3e}")),
        "{soft_text}"
    );
    assert!(
        stiff_text.contains(&format!("k_p = {:.3e}", 10.0 * kp)),
        "{stiff_text}"
    );
    eprintln!("largest tracking error: {soft_err:?} m at k_p, {stiff_err:?} m at 10 k_p");
    assert_eq!(soft_err.len(), stiff_err.len());
    for (s, k) in soft_err.iter().zip(&stiff_err) {
        assert!(
            *k < 0.5 * s,
            "stiffer gains track worse: {k:e} against {s:e} m"
        );
    }
    // The same call with the open model's configuration as the control is refused.
    let dir = tempfile::tempdir().unwrap();
    let e = reproduce_with_control(&cfg, &cfg, dir.path(), plan).unwrap_err();
    assert!(e.to_string().contains("compliant_3rpr_free"), "{e}");
}

#[test]
fn reproduce_writes_every_figure_and_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
    let plan = Plan {
        samples: 101,
        sweep_points: 3,
        frequency_points: 3,
        free_points: 3,
    };
    let reports = reproduce(&cfg, dir.path(), plan).unwrap();
    let ids: Vec<&str> = reports.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "fig4", "fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "fig10b", "figtrack",
            "figspin"
        ]
    );
    let html = std::fs::read_to_string(dir.path().join("index.html")).unwrap();
    for id in &ids {
        let svg = std::fs::read_to_string(dir.path().join(format!("{id}.svg"))).unwrap();
        assert!(svg.contains("<text"), "{id}.svg has text");
        assert!(svg.contains("Fig."), "{id}.svg has its title");
        let csv = std::fs::read_to_string(dir.path().join(format!("{id}.csv"))).unwrap();
        assert!(Table::from_csv(&csv).unwrap().rows() >= 3, "{id}.csv");
        assert!(
            html.contains(&format!("src=\"{id}.svg\"")),
            "{id} in index.html"
        );
    }
    // No temporary file is left in the folder.
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.starts_with('.'), "left over: {name}");
    }
    // The Figure 10 report states what the hinge stiffness does, computed.
    let fig10 = &reports[6];
    assert!(
        fig10.measured.iter().any(|m| m.contains("does not enter")),
        "{fig10:?}"
    );
    // Figure 10b runs the free model: its deflection is the prescribed model's to within the
    // tracking (a few percent at the default gains), and the tracking figure's verdict needs
    // the drift ≤ 1e-12 m, the energy balance ≤ 1e-9 and the platform within 1 % of the travel.
    let csv = std::fs::read_to_string(dir.path().join("fig10b.csv")).unwrap();
    let t = Table::from_csv(&csv).unwrap();
    let rel = t.column("free_over_prescribed_minus_1").unwrap();
    assert!(rel.iter().all(|r| r.abs() < 0.05), "{rel:?}");
    let kth = t.column("kth_nm_per_rad").unwrap();
    assert!(kth.windows(2).all(|w| w[1] > w[0]), "{kth:?}");
    let track = &reports[8];
    assert_eq!(track.id, "figtrack");
    assert_eq!(
        track.verdict,
        flexdyn::app::report::Verdict::Confirmed,
        "{track:?}"
    );
    // The spinning-link figure checks (3.24) against the linearised frequencies.
    let spin = &reports[9];
    assert!(
        spin.measured
            .iter()
            .any(|m| m.contains("(3.24) with the corrected β_jL holds for the Euler–Bernoulli")),
        "{spin:?}"
    );
}

/// `sweep --shard K/N` runs a deterministic slice; `sweep merge` joins the slices, in any order,
/// into exactly the bytes one run writes, and names the points a missing shard leaves out.
#[test]
fn sharded_sweeps_merge_into_the_single_run_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let path = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let sweep = ["sweep", "h", "0.001", "0.005", "9", "--metric", "freq1"];
    let run = |extra: &[&str]| {
        let mut args = sweep.to_vec();
        args.extend_from_slice(extra);
        let (ok, _, err) = flexdyn(&args);
        assert!(ok, "{extra:?}: {err}");
    };
    run(&["--out", &path("whole.csv")]);
    for k in 1..=3 {
        run(&[
            "--shard",
            &format!("{k}/3"),
            "--out",
            &path(&format!("s{k}.csv")),
        ]);
    }
    let s2 = std::fs::read_to_string(path("s2.csv")).unwrap();
    assert!(
        s2.starts_with("point,points,link.h,freq1_hz\n1,9,0.0015,"),
        "{s2}"
    );
    assert_eq!(s2.lines().count(), 1 + 3, "points 1, 4 and 7:\n{s2}");
    let (ok, _, err) = flexdyn(&[
        "sweep",
        "merge",
        &path("s3.csv"),
        &path("s1.csv"),
        &path("s2.csv"),
        "--out",
        &path("merged.csv"),
    ]);
    assert!(ok, "{err}");
    assert_eq!(
        std::fs::read(path("merged.csv")).unwrap(),
        std::fs::read(path("whole.csv")).unwrap()
    );
    let (ok, _, err) = flexdyn(&["sweep", "merge", &path("s1.csv"), &path("s3.csv")]);
    assert!(!ok);
    // miette wraps long lines with `│`: join them.
    let err: Vec<&str> = err.split_whitespace().filter(|w| *w != "│").collect();
    let err = err.join(" ");
    assert!(err.contains("missing: 1, 4, 7"), "{err}");
    let (ok, _, err) = flexdyn(&["sweep", "merge", &path("whole.csv")]);
    assert!(!ok);
    assert!(err.contains("columns point, points"), "{err}");
    check_error(
        &["sweep", "h", "0.001", "0.005", "9", "--shard", "4/3"],
        "K/N with 1 ≤ K ≤ N",
    );
}

/// A grid over two keys (`--param`, the last varying fastest) and the same points read from a
/// CSV file (`--points`) write the same bytes; both shard and merge back into them; a grid row
/// equals the one-key sweep with the other key set by `--set`; bad files name line and column.
#[test]
fn grids_and_point_files_shard_and_merge_into_the_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let path = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let run = |args: &[&str]| {
        let (ok, out, err) = flexdyn(args);
        assert!(ok, "{args:?}: {err}");
        out
    };
    let read = |n: &str| std::fs::read(path(n)).unwrap();
    let merge_into = |shards: &[String], out: &str| {
        let mut args = vec!["sweep", "merge"];
        args.extend(shards.iter().rev().map(String::as_str));
        let o = path(out);
        args.extend(["--out", &o]);
        run(&args);
    };
    let grid = [
        "sweep",
        "--param",
        "h=0.002:0.003:2",
        "--param",
        "G=1e10:3e10:3",
        "--metric",
        "freq1",
    ];
    let whole = run(&grid);
    let t = Table::from_csv(&whole).unwrap();
    assert_eq!(t.names(), ["link.h", "link.G", "freq1_hz"]);
    assert_eq!(
        t.column("link.h").unwrap(),
        [0.002, 0.002, 0.002, 0.003, 0.003, 0.003]
    );
    assert_eq!(
        t.column("link.G").unwrap(),
        [1e10, 2e10, 3e10, 1e10, 2e10, 3e10]
    );
    // The grid's G = 2e10 rows are the one-key sweep at G = 2e10, to the last digit.
    let one = Table::from_csv(&run(&[
        "sweep", "h", "0.002", "0.003", "2", "--set", "G=2e10", "--metric", "freq1",
    ]))
    .unwrap();
    let f = t.column("freq1_hz").unwrap();
    assert_eq!([f[1], f[4]], one.column("freq1_hz").unwrap());
    // Shearing softens: a stiffer G raises the frequency.
    assert!(f[0] < f[1] && f[1] < f[2], "{f:?}");
    let mut shards = Vec::new();
    for k in 1..=4 {
        let s = path(&format!("g{k}.csv"));
        let mut args = grid.to_vec();
        let shard = format!("{k}/4");
        args.extend(["--shard", &shard, "--out", &s]);
        run(&args);
        shards.push(s);
    }
    merge_into(&shards, "grid.csv");
    assert_eq!(read("grid.csv"), whole.as_bytes());
    // The same points from a file (bare and dotted names, a comment, spaces).
    let rows: Vec<String> = (0..6)
        .map(|k| {
            format!(
                "{}, {}",
                t.column("link.h").unwrap()[k],
                t.column("link.G").unwrap()[k]
            )
        })
        .collect();
    std::fs::write(
        path("p.csv"),
        format!("# h × G\nh, link.G\n{}\n", rows.join("\n")),
    )
    .unwrap();
    assert_eq!(
        run(&["sweep", "--points", &path("p.csv"), "--metric", "freq1"]),
        whole
    );
    // A simulated metric, over a file, sharded in two.
    std::fs::write(path("q.csv"), "h,G\n0.002,1e10\n0.003,2e10\n0.002,3e10\n").unwrap();
    let sim = [
        "sweep",
        "--points",
        &path("q.csv"),
        "--set",
        "solver.samples=21",
        "--set",
        "solver.rtol=1e-5",
    ];
    let single = run(&sim);
    assert_eq!(Table::from_csv(&single).unwrap().rows(), 3);
    let mut shards = Vec::new();
    for k in 1..=2 {
        let s = path(&format!("q{k}.csv"));
        let mut args = sim.to_vec();
        let shard = format!("{k}/2");
        args.extend(["--shard", &shard, "--out", &s]);
        run(&args);
        shards.push(s);
    }
    merge_into(&shards, "q-merged.csv");
    assert_eq!(read("q-merged.csv"), single.as_bytes());
    // Bad files and grids. miette wraps long lines with `│`: join them.
    let fails = |args: &[&str], expected: &str| {
        let (ok, _, err) = flexdyn(args);
        assert!(!ok, "{args:?} should fail");
        let words: Vec<&str> = err.split_whitespace().filter(|w| *w != "│").collect();
        let err = words.join(" ");
        assert!(
            err.contains(expected),
            "{args:?}: `{expected}` not in {err}"
        );
    };
    std::fs::write(path("bad.csv"), "h,Gg\n0.002,1e10\n").unwrap();
    fails(
        &["sweep", "--points", &path("bad.csv")],
        "line 1: unknown configuration key `Gg` — did you mean `G`?",
    );
    std::fs::write(path("bad.csv"), "h,G\n0.002,1e10\n0.003,-1\n").unwrap();
    fails(
        &["sweep", "--points", &path("bad.csv")],
        "line 3, column 2 (`G`): `link.G` = -1 Pa is out of range",
    );
    fails(
        &["sweep", "--param", "h=0.002:0.003", "--metric", "freq1"],
        "FROM:TO:STEPS",
    );
    fails(
        &[
            "sweep",
            "h",
            "0.002",
            "0.003",
            "2",
            "--param",
            "G=1e10:2e10:2",
        ],
        "cannot be used with",
    );
}
