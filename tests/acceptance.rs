//! Runtime acceptance checks on the paper scenarios (issue "Runtime").
//!
//! Claims:
//! - free platform, school of two: total linear momentum error <= 1e-9 and lateral wheel
//!   velocity <= 1e-9;
//! - spring release: relative energy drift <= 1e-8, final forward speed within 1e-3 of
//!   `|alpha0| sqrt(k / (m_h + m_t))`;
//! - a front-to-back symmetric robot driven from rest does not roll: `sin(alpha) p` stays 0 and
//!   it is back at its start after every full cycle, to 1e-9;
//! - the same scenario file gives byte-identical `trajectory.csv` twice;
//! - bad scenario files are rejected with the file and the cause;
//! - heading by speed (our law) on the circle and the undulation: RMS and max heading error
//!   after the transient below 1e-6 rad (bound derived at the test), the joint held at its
//!   angle to 1e-6;
//! - waypoints with `advance = "reach"` (pursuit law): every target is reached, in order, and the
//!   trajectory itself (not only the supervisor) comes within the radius of each target after
//!   the previous one was reached, with the joint angle held on its side of 0.

use shoal::dynamics::driver::{run, RunOptions, RunResult};
use shoal::dynamics::integrator::Tolerances;
use shoal::dynamics::system::{Platform, System, PLATFORM_DOF};
use shoal::generated::two_link as tl;
use shoal::output::trajectory_csv;
use shoal::scenario::shorthand::{Joint, Link};

mod common;
use common::two_link;
use shoal::scenario::Scenario;
use std::f64::consts::PI;
use std::path::Path;

fn run_file(name: &str) -> (shoal::scenario::Setup, RunResult) {
    let path = format!("scenarios/paper/{name}.toml");
    let sc = Scenario::load(Path::new(&path)).expect("scenario parses");
    let setup = sc.setup(&path).expect("scenario is valid");
    let res = run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .expect("run");
    (setup, res)
}

#[test]
fn school_of_two_conserves_momentum_and_constraints() {
    let (_, res) = run_file("school_of_two");
    let d = &res.diagnostics;
    let m = d
        .max_momentum_error
        .expect("free platform reports momentum");
    assert!(m <= 1e-9, "momentum error {m:e}");
    assert!(
        d.max_constraint_residual <= 1e-9,
        "residual {:e}",
        d.max_constraint_residual
    );
    // the platform does move: it is pushed backwards while the robots advance
    let last = res.samples.last().unwrap();
    assert!(last.y[0] < -1.0, "platform X = {}", last.y[0]);
    assert!(last.y[PLATFORM_DOF] > 1.0);
}

#[test]
fn spring_release_conserves_energy_and_reaches_v_inf() {
    let (setup, res) = run_file("spring_release");
    let drift = res
        .diagnostics
        .max_energy_drift_rel
        .expect("passive run reports energy");
    assert!(drift <= 1e-8, "energy drift {drift:e}");
    let r = &setup.system.robots[0];
    let (stiffness, alpha0) = (r.param("k").unwrap(), r.initial[3]);
    let v_inf =
        alpha0.abs() * (stiffness / (r.param("m_h").unwrap() + r.param("m_t").unwrap())).sqrt();
    let v = res.samples.last().unwrap().y[PLATFORM_DOF + 5];
    assert!((v - v_inf).abs() <= 1e-3, "final speed {v} vs {v_inf}");
    assert!(res.diagnostics.max_constraint_residual <= 1e-9);
}

