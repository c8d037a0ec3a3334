//! Mixed schools: active robots steer a passive robot through a free platform
//! (`scenarios/mixed/`, `control::school`).
//!
//! Claims, each checked from the trajectory (not from the controller's own report):
//!
//! * **Heading.** Where the joint box never keeps the heading task from being met
//!   (`saturated_seconds == 0`) and the authority stays above its floor, the passive robot's
//!   heading error obeys `e'' + d1 e' + d2 e = 0` for the exact trajectory. With `d1 = d2 = 4`
//!   (a double pole at -2) the error of the start, `e'(0) = -A w` for the target
//!   `A sin(w t)`, has decayed below `A w t e^{-2t} = 1e-3 * 15 * e^{-30} ~ 1e-15` by the end of
//!   the 15 s transient. What remains is the integrator's error: each step may leave a local
//!   error of `atol + rtol |theta|` (atol = 1e-12, rtol = 1e-10, |theta| <= 2e-3 rad: 1.2e-12),
//!   and the loop forgets an injected error with the envelope `(1 + 2t) e^{-2t}`, whose
//!   integral is 1 s. With at most 100 steps per second (measured: about 9) the error stays
//!   below 1.2e-12 * 100 * 1 = 1.2e-10 rad. We assert RMS and maximum below 1e-9 rad.
//! * **Momentum.** The joints exert internal forces only: the total linear momentum of
//!   platform and robots is conserved. Bound 1e-9 kg m/s (the issue's).
//! * **Joint limits.** The barrier functions keep each active joint in its band and below its
//!   rate bound for the exact trajectory (proof in `control::school`). The case that tests them
//!   is the one that presses against them: theta_des = t, held for 20 s of saturation. The
//!   integrated state differs from the exact one by the integrator's error (above, with
//!   |alpha| <= 1: below 1e-8), so we allow 1e-8 rad and rad/s, in every scenario (a joint the
//!   second task holds at its band's edge was measured 5.6e-17 rad outside it).
//! * **Joint limits under a hold** (`controller.period`, `control::joint_box`). A held joint
//!   acceleration `w` makes the motion within a period a known quadratic, so the claim is
//!   checked in closed form, with no integrator: from every state of a grid over the safe set
//!   (band, rate bound and both `psi = s' + p s >= 0`), every command in the box (its two ends
//!   and its middle) keeps the joint in its band and below its rate bound at every instant of
//!   the period (the quadratic's end points and its vertex), and ends the period in the safe
//!   set again, so the next period starts where the claim applies. The box is never empty
//!   there (`rate_gain >= barrier / 2`). The bound is round-off: 1e-12 on values of order 1.
//!   The same grid shows that the claim needs the hold's form of the box: the continuous box
//!   applied to a held command breaks the rate bound at `dt = 0.2 s` (gains 4 and 8). And a
//!   mixed school under a hold of 0.2 s, pressed against its bands for 20 s, stays inside them
//!   up to the integrator's slack (`JOINT_SLACK`, as above).
//! * **Gaits rectify.** Without a controller, periodic joint gaits about a bent angle turn the
//!   passive robot steadily (`gait_turn.toml`: measured -2.30 rad in 20 s), the same gaits about
//!   0 hardly at all (1.4 mrad). A regression test of that measured effect, with margins of 2x
//!   and 7x on either side, not a derived bound: more than 1 rad against less than 0.01 rad.
//! * **A steady turn is held** (`steady_circle*.toml`, `law = "lqr"`, `control::lqr`). Every
//!   robot starts on its own circle at 1 rad/s with the momenta cancelling, the whole school
//!   `e0` behind theta_des = t. (a) Started on the target (`e0 = 0`) the turn is held: the
//!   heading error can only come from the integrator, whose local error per step is at most
//!   `atol + rtol |theta|` (|theta| <= 40 rad: 4e-9 rad); the loop forgets what it can reach,
//!   and what it cannot (below) maps to a heading offset at most as large, so the error stays
//!   below the sum over the run's steps (111 steps: 4.5e-7 rad), asserted from the run's own
//!   step count. (b) From `e0 != 0` the loop removes the error at its designed rate: the
//!   heading error is a combination of the closed loop's modes, so
//!   `|e(t)| <= C e0 e^{-sigma t}` with `sigma` the design's slowest decay rate (0.42 1/s,
//!   from the controller), down to the floor the linearization leaves, `O(e0^3)` (the law's
//!   reference follows the steady turns the joints cannot leave, so no second-order offset
//!   remains). `C` is measured (1.5) and asserted with a margin: `C = 10`, floor `e0^3`,
//!   checked at every sample after 10 s. The joints stay in their bands, the box never
//!   clamps, the platform stays within 0.1 m/s of rest (measured 0.017), momentum to 1e-9.
//! * **Waypoints** (`circle_waypoints.toml`, `law = "lqr"` with `circle_waypoints`). The law
//!   modulates the passive heading's reference at the turn's frequency, which moves the centre
//!   of the passive robot's circle (`control::school`, "Circle waypoints"). Claimed: every
//!   point is reached, in order (increasing times); checked from the samples, the sample
//!   nearest each reported time has the tail wheel within `circle_tolerance` of the point, up
//!   to the distance it rolls in half an output interval (`|v| dt / 2`); the joint box never
//!   clamps; momentum to 1e-9; the joints in their bands. Bad keys name the key. This is a measured capability, not a derived bound: the lag of the loop at
//!   the turn's frequency is measured (it sets `circle_phase`), not derived.
//! * **Not reachable.** Where the joint has no authority over the passive heading (one active
//!   robot, `h = c . b = 0`), and where a sustained demand pins the joints at their bands
//!   (theta_des = t), the run stops with a report (`stopped.limit`), every sample finite,
//!   instead of diverging.

