//! Inverse kinematics of the 3-RPR stage: analytic derivatives against central finite
//! differences, loop closure, and the paper's (5.2)/(5.3) against the analytic rates.

use flexdyn_runtime::kinematics::{
    ChainState, InverseKinematics, KinematicsError, PlatformMotion, Pose, StageGeometry,
    fixed_orientation_rates,
};
use flexdyn_runtime::nalgebra::Vector2;
use flexdyn_runtime::trajectory::{Paper54, Trajectory};

/// A test trajectory that moves in x, y and θ at once, with its exact derivatives.
struct Wobble {
    home: Pose,
}

impl Trajectory for Wobble {
    fn motion(&self, t: f64) -> PlatformMotion {
        // x = x0 + a sin(ωt), y = y0 + b cos(ω2 t) − b, θ = c sin(ω3 t) + d t²
        let (a, w) = (1.5e-3, 3.0);
        let (b, w2) = (-2.0e-3, 1.7);
        let (c, w3, d) = (0.05, 2.3, 0.01);
        PlatformMotion {
            pose: Pose::new(
                self.home.x + a * (w * t).sin(),
                self.home.y + b * (w2 * t).cos() - b,
                c * (w3 * t).sin() + d * t * t,
            ),
            rate: Pose::new(
                a * w * (w * t).cos(),
                -b * w2 * (w2 * t).sin(),
                c * w3 * (w3 * t).cos() + 2.0 * d * t,
            ),
            accel: Pose::new(
                -a * w * w * (w * t).sin(),
                -b * w2 * w2 * (w2 * t).cos(),
                -c * w3 * w3 * (w3 * t).sin() + 2.0 * d,
            ),
        }
    }
}

fn solve(ik: &InverseKinematics, traj: &impl Trajectory, t: f64) -> [ChainState; 3] {
    ik.solve(&traj.motion(t)).expect("regular pose")
}

/// Fourth-order central differences of the values give the rates, of the analytic rates the
/// accelerations, and the plain second difference of the values agrees too; errors are
/// relative to the largest magnitude of that quantity along the trajectory.
fn check_derivatives(traj: &impl Trajectory, ik: &InverseKinematics, t_end: f64, h: f64) {
    type Get = fn(&ChainState) -> f64;
    let quantities: [(&str, Get, Get, Get); 2] = [
        ("u", |c| c.u, |c| c.u_dot, |c| c.u_ddot),
        ("β", |c| c.beta, |c| c.beta_dot, |c| c.beta_ddot),
    ];
    let samples: Vec<f64> = (0..=40).map(|k| t_end * k as f64 / 40.0).collect();
    for (name, value, rate, accel) in quantities {
        for chain in 0..3 {
            let mut worst = [0.0f64; 3];
            let mut scale = [0.0f64; 2];
            for &t in &samples {
                let (m2, m, c, p, p2) = (
                    solve(ik, traj, t - 2.0 * h)[chain],
                    solve(ik, traj, t - h)[chain],
                    solve(ik, traj, t)[chain],
                    solve(ik, traj, t + h)[chain],
                    solve(ik, traj, t + 2.0 * h)[chain],
                );
                let d4 = |f: Get| (f(&m2) - 8.0 * f(&m) + 8.0 * f(&p) - f(&p2)) / (12.0 * h);
                let fd_rate = d4(value);
                let fd_accel = d4(rate);
                let fd2_accel = (value(&p) - 2.0 * value(&c) + value(&m)) / (h * h);
                worst[0] = worst[0].max((fd_rate - rate(&c)).abs());
                worst[1] = worst[1].max((fd_accel - accel(&c)).abs());
                worst[2] = worst[2].max((fd2_accel - accel(&c)).abs());
                scale[0] = scale[0].max(rate(&c).abs());
                scale[1] = scale[1].max(accel(&c).abs());
            }
            let rel = [
                worst[0] / scale[0],
                worst[1] / scale[1],
                worst[2] / scale[1],
            ];
            println!(
                "chain {} {name}: rate {:.1e}, accel {:.1e}, accel by 2nd difference {:.1e}",
                chain + 1,
                rel[0],
                rel[1],
                rel[2]
            );
            assert!(
                rel[0] < 1e-9,
                "chain {}: {name} rate off by {:e}",
                chain + 1,
                rel[0]
            );
            assert!(
                rel[1] < 1e-9,
                "chain {}: {name} accel off by {:e}",
                chain + 1,
                rel[1]
            );
            // The second difference of the values loses digits to cancellation: 1e-5.
            assert!(
                rel[2] < 1e-5,
                "chain {}: {name} accel (2nd diff) off by {:e}",
                chain + 1,
                rel[2]
            );
        }
    }
}