#[test]
fn symmetric_robot_scissors_without_rolling() {
    let link = Link {
        mass: 1.5,
        length: 1.2,
        inertia: 0.3,
    };
    let robot = two_link(
        [0.4, -0.2],
        0.7,
        link,
        link,
        Joint::Prescribed {
            amplitude: PI / 4.0,
            frequency: 1.0,
            phase: 0.0,
        },
    )
    .unwrap();
    let sys = System::new(Platform::Fixed, vec![robot]);
    let period = 2.0 * PI;
    let opts = RunOptions {
        duration: 8.0 * period,
        output_interval: period / 16.0,
        method: shoal::dynamics::integrator::Method::default_for(1e-12),
        tol: Tolerances {
            rtol: 1e-12,
            atol: 1e-14,
            ..Tolerances::default()
        },
        transient: 0.0,
        budget: Default::default(),
        control_period: None,
    };
    let res = run(&sys, None, &opts, |_| {}).unwrap();
    let p = &tl::Params::from_slice(sys.params(0));
    let y0 = &res.samples[0].y;
    for (k, s) in res.samples.iter().enumerate() {
        let st = sys.robot_state(s.t, &s.y, 0);
        let (x, y, theta, alpha) = (st.q()[0], st.q()[1], st.q()[2], st.q()[3]);
        let qd = sys.robot_qdot(s.t, &s.y, 0);
        let mom = tl::paper_momentum(
            p,
            &tl::PaperMomentumIn {
                x,
                y,
                theta,
                alpha,
                xdot: qd[0],
                ydot: qd[1],
                thetadot: qd[2],
                alphadot: qd[3],
            },
        )
        .p;
        let sp = if alpha.sin().abs() > 1e-6 {
            alpha.sin() * mom
        } else {
            0.0
        };
        assert!(sp.abs() <= 1e-9, "t={}: sin(alpha) p = {sp:e}", s.t);
        if k % 16 == 0 {
            for j in 0..3 {
                let e = (s.y[PLATFORM_DOF + j] - y0[PLATFORM_DOF + j]).abs();
                assert!(
                    e <= 1e-9,
                    "t={}: pose entry {j} is {e:e} from the start",
                    s.t
                );
            }
        }
    }
}

#[test]
fn same_file_gives_identical_csv() {
    let (_, a) = run_file("school_of_two");
    let (_, b) = run_file("school_of_two");
    assert_eq!(trajectory_csv(&a), trajectory_csv(&b));
    let (_, a) = run_file("circle");
    let (_, b) = run_file("circle");
    assert_eq!(trajectory_csv(&a), trajectory_csv(&b));
}

#[test]
fn csv_columns_are_the_contract() {
    let (_, res) = run_file("circle");
    let csv = trajectory_csv(&res);
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "t,platform_x,platform_y,platform_vx,platform_vy,r0_x,r0_y,r0_theta,r0_alpha,r0_alphadot,r0_v,u_x,u_y,theta_des"
    );
    let s = shoal::output::summary("circle", &res, &[], &[]);
    for k in [
        "max_momentum_error",
        "max_energy_drift_rel",
        "max_constraint_residual",
        "heading_rms_error",
        "waypoints_reached",
    ] {
        assert!(s["diagnostics"].get(k).is_some(), "summary lacks {k}");
    }
    for k in ["steps", "rejected_steps", "rhs_evaluations", "wall_seconds"] {
        assert!(s["stats"].get(k).is_some(), "summary lacks {k}");
    }
    assert_eq!(s["final"]["t"].as_f64(), Some(40.0));
}

#[test]
fn bad_scenarios_are_rejected_with_cause() {
    let good = std::fs::read_to_string("scenarios/paper/circle.toml").unwrap();
    let unknown = good.replace("d1 = 4.0", "d1 = 4.0\ngain = 2.0");
    let e = Scenario::parse("x.toml", &unknown).unwrap_err().to_string();
    assert!(
        e.starts_with("x.toml:") && e.contains("unknown field `gain`"),
        "{e}"
    );
    let bad_kind = good.replace("kind = \"driven\"", "kind = \"floating\"");
    let e = Scenario::parse("x.toml", &bad_kind)
        .unwrap_err()
        .to_string();
    assert!(e.contains("floating"), "{e}");
    let no_ctrl = good.replace("kind = \"heading\"", "kind = \"pid\"");
    let sc = Scenario::parse("x.toml", &no_ctrl).unwrap();
    let e = sc.setup("x.toml").unwrap_err().to_string();
    assert!(e.contains("pid"), "{e}");
}

/// Circle with the task-priority law: the joint task keeps |c|^2 above epsilon, so the heading
/// error obeys e'' + d1 e' + d2 e = 0 exactly; with d1 = d2 = 4 (double pole at -2) it is below
/// (|e0| + (|e0'| + 2|e0|) t) exp(-2t) ~ 1e-11 after the 15 s transient. We assert <= 1e-6.
#[test]
fn task_priority_circle_tracks_heading() {
    let (_, res) = run_file("circle_task_priority");
    let rms = res.diagnostics.heading_rms_error.unwrap();
    let max = res.diagnostics.heading_max_error.unwrap();
    assert!(rms <= 1e-6 && max <= 1e-6, "rms {rms:e}, max {max:e}");
    assert!(res.diagnostics.max_platform_speed < 50.0);
}

