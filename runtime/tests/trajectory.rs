//! The paper's trajectory (5.4) and the drive built on it.

use flexdyn_runtime::Prescription;
use flexdyn_runtime::kinematics::{KinematicsError, PlatformMotion, Pose, StageGeometry};
use flexdyn_runtime::trajectory::{
    Channel, Drive, DriveError, Hold, Paper54, Trajectory, TrajectoryError,
};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Rates and accelerations of (5.4) against fourth-order central differences, inside (0, t_f).
#[test]
fn derivatives_match_finite_differences() {
    let traj = Paper54 {
        y_f: -0.3e-3,
        ..Paper54::default()
    };
    let h = 1e-3 * traj.t_f;
    let d4 = |f: &dyn Fn(f64) -> f64, t: f64| {
        (f(t - 2.0 * h) - 8.0 * f(t - h) + 8.0 * f(t + h) - f(t + 2.0 * h)) / (12.0 * h)
    };
    let rate_scale = 2.0 * traj.x_f.abs().max(traj.y_f.abs()) / traj.t_f;
    let accel_scale = rate_scale * std::f64::consts::PI / traj.t_f;
    for k in 1..50 {
        let t = traj.t_f * k as f64 / 50.0;
        let m = traj.motion(t);
        let x = |t| traj.motion(t).pose.x;
        let y = |t| traj.motion(t).pose.y;
        let xd = |t| traj.motion(t).rate.x;
        let yd = |t| traj.motion(t).rate.y;
        assert!(
            close(d4(&x, t), m.rate.x, 1e-9 * rate_scale),
            "ẋ at t = {t}"
        );
        assert!(
            close(d4(&y, t), m.rate.y, 1e-9 * rate_scale),
            "ẏ at t = {t}"
        );
        assert!(
            close(d4(&xd, t), m.accel.x, 1e-9 * accel_scale),
            "ẍ at t = {t}"
        );
        assert!(
            close(d4(&yd, t), m.accel.y, 1e-9 * accel_scale),
            "ÿ at t = {t}"
        );
        assert!(m.pose.theta == 0.0 && m.rate.theta == 0.0 && m.accel.theta == 0.0);
    }
}

/// Start pose (C1, C2) at rest, end pose (C1 + x_f, C2 + y_f) at rest, the midpoint at
/// peak speed 2x_f/t_f, and the hold on either side.
#[test]
fn start_end_and_hold() {
    let traj = Paper54::default();
    let start = traj.motion(0.0);
    assert_eq!(start.pose, Pose::new(0.039, 0.041, 0.0));
    assert_eq!(start.rate, Pose::default());
    assert_eq!(start.accel.x, 0.0);
    let end = traj.motion(traj.t_f);
    let tol = 2e-17; // a few ulps of 0.04 m
    assert!(close(end.pose.x, 0.039 + 0.2e-3, tol), "{:?}", end.pose);
    assert!(close(end.pose.y, 0.041 + 0.2e-3, tol));
    // Rate and acceleration vanish at t_f up to the rounding of sin(2π) and 1 − cos(2π).
    assert!(
        end.rate.x.abs() < 1e-12 && end.accel.x.abs() < 1e-9,
        "{end:?}"
    );
    let mid = traj.motion(0.5 * traj.t_f);
    assert!(close(mid.rate.x, 2.0 * 0.2e-3 / traj.t_f, 1e-12));
    assert!(close(mid.pose.x, 0.039 + 0.1e-3, 1e-17));
    for t in [1.0000001e-3, 2e-3, 1.0] {
        assert_eq!(
            traj.motion(t),
            PlatformMotion::at_rest(traj.end()),
            "hold at t = {t}"
        );
    }
    assert_eq!(traj.motion(-1.0), PlatformMotion::at_rest(traj.start()));
    assert_eq!(traj.start(), start.pose);
}

/// Holding after t_f is continuous in pose, rate and acceleration.
#[test]
fn hold_is_smooth_to_second_order() {
    let traj = Paper54::default();
    let eps = 1e-9 * traj.t_f;
    let before = traj.motion(traj.t_f - eps);
    let after = traj.motion(traj.t_f + eps);
    let speed = 0.2e-3 / traj.t_f;
    assert!(close(before.pose.x, after.pose.x, 1e-15));
    assert!(close(before.rate.x, after.rate.x, 1e-12 * speed));
    assert!(close(
        before.accel.x,
        after.accel.x,
        1e-6 * speed / traj.t_f
    ));
}