#[test]
fn derivatives_match_finite_differences_with_rotation() {
    let g = StageGeometry::default();
    let traj = Wobble { home: g.home() };
    let ik = InverseKinematics::new(g, traj.start()).unwrap();
    check_derivatives(&traj, &ik, 3.0, 1e-4);
}

#[test]
fn derivatives_match_finite_differences_on_paper_trajectory() {
    let traj = Paper54::default();
    let ik = InverseKinematics::new(StageGeometry::default(), traj.start()).unwrap();
    // Sample strictly inside (0, t_f) so that no stencil crosses the hold at the ends.
    let h = 1e-6;
    let shifted = Shift {
        inner: traj,
        dt: 3.0 * h,
    };
    check_derivatives(&shifted, &ik, traj.t_f - 6.0 * h, h);
}

struct Shift<T> {
    inner: T,
    dt: f64,
}

impl<T: Trajectory> Trajectory for Shift<T> {
    fn motion(&self, t: f64) -> PlatformMotion {
        self.inner.motion(t + self.dt)
    }
}

/// A_i + (u_i + l1 + L + l2)·e_i = P_i, and e_i = (cos(α_i+β_i), sin(α_i+β_i)).
#[test]
fn loop_closure() {
    let g = StageGeometry::default();
    let traj = Wobble { home: g.home() };
    let ik = InverseKinematics::new(g, traj.start()).unwrap();
    for k in 0..=30 {
        let motion = traj.motion(0.1 * k as f64);
        let chains = ik.solve(&motion).unwrap();
        let base = g.base_joints();
        let platform = g.platform_joints(&motion.pose);
        for i in 0..3 {
            let c = &chains[i];
            let closed = base[i] + (c.u + g.rest_length()) * c.direction;
            let gap = (closed - platform[i]).norm();
            assert!(gap < 1e-15, "chain {}: loop closure gap {gap:e} m", i + 1);
            let phi = c.alpha + c.beta;
            let e = Vector2::new(phi.cos(), phi.sin());
            assert!((e - c.direction).norm() < 1e-15);
            assert!((c.leg_length - (c.u + g.rest_length())).abs() < 1e-16);
        }
    }
}

/// At the home pose every leg is at rest length, points at the centre, and α_i = θ_i + π.
#[test]
fn home_pose() {
    let g = StageGeometry::default();
    let ik = InverseKinematics::new(g, g.home()).unwrap();
    let chains = ik.solve(&PlatformMotion::at_rest(g.home())).unwrap();
    let expected_alpha = [270.0f64, 30.0, 150.0];
    for i in 0..3 {
        let c = &chains[i];
        assert!(c.u.abs() < 1e-16 && c.beta == 0.0, "chain {}: {c:?}", i + 1);
        let diff = (c.alpha.to_degrees() - expected_alpha[i]).rem_euclid(360.0);
        assert!(
            diff.min(360.0 - diff) < 1e-12,
            "α_{} = {}°",
            i + 1,
            c.alpha.to_degrees()
        );
        assert!(c.u_dot == 0.0 && c.beta_dot == 0.0 && c.u_ddot == 0.0 && c.beta_ddot == 0.0);
    }
    assert!((g.platform_radius() - 0.01551).abs() < 1e-15);
}

/// For θ = const the paper's (5.2) and the corrected (5.3) equal the analytic rates; the
/// printed (5.3), with −(u + L + l1) as denominator, has the opposite sign.
#[test]
fn paper_5_2_and_5_3() {
    let g = StageGeometry::default();
    let traj = Paper54::default();
    let ik = InverseKinematics::new(g, traj.start()).unwrap();
    let mut worst_ratio = [f64::INFINITY, f64::NEG_INFINITY];
    for k in 1..10 {
        let t = traj.t_f * k as f64 / 10.0;
        let m = traj.motion(t);
        let chains = ik.solve(&m).unwrap();
        for (i, c) in chains.iter().enumerate() {
            let phi = c.alpha + c.beta;
            let (u_dot, beta_dot) = fixed_orientation_rates(phi, c.leg_length, m.rate.x, m.rate.y);
            let speed = m.rate.x.hypot(m.rate.y);
            assert!(
                (u_dot - c.u_dot).abs() <= 1e-14 * speed,
                "chain {}: (5.2)",
                i + 1
            );
            assert!(
                (beta_dot - c.beta_dot).abs() <= 1e-14 * speed / c.leg_length,
                "chain {}: corrected (5.3)",
                i + 1
            );
            // The printed (5.3).
            let printed =
                (-phi.sin() * m.rate.x + phi.cos() * m.rate.y) / (-(c.u + g.link_length + g.l1));
            // Finite differences are the independent truth for the sign.
            let h = 1e-8;
            let fd = (ik.solve(&traj.motion(t + h)).unwrap()[i].beta
                - ik.solve(&traj.motion(t - h)).unwrap()[i].beta)
                / (2.0 * h);
            assert!(
                fd.abs() > 1e-3,
                "chain {}: β̇ too small to judge a sign",
                i + 1
            );
            assert!(
                printed * fd < 0.0,
                "printed (5.3) should have the wrong sign"
            );
            // And the wrong size: it lacks l2, so it is −(u + l1 + L + l2)/(u + l1 + L)
            // times the true rate (−1.103 at the default geometry).
            let ratio = printed / fd;
            let expected = -c.leg_length / (c.u + g.link_length + g.l1);
            assert!((ratio - expected).abs() < 1e-6, "{ratio} vs {expected}");
            worst_ratio = [worst_ratio[0].min(ratio), worst_ratio[1].max(ratio)];
            assert!(beta_dot * fd > 0.0 && ((beta_dot - fd) / fd).abs() < 1e-6);
        }
    }
    println!(
        "printed (5.3) / finite-difference β̇ over trajectory (5.4): {:.4} to {:.4}",
        worst_ratio[0], worst_ratio[1]
    );
}