/// The paper's law, reproduced: on the circle it loses authority as alpha crosses 0 (the
/// first-principles check in the issue found RMS near 0.7 rad); we pin that behaviour.
#[test]
fn paper_law_circle_loses_authority() {
    let (_, res) = run_file("circle");
    let rms = res.diagnostics.heading_rms_error.unwrap();
    assert!(rms > 0.1 && rms < 2.0, "rms {rms}");
}

/// `advance = "reach"` with the pursuit law: the supervisor records every target in order, and
/// the sampled trajectory confirms it independently: after target k-1 was reached, the tail
/// wheel comes within the radius (plus one output interval of travel) of target k. The joint
/// never crosses 0, where the platform loses its hold on it.
#[test]
fn waypoints_reach_every_target_in_order() {
    let (setup, res) = run_file("waypoints_reach");
    let ctrl = setup.controller.as_ref().expect("controlled").heading();
    let shoal::control::Target::Waypoints { points, radius, .. } = &ctrl.target else {
        panic!("waypoints target expected");
    };
    let times: Vec<f64> = res
        .diagnostics
        .waypoints_reached
        .clone()
        .expect("waypoint run")
        .into_iter()
        .map(|t| t.expect("every target is reached"))
        .collect();
    assert_eq!(times.len(), points.len());
    assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
    let o = PLATFORM_DOF;
    let mut since = 0.0;
    for (k, p) in points.iter().enumerate() {
        let closest = res
            .samples
            .iter()
            .filter(|s| s.t >= since)
            .map(|s| (s.y[o] - p[0]).hypot(s.y[o + 1] - p[1]))
            .fold(f64::MAX, f64::min);
        assert!(
            closest <= radius + 0.1,
            "target {k} at {p:?}: closest approach {closest} m"
        );
        since = times[k];
    }
    let amin = res
        .samples
        .iter()
        .filter(|s| s.t > 1.0)
        .map(|s| s.y[o + 3])
        .fold(f64::MAX, f64::min);
    assert!(amin > 0.0, "alpha crossed 0: min {amin}");
}

/// Heading by speed: while `sin(alpha) != 0` the 2x2 task system is regular, so both the joint
/// task and the heading task are met exactly: `e'' + d1 e' + d2 e = 0` for the heading error
/// and for `alpha - alpha_hold`. With `d1 = d2 = 4` (double pole at -2),
/// `|e(t)| <= (|e0| + (|e0'| + 2|e0|) t) exp(-2 t)`: on the circle `e0 = 0`, `e0' = -1`, so
/// `|e(15)| <= 15 exp(-30) = 1.4e-12`; on the undulation `e0' = -0.25`, `3.5e-14`. The joint
/// starts at `alpha_hold` at rest and stays there. What is left is integration error
/// (rtol 1e-10); we assert 1e-6 for both.
#[test]
fn heading_by_speed_tracks_circle_and_undulation() {
    for name in ["circle_by_speed", "undulation_by_speed"] {
        let (_, res) = run_file(name);
        let rms = res.diagnostics.heading_rms_error.unwrap();
        let max = res.diagnostics.heading_max_error.unwrap();
        assert!(
            rms <= 1e-6 && max <= 1e-6,
            "{name}: rms {rms:e}, max {max:e}"
        );
        let o = PLATFORM_DOF;
        let worst_joint = res
            .samples
            .iter()
            .map(|s| (s.y[o + 3] - 0.5).abs())
            .fold(0.0, f64::max);
        assert!(
            worst_joint <= 1e-6,
            "{name}: joint left 0.5 by {worst_joint:e}"
        );
    }
}

/// A joint held at 0 cannot steer (sin(alpha) = 0): the setup says so and names the key.
#[test]
fn heading_by_speed_rejects_a_straight_joint() {
    let src = std::fs::read_to_string("scenarios/paper/undulation_by_speed.toml").unwrap();
    let bad = src.replace("alpha_hold = 0.5", "alpha_hold = 0.0");
    assert_ne!(bad, src);
    let sc = Scenario::parse("u.toml", &bad).unwrap();
    let e = sc.setup("u.toml").unwrap_err().to_string();
    assert!(
        e.starts_with("u.toml: ") && e.contains("alpha_hold = 0"),
        "{e}"
    );
}