mod common;

use shoal::control::{joint_box, Controller, JointBand};
use shoal::dynamics::driver::{run, RunResult};
use shoal::scenario::Scenario;

fn run_file(name: &str) -> (shoal::scenario::Setup, RunResult) {
    run_edited(name, |s| s)
}

/// Set up `scenarios/mixed/{name}.toml` with its text changed by `edit`.
fn setup_edited(name: &str, edit: impl Fn(String) -> String) -> shoal::scenario::Setup {
    let path = format!("{}/scenarios/mixed/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let src = edit(std::fs::read_to_string(&path).expect("scenario file"));
    let sc = Scenario::parse(&path, &src).expect("scenario parses");
    sc.setup(&path).expect("scenario sets up")
}

fn run_setup(setup: &shoal::scenario::Setup) -> RunResult {
    run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .expect("run")
}

/// Run `scenarios/mixed/{name}.toml` with its text changed by `edit`.
fn run_edited(name: &str, edit: impl Fn(String) -> String) -> (shoal::scenario::Setup, RunResult) {
    let setup = setup_edited(name, edit);
    let res = run_setup(&setup);
    (setup, res)
}

/// The checks every controlled mixed-school run makes: it completes, the joint box never
/// blocks the command, momentum is conserved to 1e-9 and the joints stay in their limits.
fn check_clean_run(name: &str, setup: &shoal::scenario::Setup, res: &RunResult) {
    assert!(res.stopped.is_none(), "{name}: stopped: {:?}", res.stopped);
    let d = &res.diagnostics;
    assert_eq!(
        d.saturated_seconds,
        Some(0.0),
        "{name}: the joint box never blocks the command"
    );
    let p = d.max_momentum_error.expect("free platform");
    assert!(p < 1e-9, "{name}: momentum error {p:e}");
    let v = joint_violation(setup, res);
    assert!(v < JOINT_SLACK, "{name}: a joint left its limits by {v:e}");
}

/// How far the integrated joints may leave their band and rate bound: the integrator's error
/// (module header; the barrier keeps the exact trajectory inside).
const JOINT_SLACK: f64 = 1e-8;

/// Largest excursion of the active joints outside their band and rate bound, from the samples.
fn joint_violation(setup: &shoal::scenario::Setup, res: &RunResult) -> f64 {
    let Some(Controller::School(sc)) = &setup.controller else {
        panic!("a school controller")
    };
    let sys = &setup.system;
    let mut worst: f64 = 0.0;
    for s in &res.samples {
        for (j, &(ri, k)) in sys.inputs().iter().enumerate() {
            let r = &sys.robots[ri];
            let c = sys.input_coordinate(j);
            let o = sys.offset(ri);
            let nq = r.descriptor().coordinates.len();
            let (a, ad) = (s.y[o + c], s.y[o + nq + k]);
            let b = sc.bands[j];
            worst = worst
                .max(b.band[0] - a)
                .max(a - b.band[1])
                .max(ad.abs() - b.rate_max);
        }
    }
    worst
}

fn check_tracking(name: &str) -> (shoal::scenario::Setup, RunResult) {
    check_tracking_edited(name, |s| s)
}

fn check_tracking_edited(
    name: &str,
    edit: impl Fn(String) -> String,
) -> (shoal::scenario::Setup, RunResult) {
    let (setup, res) = run_edited(name, edit);
    check_clean_run(name, &setup, &res);
    let d = &res.diagnostics;
    let rms = d.heading_rms_error.expect("controlled run");
    let max = d.heading_max_error.expect("controlled run");
    assert!(
        rms < 1e-9 && max < 1e-9,
        "{name}: heading rms {rms:e}, max {max:e}"
    );
    (setup, res)
}

#[test]
fn two_symmetric_active_robots_steer_the_passive_heading() {
    check_tracking("symmetric");
}

/// The same with the second task on: the passive joint held at `alpha_ref` in the directions
/// that leave the heading alone (the heading claim and its bound are unchanged: the second task
/// never touches the heading row).
#[test]
fn the_second_task_leaves_the_heading_exact() {
    check_tracking_edited("symmetric", |s| {
        s.replace(
            "kind = \"school\"",
            "kind = \"school\"\nhold_passive_joint = true",
        )
    });
}

#[test]
fn two_asymmetric_active_robots_steer_it_too() {
    check_tracking("asymmetric");
}

#[test]
fn the_joints_stay_in_their_bands_when_the_demand_presses_them_there() {
    let (setup, res) = run_edited("circle", |s| {
        s.replace(
            "kind = \"school\"",
            "kind = \"school\"\nmax_saturated = 20.0",
        )
    });
    check_pressed_run(&setup, &res);
}

/// A run pressed against the joints' bands (theta_des = t with `max_saturated = 20`): it stops
/// at `joint_limits` after 20 s of saturation, its joints reached their bands' edges and stayed
/// inside, and momentum is conserved.
fn check_pressed_run(setup: &shoal::scenario::Setup, res: &RunResult) {
    let st = res
        .stopped
        .as_ref()
        .expect("theta_des = t is not reachable");
    assert_eq!(st.limit, "joint_limits", "{}", st.message);
    assert!(
        st.t >= 19.9,
        "held for 20 s of saturation first: stopped at {}",
        st.t
    );
    let v = joint_violation(setup, res);
    assert!(v > -1e-3, "a joint came within 1e-3 of its limit: {v:e}");
    assert!(v < JOINT_SLACK, "a joint left its limits by {v:e}");
    let p = res.diagnostics.max_momentum_error.expect("free platform");
    assert!(p < 1e-9, "momentum error {p:e}");
}

#[test]
fn theta_des_t_is_reported_not_reachable_within_the_bands() {
    let (_, res) = run_file("circle");
    let st = res.stopped.as_ref().expect("the run stops");
    assert_eq!(st.limit, "joint_limits", "{}", st.message);
    assert!(st.message.contains("not reachable"), "{}", st.message);
    assert!(res
        .samples
        .iter()
        .all(|s| s.y.iter().all(|v| v.is_finite())));
}

#[test]
fn a_joint_without_authority_is_reported_not_reachable_at_once() {
    let (_, res) = run_file("unreachable");
    let st = res.stopped.as_ref().expect("the run stops");
    assert_eq!(st.limit, "authority", "{}", st.message);
    assert!(st.message.contains("not reachable"), "{}", st.message);
    assert_eq!(st.t, 0.0);
    assert!(res
        .samples
        .iter()
        .all(|s| s.y.iter().all(|v| v.is_finite())));
}

/// The coupling kernel's `dp_dud` (derived symbolically) is the slope of its momentum rate in
/// the prescribed joint acceleration. The rate is affine in that acceleration, so the
/// difference of two evaluations one unit apart equals the slope up to rounding: the rates
/// are O(10) N here, so the difference carries an error of a few ulps of 10, below 1e-12.
#[test]
fn the_joint_slope_of_the_momentum_rate_is_the_affine_difference() {
    let mut checked = 0;
    for name in ["two_link", "two_link_offset"] {
        let Some(m) = shoal::model::find(name) else {
            continue;
        };
        let d = m.descriptor();
        let p = d.typical();
        for (mode, info) in d.modes.iter().enumerate() {
            if !info.coupling || info.velocities.is_empty() {
                continue;
            }
            let nq = d.coordinates.len();
            let nu = d.velocities.len();
            let q: Vec<f64> = (0..nq).map(|i| 0.3 + 0.2 * i as f64).collect();
            let u: Vec<f64> = (0..nu).map(|k| 0.7 - 0.4 * k as f64).collect();
            let qdd = vec![0.0; nq];
            let vel = [0.4, -0.9];
            for &k in info.velocities {
                let mut ud = vec![0.25; nu];
                let c0 = m.coupling(mode, &p, &q, &u, &ud, &qdd, vel).unwrap();
                ud[k] += 1.0;
                let c1 = m.coupling(mode, &p, &q, &u, &ud, &qdd, vel).unwrap();
                for a in 0..2 {
                    let diff = c1.dp0[a] - c0.dp0[a];
                    assert!(
                        (diff - c0.dp_dud[k][a]).abs() < 1e-12,
                        "{name} mode {mode} velocity {k} axis {a}: difference {diff}, slope {}",
                        c0.dp_dud[k][a]
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(
        checked >= 2,
        "a prescribed mode with a coupling kernel was checked"
    );
}

#[test]
fn gaits_about_a_bent_joint_turn_the_passive_robot_and_gaits_about_zero_do_not() {
    let heading = |res: &RunResult| {
        let h = res.names.iter().position(|n| n == "r0_theta").unwrap();
        res.samples.last().unwrap().y[h]
    };
    let (_, bent) = run_file("gait_turn");
    assert!(bent.stopped.is_none());
    let p = bent.diagnostics.max_momentum_error.expect("free platform");
    assert!(p < 1e-9, "momentum error {p:e}");
    let (_, zero) = run_edited("gait_turn", |s| s.replace(", offset = 0.6 }", " }"));
    let (b, z) = (heading(&bent), heading(&zero));
    assert!(b.abs() > 1.0, "bent gaits turn the passive robot: {b}");
    assert!(z.abs() < 0.01, "gaits about 0 hardly turn it: {z}");
}

/// Runs a steady-turn scenario with the target's offset set to `offset` (the school starts on
/// its turn at heading -0.01); returns the heading error at every sample, the largest error
/// after the transient, the step count and the design's slowest decay rate.
fn steady_turn(name: &str, offset: f64) -> (Vec<(f64, f64)>, f64, usize, f64, f64) {
    let (setup, res) = run_edited(name, |s| {
        s.replace(
            "rate = 1.0, offset = 0.0 }",
            &format!("rate = 1.0, offset = {offset:?} }}"),
        )
    });
    check_clean_run(name, &setup, &res);
    let d = &res.diagnostics;
    assert!(
        d.max_platform_speed < 0.1,
        "{name}: the platform stays near rest: {}",
        d.max_platform_speed
    );
    let Some(Controller::School(sc)) = &setup.controller else {
        panic!("a school controller")
    };
    let sigma = -sc.lqr.as_ref().expect("law = \"lqr\"").slowest;
    let sys = &setup.system;
    let th = sys.offset(0) + sys.descriptor(0).heading.expect("a heading");
    let err = res
        .samples
        .iter()
        .map(|s| (s.t, s.y[th] - (offset + s.t)))
        .collect();
    let max = d.heading_max_error.expect("controlled run");
    (err, max, res.stats.steps, sigma, d.max_platform_speed)
}

#[test]
fn a_steady_turn_on_its_target_is_held_to_the_integrators_error() {
    for name in ["steady_circle", "steady_circle_asymmetric"] {
        let (_, max, steps, _, speed) = steady_turn(name, -0.01);
        let bound = steps as f64 * (1e-12 + 1e-10 * 40.0);
        assert!(
            max < bound,
            "{name}: heading error {max:e} (bound {bound:e})"
        );
        // the momenta cancel, so the platform stays at rest: its velocity is what the robots'
        // momenta leave over its 1 kg, to the 1e-9 kg m/s the momentum is asserted to
        assert!(speed < 1e-9, "{name}: platform speed {speed:e}");
    }
}

#[test]
fn from_a_phase_error_the_loop_removes_it_at_its_designed_rate() {
    for name in ["steady_circle", "steady_circle_asymmetric"] {
        let e0 = 0.01;
        let (err, _, _, sigma, _) = steady_turn(name, 0.0);
        assert!(sigma > 0.1, "{name}: designed decay rate {sigma}");
        assert!((err[0].1 + e0).abs() < 1e-12, "{name}: starts e0 behind");
        for &(t, e) in err.iter().filter(|(t, _)| *t >= 10.0) {
            let bound = 10.0 * e0 * (-sigma * t).exp() + e0.powi(3);
            assert!(
                e.abs() <= bound,
                "{name}: error {e:e} at t = {t} (bound {bound:e})"
            );
        }
    }
}
#[test]
fn the_lqr_law_refuses_a_start_that_is_not_a_steady_turn() {
    let path = format!(
        "{}/scenarios/mixed/steady_circle.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let src = std::fs::read_to_string(&path).expect("scenario file");
    let setup_err = |text: &str| {
        Scenario::parse(&path, text)
            .expect("parses")
            .setup(&path)
            .expect_err("refused")
            .to_string()
    };
    // without `start = "steady_turn"` the robots start at rest: no turn at 1 rad/s
    let at_rest = src.replace("start = \"steady_turn\"\n", "");
    assert_ne!(at_rest, src);
    let err = setup_err(&at_rest);
    assert!(
        err.contains("not a steady turn") && err.contains("_theta"),
        "{err}"
    );
    // a ramp that rises is no steady turn's target
    let err = setup_err(&src.replace("offset = 0.0 }", "offset = 0.0, rise = 2.0 }"));
    assert!(
        err.contains("controller.start") && err.contains("rise"),
        "{err}"
    );
    // active robots too light to cancel the passive robot's momentum
    let light = src.replace(
        "head = { mass = 1.5, length = 1.5, inertia = 1.0 }",
        "head = { mass = 0.1, length = 1.5, inertia = 1.0 }",
    );
    let light = light.replace(
        "tail = { mass = 1.5, length = 1.5, inertia = 1.0 }",
        "tail = { mass = 0.1, length = 1.5, inertia = 1.0 }",
    );
    let err = setup_err(&light);
    assert!(err.contains("cannot cancel"), "{err}");
}

/// Runs `steady_circle.toml` on its target with the passive joint started `delta` off the
/// steady turn the law was designed on; returns the largest heading error after the transient.
fn off_design(delta: f64) -> f64 {
    let mut setup = setup_edited("steady_circle", |s| {
        s.replace("rate = 1.0, offset = 0.0 }", "rate = 1.0, offset = -0.01 }")
    });
    let r = &mut setup.system.robots[0];
    let a0 = r.initial[r.descriptor().coordinate("alpha").expect("alpha")];
    r.set_initial("alpha", a0 + delta).expect("alpha");
    let res = run_setup(&setup);
    check_clean_run("steady_circle off its design", &setup, &res);
    let d = &res.diagnostics;
    d.heading_max_error.expect("controlled run")
}

/// A start off the steady turn the law was designed on: the passive joint bent by `delta`
/// more, a direction no joint reaches to first order. Without feedback the heading would drift
/// at `(d thetadot / d alpha) delta` (measured open loop: 0.018 rad/s at `delta` = 0.01). The
/// law's reference follows the neighbouring steady turn, so what remains is second order in
/// `delta`: doubling it quadruples the error after the transient (asserted as a ratio in
/// [3, 5]; measured 1.6e-5 rad at `delta` = 1e-3, 6.5e-5 at 2e-3), and it stays below
/// `delta / 10`.
#[test]
fn a_start_off_the_design_leaves_a_second_order_heading_error() {
    let delta = 1e-3;
    let (e1, e2) = (off_design(delta), off_design(2.0 * delta));
    let ratio = e2 / e1;
    assert!(
        (3.0..=5.0).contains(&ratio),
        "errors {e1:e} and {e2:e}: ratio {ratio}"
    );
    assert!(e1 < delta / 10.0, "error {e1:e} at delta = {delta}");
}

#[test]
fn circle_waypoints_steer_the_passive_robot_through_every_point_in_order() {
    let (setup, res) = run_file("circle_waypoints");
    check_clean_run("circle_waypoints", &setup, &res);
    let Some(Controller::School(sc)) = &setup.controller else {
        panic!("a school controller")
    };
    let cw = sc.circle.as_ref().expect("circle waypoints");
    common::assert_points_reached(&setup, &res, &cw.points, cw.tolerance);
}

#[test]
fn circle_waypoints_that_cannot_be_had_name_the_key() {
    let path = format!(
        "{}/scenarios/mixed/circle_waypoints.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let base = std::fs::read_to_string(&path).unwrap();
    for (from, to, why) in [
        (
            "circle_gain = 0.03",
            "circle_gain = 0.0",
            "controller.circle_gain",
        ),
        (
            "circle_gain = 0.03",
            "circle_tolerance = -1.0",
            "controller.circle_tolerance",
        ),
        (
            "circle_waypoints = [[4.0, 2.0], [4.0, 7.0], [-2.0, 8.0]]",
            "circle_waypoints = []",
            "controller.circle_waypoints",
        ),
        (
            "law = \"lqr\"",
            "law = \"task_priority\"",
            "needs law = \"lqr\"",
        ),
    ] {
        let src = base.replace(from, to);
        assert_ne!(src, base, "{from}");
        let e = common::setup_error(&path, &src);
        assert!(e.contains(why), "{from} -> {to}: {e}");
    }
}

/// The joint's worst excursion outside its band and rate bound over one held period, in closed
/// form: `alpha(tau) = al + ad tau + w tau^2 / 2` at both ends and at its vertex.
fn held_excursion(jb: &JointBand, al: f64, ad: f64, w: f64, dt: f64) -> f64 {
    let at = |tau: f64| al + ad * tau + 0.5 * w * tau * tau;
    let mut taus = vec![0.0, dt];
    if w != 0.0 && -ad / w > 0.0 && -ad / w < dt {
        taus.push(-ad / w);
    }
    let band = taus
        .iter()
        .map(|&tau| (jb.band[0] - at(tau)).max(at(tau) - jb.band[1]))
        .fold(f64::NEG_INFINITY, f64::max);
    // the rate is linear in tau: its ends bound it
    let rate = ad.abs().max((ad + w * dt).abs()) - jb.rate_max;
    band.max(rate)
}

/// How far `(al, ad)` lies outside the safe set of gain `p` (band, rate, both `psi >= 0`).
fn outside_safe_set(jb: &JointBand, p: f64, al: f64, ad: f64) -> f64 {
    let [lo, hi] = jb.band;
    (lo - al)
        .max(al - hi)
        .max(ad.abs() - jb.rate_max)
        .max(ad - p * (hi - al))
        .max(-ad - p * (al - lo))
}

/// The grid of states in the safe set of gain `p` the hold claims are checked on.
fn safe_states(jb: &JointBand, p: f64) -> Vec<(f64, f64)> {
    let n = 41;
    let mut out = Vec::new();
    for i in 0..n {
        for k in 0..n {
            let al = jb.band[0] + (jb.band[1] - jb.band[0]) * i as f64 / (n - 1) as f64;
            let ad = jb.rate_max * (2.0 * k as f64 / (n - 1) as f64 - 1.0);
            if outside_safe_set(jb, p, al, ad) <= 0.0 {
                out.push((al, ad));
            }
        }
    }
    out
}

#[test]
fn under_a_hold_the_joint_box_keeps_every_instant_inside_the_limits() {
    let jb = JointBand {
        band: [0.2, 1.0],
        rate_max: 2.0,
    };
    for (p, kr) in [(4.0, 8.0), (10.0, 5.0), (2.0, 30.0)] {
        for dt in [0.001, 0.01, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0] {
            let pe = f64::min(p, 1.0 / dt);
            let states = safe_states(&jb, pe);
            assert!(states.len() > 300, "{} states", states.len());
            for &(al, ad) in &states {
                let [lo, hi] = joint_box(&jb, p, kr, Some(dt), al, ad);
                assert!(lo <= hi, "p {p} kr {kr} dt {dt}: empty box at {al}, {ad}");
                for w in [lo, hi, 0.5 * (lo + hi)] {
                    let e = held_excursion(&jb, al, ad, w, dt);
                    assert!(
                        e < 1e-12,
                        "p {p} kr {kr} dt {dt}: from ({al}, {ad}) w = {w} leaves the limits by {e:e}"
                    );
                    let (al1, ad1) = (al + ad * dt + 0.5 * w * dt * dt, ad + w * dt);
                    let o = outside_safe_set(&jb, pe, al1, ad1);
                    assert!(
                        o < 1e-12,
                        "p {p} kr {kr} dt {dt}: from ({al}, {ad}) w = {w} ends {o:e} outside the safe set"
                    );
                }
            }
        }
    }
    // the hold's form is needed: the continuous box, its command held for 0.2 s, breaks a limit
    let worst = safe_states(&jb, 4.0)
        .iter()
        .map(|&(al, ad)| {
            let [lo, hi] = joint_box(&jb, 4.0, 8.0, None, al, ad);
            [lo, hi]
                .iter()
                .map(|&w| held_excursion(&jb, al, ad, w, 0.2))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        worst > 0.1,
        "the continuous box under a 0.2 s hold: {worst:e}"
    );
    // without a period the box is the continuous one
    let c = joint_box(&jb, 4.0, 8.0, None, 0.6, 0.3);
    assert_eq!(c, [16.0 * (0.2 - 0.6) - 8.0 * 0.3, 16.0 * 0.4 - 8.0 * 0.3]);
}

#[test]
fn a_school_held_at_a_long_period_stays_in_its_bands_when_pressed() {
    let (setup, res) = run_edited("circle", |s| {
        s.replace(
            "kind = \"school\"",
            "kind = \"school\"\nmax_saturated = 20.0\nperiod = 0.2",
        )
        .replace("output_interval = 0.05", "output_interval = 0.01")
    });
    check_pressed_run(&setup, &res);
}

#[test]
fn a_rate_gain_below_half_the_barrier_names_the_key() {
    let path = format!(
        "{}/scenarios/mixed/symmetric.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let base = std::fs::read_to_string(&path).unwrap();
    let src = base.replace(
        "kind = \"school\"",
        "kind = \"school\"\nbarrier = 4.0\nrate_gain = 1.5",
    );
    assert_ne!(src, base);
    let e = common::setup_error(&path, &src);
    assert!(
        e.contains("controller.rate_gain") && e.contains("barrier / 2"),
        "{e}"
    );
}