#[test]
fn singular_and_non_finite_inputs_are_typed_errors() {
    let g = StageGeometry::default();
    let ik = InverseKinematics::new(g, g.home()).unwrap();
    // A pose that puts platform joint 1 on base joint 1: P_1 = A_1.
    let a1 = g.base_joints()[0];
    let pose = Pose::new(a1.x, a1.y - g.platform_radius(), 0.0);
    match ik.solve(&PlatformMotion::at_rest(pose)) {
        Err(KinematicsError::DegenerateLeg {
            chain: 1, length, ..
        }) => assert!(length < 1e-15),
        other => panic!("expected a degenerate leg 1, got {other:?}"),
    }
    assert!(matches!(
        InverseKinematics::new(g, pose),
        Err(KinematicsError::DegenerateLeg { chain: 1, .. })
    ));
    let mut m = PlatformMotion::at_rest(g.home());
    m.rate.y = f64::NAN;
    let err = ik.solve(&m).unwrap_err();
    assert!(
        matches!(
            err,
            KinematicsError::NonFinite {
                what: "platform rate ẏ_p",
                ..
            }
        ),
        "{err}"
    );
    m = PlatformMotion::at_rest(g.home());
    m.accel.theta = f64::INFINITY;
    assert!(matches!(
        ik.solve(&m),
        Err(KinematicsError::NonFinite { .. })
    ));
}

#[test]
fn invalid_geometry_is_named() {
    let check = |edit: fn(&mut StageGeometry), name: &str| {
        let mut g = StageGeometry::default();
        edit(&mut g);
        match InverseKinematics::new(g, Pose::default()) {
            Err(KinematicsError::InvalidGeometry { name: n, .. }) => assert_eq!(n, name),
            other => panic!("expected {name} to be rejected, got {other:?}"),
        }
    };
    check(|g| g.base_radius = -1.0, "base_radius");
    check(|g| g.base_radius = 0.05, "base_radius"); // r_p < 0
    check(|g| g.link_length = 0.0, "link_length");
    check(|g| g.l1 = -1e-3, "l1");
    check(|g| g.l2 = f64::NAN, "l2");
    check(|g| g.base_center[1] = f64::INFINITY, "base_center[1] (C2)");
    check(|g| g.joint_angles[2] = f64::NAN, "joint_angles[2]");
}

proptest::proptest! {
    /// Anywhere in a ±2 mm, ±0.1 rad neighbourhood of home, with any rates: loop closure
    /// holds and, for θ̇ = 0, (5.2) and the corrected (5.3) give the analytic rates.
    #[test]
    fn random_poses(
        dx in -2e-3f64..2e-3, dy in -2e-3f64..2e-3, th in -0.1f64..0.1,
        vx in -1.0f64..1.0, vy in -1.0f64..1.0,
    ) {
        let g = StageGeometry::default();
        let ik = InverseKinematics::new(g, g.home()).unwrap();
        let pose = Pose::new(g.home().x + dx, g.home().y + dy, th);
        let m = PlatformMotion { pose, rate: Pose::new(vx, vy, 0.0), accel: Pose::default() };
        let chains = ik.solve(&m).unwrap();
        let (base, platform) = (g.base_joints(), g.platform_joints(&pose));
        for i in 0..3 {
            let c = &chains[i];
            let gap = (base[i] + (c.u + g.rest_length()) * c.direction - platform[i]).norm();
            proptest::prop_assert!(gap < 1e-15, "gap {gap:e}");
            let (u_dot, beta_dot) =
                fixed_orientation_rates(c.alpha + c.beta, c.leg_length, vx, vy);
            let speed = vx.hypot(vy);
            proptest::prop_assert!((u_dot - c.u_dot).abs() <= 1e-14 * speed);
            proptest::prop_assert!((beta_dot - c.beta_dot).abs() <= 1e-14 * speed / c.leg_length);
        }
    }
}