#[test]
fn invalid_parameters_are_named() {
    let check = |traj: Paper54, name: &str| match traj.validate() {
        Err(TrajectoryError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
        other => panic!("expected {name} rejected, got {other:?}"),
    };
    check(
        Paper54 {
            t_f: 0.0,
            ..Paper54::default()
        },
        "t_f",
    );
    check(
        Paper54 {
            t_f: -1.0,
            ..Paper54::default()
        },
        "t_f",
    );
    check(
        Paper54 {
            x_f: f64::NAN,
            ..Paper54::default()
        },
        "x_f",
    );
    check(
        Paper54 {
            c2: f64::INFINITY,
            ..Paper54::default()
        },
        "C2",
    );
    let err = Drive::new(
        Paper54 {
            t_f: 0.0,
            ..Paper54::default()
        },
        StageGeometry::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("t_f"), "{err}");
}

/// The drive starts with u = β = 0 and its per-chain values agree with solving the
/// kinematics directly; `prescribed` lays them out in the order asked for.
#[test]
fn drive_and_prescribed_order() {
    let drive = Drive::new(Paper54::default(), StageGeometry::default()).unwrap();
    let s0 = drive.at(0.0).unwrap();
    for c in &s0.chains {
        assert!(c.u.abs() < 1e-16 && c.beta == 0.0);
    }
    let t = 0.37e-3;
    let s = drive.at(t).unwrap();
    let direct = drive
        .kinematics()
        .solve(&drive.trajectory().motion(t))
        .unwrap();
    assert_eq!(s.chains, direct);
    assert_eq!(s.platform, Paper54::default().motion(t));
    use Channel::{Beta, U};
    let order = [U(1), U(2), U(3), Beta(1), Beta(2), Beta(3)];
    let p = s.prescribed(&order).unwrap();
    for i in 0..3 {
        assert_eq!(p.value[i], s.chains[i].u);
        assert_eq!(p.rate[i], s.chains[i].u_dot);
        assert_eq!(p.accel[i], s.chains[i].u_ddot);
        assert_eq!(p.value[3 + i], s.chains[i].beta);
        assert_eq!(p.rate[3 + i], s.chains[i].beta_dot);
        assert_eq!(p.accel[3 + i], s.chains[i].beta_ddot);
    }
    // Interleaved order, and the same through a Prescription.
    let order2 = [Beta(2), U(2)];
    let q = drive.prescription(order2).unwrap().at(t);
    assert_eq!(q.value[0], s.chains[1].beta);
    assert_eq!(q.accel[1], s.chains[1].u_ddot);
    // After t_f every chain holds its final state at rest.
    let (end, held) = (drive.at(1e-3).unwrap(), drive.at(5e-3).unwrap());
    for (e, h) in end.chains.iter().zip(&held.chains) {
        assert!((e.u - h.u).abs() < 1e-18 && (e.beta - h.beta).abs() < 1e-15);
        assert!(h.u_dot == 0.0 && h.beta_dot == 0.0 && h.u_ddot == 0.0 && h.beta_ddot == 0.0);
        assert!(e.u_dot.abs() < 1e-12 && e.beta_ddot.abs() < 1e-6, "{e:?}");
    }
    // Something actually moves: chain 1's leg turns and stretches.
    assert!(s.chains[0].beta.abs() > 1e-4 && s.chains[0].u.abs() > 1e-6);
}

#[test]
fn drive_errors_are_typed() {
    let g = StageGeometry::default();
    let drive = Drive::new(Paper54::default(), g).unwrap();
    assert!(matches!(
        drive.at(f64::NAN),
        Err(DriveError::NonFiniteTime { .. })
    ));
    assert!(matches!(
        drive.at(0.0).unwrap().prescribed(&[Channel::U(0)]),
        Err(DriveError::NoSuchChain { slot: 0, chain: 0 })
    ));
    assert!(matches!(
        drive.prescribed_at(0.0, &[Channel::U(1), Channel::Beta(4)]),
        Err(DriveError::NoSuchChain { slot: 1, chain: 4 })
    ));
    // A held pose with platform joint 1 on base joint 1 cannot start a drive.
    let a1 = g.base_joints()[0];
    let singular = Pose::new(a1.x, a1.y - g.platform_radius(), 0.0);
    assert!(matches!(
        Drive::new(Hold(singular), g),
        Err(DriveError::Start(KinematicsError::DegenerateLeg {
            chain: 1,
            ..
        }))
    ));
    // A failing time gives NaN through a Prescription, which solvers reject as non-finite.
    let pr = drive.prescription([Channel::U(1)]).unwrap();
    let p = pr.at(f64::INFINITY);
    assert!(p.value[0].is_nan() && p.rate[0].is_nan() && p.accel[0].is_nan());
    assert!(matches!(
        pr.try_at(f64::INFINITY),
        Err(DriveError::NonFiniteTime { .. })
    ));
    assert!(matches!(
        drive.prescription([Channel::Beta(4)]),
        Err(DriveError::NoSuchChain { slot: 0, chain: 4 })
    ));
    // A name the drive has no source for is named, with the names it knows.
    let e = drive.prescription_named(&["u_1", "zp"]).unwrap_err();
    assert!(matches!(&e, DriveError::UnknownName { slot: 1, name } if name == "zp"));
    assert!(e.to_string().contains("xp, yp, thp"), "{e}");
}

#[test]
fn prescribed_names_map_to_channels() {
    use Channel::{Beta, Theta, U, X, Y};
    for (name, c) in [
        ("u_1", Some(U(1))),
        ("u_3", Some(U(3))),
        ("beta_2", Some(Beta(2))),
        ("xp", Some(X)),
        ("yp", Some(Y)),
        ("thp", Some(Theta)),
        ("u_4", None),
        ("u_0", None),
        ("beta", None),
        ("zp", None),
    ] {
        assert_eq!(Channel::from_name(name), c, "{name}");
    }
    // By name, every slot reads the drive's own state at that time, platform included.
    let drive = Drive::new(Paper54::default(), StageGeometry::default()).unwrap();
    let names = [
        "thp", "beta_3", "u_2", "xp", "yp", "u_1", "beta_1", "u_3", "beta_2",
    ];
    let pr = drive.prescription_named(&names).unwrap();
    let t = 0.61e-3;
    let s = drive.at(t).unwrap();
    let (m, c) = (&s.platform, &s.chains);
    let expect = [
        (m.pose.theta, m.rate.theta, m.accel.theta),
        (c[2].beta, c[2].beta_dot, c[2].beta_ddot),
        (c[1].u, c[1].u_dot, c[1].u_ddot),
        (m.pose.x, m.rate.x, m.accel.x),
        (m.pose.y, m.rate.y, m.accel.y),
        (c[0].u, c[0].u_dot, c[0].u_ddot),
        (c[0].beta, c[0].beta_dot, c[0].beta_ddot),
        (c[2].u, c[2].u_dot, c[2].u_ddot),
        (c[1].beta, c[1].beta_dot, c[1].beta_ddot),
    ];
    let p = pr.at(t);
    assert_eq!(pr.try_at(t).unwrap(), p);
    for (k, &(v, r, a)) in expect.iter().enumerate() {
        assert_eq!((p.value[k], p.rate[k], p.accel[k]), (v, r, a), "slot {k}");
    }
    // A model that reads no β value gets NaN there and everything else unchanged; one that
    // reads a β value gets it.
    let mut used = flexdyn_runtime::PrescribedUse::<9>::ALL;
    for k in [1, 6, 8] {
        used.value[k] = false;
    }
    let q = pr.at_used(t, &used);
    for k in 0..9 {
        if [1, 6, 8].contains(&k) {
            assert!(q.value[k].is_nan(), "slot {k}");
        } else {
            assert_eq!(q.value[k], p.value[k], "slot {k}");
        }
        assert_eq!((q.rate[k], q.accel[k]), (p.rate[k], p.accel[k]), "slot {k}");
    }
    used.value[6] = true;
    assert_eq!(pr.at_used(t, &used), p);
}
