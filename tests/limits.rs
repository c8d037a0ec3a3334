//! A driven platform within limits (`[platform]` `max_acceleration`, `max_speed`, `workspace`,
//! `size`).
//!
//! Claims:
//! - the limits hold along the trajectory, checked from the samples and not from the
//!   controller's report: the applied acceleration `|u| <= max_acceleration`, the sampled
//!   speed `<= max_speed`, the platform's centre within the workspace rectangle, and the mean
//!   acceleration between samples `<= max_acceleration`. Each is a hard constraint of the
//!   command (the disk exactly, the speed and braking barriers as half-planes; see
//!   `control::limits`), so the bound is the limit itself, with a relative slack of 1e-9 for
//!   the integration error of the barriers' continuous-time guarantee (rtol 1e-10);
//! - the circle's demand exceeds the limits there (the run says so: `saturated_seconds` > 0
//!   and `peak_demand` > `max_acceleration`);
//! - a robot that leaves a platform of a given `size` stops the run, naming the robot and the
//!   point, with the rows up to there kept (exit 3, `complete: false`);
//! - bad limits are errors naming the key; a workspace needs `max_acceleration`;
//! - started on its steady turn (`controller.start = "steady_turn"`,
//!   `scenarios/limits/circle_rolling_start.toml`), the circle meets issue 13's acceptance
//!   under 20 m/s^2, 5 m/s and 20 m x 20 m: every limit holds from the samples, nothing
//!   saturates, and the heading RMS after the transient is at most 1e-8 rad (far inside the
//!   issue's 1e-3). The bound: the robot starts on the target (`theta = theta_des = 0`,
//!   `thetadot = v* kappa(alpha0) = 1 = thetadot_des`), and while nothing saturates the
//!   task-priority law meets `thetaddot = thetaddot_des - d1 e' - d2 e` exactly, so the error
//!   obeys a stable linear ODE from zero data and what remains is the integrator's error,
//!   `rtol |theta|` <= 1e-10 x 40 rad = 4e-9 at most;
//! - a two-task law too (`heading_by_speed`, both directions of the command spent on its joint
//!   and heading tasks, none left for regulation): `circle_by_speed_rolling_start.toml` holds
//!   the joint where the steady turn is cheapest (1.9 rad) and starts on that turn, and meets
//!   the same acceptance with the same bound (its heading task is exact too, up to the 1e-12
//!   damping of its 2x2 solve, and it starts on the target);
//! - the steady turn is an equilibrium of the generated dynamics: at its acceleration the
//!   coupling kernel gives `alphaddot = vdot = 0` (to 1e-12 of the terms' size). Along the run
//!   the joint leaves `alpha0` only by the offset the regularized joint task leaves: at steady
//!   state `r + g_n^2 / (g_n^2 + eps) (-k_alpha Delta - r) = 0`, so `Delta = eps r /
//!   (k_alpha g_n^2)`, proportional to `epsilon` (checked: 1e-6 and 1e-9 give offsets in a
//!   ratio 1000 to 1 %). The platform's circle moves only as far as that offset moves the
//!   steady turn: by `|d radius / d alpha| Delta` plus a drift `|d |a| / d alpha| Delta / w`
//!   times the run's 40 s (asserted with a factor 2 over both, the derivatives by central
//!   differences of `steady_turn`);
//! - from rest (`scenarios/limits/circle_from_rest.toml`: the drift-steering law with
//!   `start = "plan"`), the circle meets the same acceptance: robot and platform start at
//!   rest, every limit holds from the samples, nothing saturates, and the heading RMS after
//!   the transient is at most 1e-8 rad. The bound as above: the ramp's rise starts the target
//!   at `theta_des = thetadot_des = 0`, which is the robot at rest, and the law's heading task is
//!   exact while nothing saturates, so only the integrator's `rtol |theta|` <= 4e-9 remains.
//!   The planned run keeps its margins (0.9 of the speed limit, 0.8 of the workspace's
//!   half-sizes), as the plan's note says: checked by running it again as the planner ran it
//!   (the limits measured, not acting; rtol 1e-9), with a relative slack of 1e-6 (the planner's
//!   excess is zero only to its own sampling). The real run is not held to the margins: it is
//!   integrated at rtol 1e-10 and the limits' barriers shape its null direction, and over 40 s
//!   that moves the platform by a part of the margin (measured: 8.13 m of 8 m planned, inside
//!   the 10 m limit), which is what the margins are for;
//! - a planned start that cannot be had is an error naming the key: no limits, another law,
//!   a window longer than the run, a band that crosses 0, a platform velocity (the plan starts
//!   from rest);
//! - a steady start that cannot be had is an error naming `controller.start` and saying why:
//!   an unknown start, a target that is not a ramp, a straight joint, a turn faster than
//!   `max_speed`, initial velocities it would overwrite;
//! - `workspace = 20` is the square `[20, 20]`; three numbers are an error naming
//!   `platform.workspace`;
//! - the CLI's `platform_path` figure draws the workspace, and `summary.json`'s notes say what
//!   the steady start set;
//! - a digital controller (`controller.period`, a zero-order hold): the command is computed
//!   at `k * period` and held in between, so every sample inside one period carries the same
//!   command, bit for bit. The limits hold from the samples as above (bound: the limit with the
//!   same 1e-9 slack): under a hold the barriers are written for the period's end (see
//!   `control::limits`: the speed exactly, the workspace with its wall moved in by
//!   `b dt / (2 gamma)`), and samples five times denser than the period check inside periods
//!   too. The circle from rest (`circle_limited.toml`), which without a hold stops at its step
//!   budget near t = 16 s, runs its 40 s under a 10 ms hold, and so does the undulation
//!   (`undulation_limited.toml`, saturated most of the run), both within every limit;
//! - the circle from rest (`circle_from_rest.toml`, planned) under a 10 ms hold still meets the
//!   acceptance: every limit from the samples, nothing saturated, heading RMS after the
//!   transient at most the 1e-3 rad. This bound is the issue's, not derived: the
//!   held command is off by at most `max |a'| dt`, which the heading loop (`d1 = d2 = 4`, a
//!   double pole at -2, whose impulse response `t e^{-2t}` integrates to 1/4) turns into a
//!   heading error of at most `max |c| max |a'| dt / 4`; the test does not bound `|c|` and
//!   `|a'|` along the run, so it asserts the bound, with 4.9e-4 rad measured (and 9.6e-5
//!   at 2 ms, 4.4e-5 at 1 ms: first order in the period, as that estimate says);
//! - a bad period is an error naming `controller.period`;
//! - waypoints within the limits (`circle_waypoints_limited.toml`: the drift-steering law's
//!   steady turn, its circle steered through the points by a heading modulation, see
//!   `control::school`): every point is reached in order, the reference point within
//!   `circle_tolerance` (+ `|v| dt / 2`) of it at the sample nearest the reported time, every
//!   limit holds from the samples (as above) and the command never saturates over the 600 s;
//!   the same from rest (`circle_waypoints_from_rest.toml`: the planned spin-up, the steering
//!   faded in from `circle_start`);
//!   A measured capability, not a derived bound: the centre's drift speed is measured. A
//!   modulation of a target that is not a ramp is an error naming `controller.circle_waypoints`;
//! - without limits nothing changes (the paper regression and heading-law tests cover the
//!   unlimited laws).

mod common;

use shoal::dynamics::driver::run;
use shoal::scenario::Scenario;

const LIMITED: &str = "scenarios/limits/circle_limited.toml";
const ROLLING: &str = "scenarios/limits/circle_rolling_start.toml";
const FROM_REST: &str = "scenarios/limits/circle_from_rest.toml";

/// Parse and set up a scenario file.
fn setup_file(f: &str) -> shoal::scenario::Setup {
    Scenario::parse(f, &std::fs::read_to_string(f).unwrap())
        .unwrap()
        .setup_planned(f, |_, _| {})
        .unwrap()
}

/// Run a set-up scenario to its end (or its stop).
fn run_setup(setup: &shoal::scenario::Setup) -> shoal::dynamics::driver::RunResult {
    run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .unwrap()
}

/// Parse, set up and run a scenario's source.
fn run_src(name: &str, src: &str) -> shoal::dynamics::driver::RunResult {
    run_setup(
        &Scenario::parse(name, src)
            .unwrap()
            .setup_planned(name, |_, _| {})
            .unwrap(),
    )
}

/// Every limit from the samples: applied `|u| <= amax`, sampled `|V| <= vmax`, the centre
/// within `+-half` of the origin, mean acceleration between samples `<= amax` (relative
/// slack 1e-9, see the header).
fn assert_within_limits(res: &shoal::dynamics::driver::RunResult, amax: f64, vmax: f64, half: f64) {
    let slack = 1.0 + 1e-9;
    let mut prev: Option<&shoal::dynamics::driver::Sample> = None;
    for s in &res.samples {
        let c = s.command.unwrap();
        assert!(
            c.accel[0].hypot(c.accel[1]) <= amax * slack,
            "t = {}: {:?}",
            s.t,
            c
        );
        let y = &s.y;
        assert!(
            y[2].hypot(y[3]) <= vmax * slack,
            "t = {}: speed {}",
            s.t,
            y[2].hypot(y[3])
        );
        assert!(
            y[0].abs() <= half * slack && y[1].abs() <= half * slack,
            "t = {}",
            s.t
        );
        if let Some(p) = prev {
            let a = (y[2] - p.y[2]).hypot(y[3] - p.y[3]) / (s.t - p.t);
            assert!(a <= amax * slack, "t = {}: mean acceleration {a}", s.t);
        }
        prev = Some(s);
    }
    let d = &res.diagnostics;
    assert!(d.max_platform_speed <= vmax * slack);
    assert!(d.max_platform_offset[0] <= half * slack && d.max_platform_offset[1] <= half * slack);
}

/// Run a circle under 20 m/s^2, 5 m/s and a 20 m square and check what both acceptance tests
/// claim: it runs its 40 s, every limit holds from the samples, nothing saturates, and the
/// heading RMS after the transient is at most 1e-8 rad (the bound derived in the header).
fn run_clean_circle(setup: &shoal::scenario::Setup) -> shoal::dynamics::driver::RunResult {
    let res = run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .unwrap();
    assert!(res.stopped.is_none(), "{:?}", res.stopped);
    assert_eq!(res.samples.last().unwrap().t, 40.0);
    assert_within_limits(&res, 20.0, 5.0, 10.0);
    let d = &res.diagnostics;
    assert_eq!(d.saturated_seconds, Some(0.0));
    let rms = d.heading_rms_error.unwrap();
    assert!(rms <= 1e-8, "heading RMS {rms}");
    res
}

fn limited(duration: f64) -> String {
    std::fs::read_to_string(LIMITED)
        .unwrap()
        .replace("duration = 40.0", &format!("duration = {duration}"))
        .replace("output_interval = 0.05", "output_interval = 0.01")
        .replace("transient = 15.0", "transient = 0.0")
}

#[test]
fn the_limits_hold_along_the_trajectory() {
    let res = run_src("limited.toml", &limited(2.0));
    assert!(res.stopped.is_none());
    assert_within_limits(&res, 20.0, 5.0, 10.0);
    let d = &res.diagnostics;
    assert!(d.saturated_seconds.unwrap() > 0.0);
    assert!(d.peak_demand.unwrap() > 20.0);
}

#[test]
fn the_circle_started_on_its_steady_turn_meets_the_acceptance() {
    let src = std::fs::read_to_string(ROLLING).unwrap();
    let sc = Scenario::parse(ROLLING, &src).unwrap();
    let setup = sc.setup(ROLLING).unwrap();
    let sys = &setup.system;
    // the steady turn: an equilibrium of the generated coupling kernel
    let y0 = sys.initial_state();
    let s0 = sys.robot_state(0.0, &y0, 0);
    let turn = shoal::control::steady_turn(sys, 0, &s0, 1.0).unwrap();
    let c = sys.descriptor(0).control.unwrap();
    let (alpha0, v_star) = (s0.q()[c.joint], s0.u()[c.speed]);
    assert_eq!(alpha0, 1.2);
    assert_eq!(v_star, turn.speed, "the run starts at the turn's speed");
    let cp = sys.coupling(&s0, 0, [0.0, 0.0]);
    for k in [c.joint_velocity, c.speed] {
        let terms = [
            cp.udot0[k],
            cp.udot_da[k][0] * turn.accel[0],
            cp.udot_da[k][1] * turn.accel[1],
        ];
        let size = terms.iter().map(|t| t.abs()).fold(0.0, f64::max);
        let resid = terms.iter().sum::<f64>();
        assert!(
            resid.abs() <= 1e-12 * size,
            "chart velocity {k}: {resid} of {size}"
        );
    }
    // the platform starts on the circle about the workspace's centre, at the turn's velocity
    let a = turn.accel[0].hypot(turn.accel[1]);
    assert!((y0[0].hypot(y0[1]) - turn.radius).abs() <= 1e-12 * turn.radius);
    assert!(
        (y0[2].hypot(y0[3]) - a).abs() <= 1e-12 * a,
        "|V| = |a| / w at w = 1"
    );
    assert!(a < 20.0 && turn.radius < 10.0);
    let res = run_clean_circle(&setup);
    let offset = |res: &shoal::dynamics::driver::RunResult| {
        res.samples
            .iter()
            .map(|s| (sys.robot_state(s.t, &s.y, 0).q()[c.joint] - alpha0).abs())
            .fold(0.0, f64::max)
    };
    let delta = offset(&res);
    // the offset is the regularization's: it scales with epsilon
    let src9 = src.replace("epsilon = 1e-6", "epsilon = 1e-9");
    assert_ne!(src9, src);
    let setup9 = Scenario::parse(ROLLING, &src9)
        .unwrap()
        .setup(ROLLING)
        .unwrap();
    let res9 = run(
        &setup9.system,
        setup9.controller.clone(),
        &setup9.options,
        |_| {},
    )
    .unwrap();
    let ratio = delta / offset(&res9);
    assert!((ratio / 1000.0 - 1.0).abs() <= 0.01, "offset ratio {ratio}");
    // and the circle moves no further than that offset moves the steady turn
    let h = 1e-4;
    let at = |al: f64| {
        let s = s0.with_q(c.joint, al);
        shoal::control::steady_turn(sys, 0, &s, 1.0).unwrap()
    };
    let (tp, tm) = (at(alpha0 + h), at(alpha0 - h));
    let mag = |t: &shoal::control::SteadyTurn| t.accel[0].hypot(t.accel[1]);
    let dr = ((tp.radius - tm.radius) / (2.0 * h)).abs();
    let da = ((mag(&tp) - mag(&tm)) / (2.0 * h)).abs();
    let bound = turn.radius + 2.0 * (dr * delta + da * delta * 40.0);
    for k in 0..2 {
        let off = res.diagnostics.max_platform_offset[k];
        assert!(off <= bound, "offset {off} > {bound} (delta {delta})");
    }
}

#[test]
fn a_steady_start_that_cannot_be_had_names_why() {
    let base = std::fs::read_to_string(ROLLING).unwrap();
    for (from, to, why) in [
        (
            "start = \"steady_turn\"",
            "start = \"rolling\"",
            "`rolling` is unknown",
        ),
        (
            "target = { kind = \"ramp\", rate = 1.0, offset = 0.0 }",
            "target = { kind = \"sinusoid\", amplitude = 0.5, frequency = 1.0 }",
            "needs a ramp target",
        ),
        ("alpha0 = 1.2", "alpha0 = 0.0", "does not turn the robot"),
        // at alpha0 = 0.3 the turn needs |a| = 14.9 m/s^2 and so 14.9 m/s
        (
            "alpha0 = 1.2",
            "alpha0 = 0.3",
            "above platform.max_speed = 5",
        ),
        (
            "alphadot0 = 0.0",
            "alphadot0 = 0.1",
            "remove the initial values",
        ),
        (
            "workspace = [20.0, 20.0]",
            "workspace = [20.0, 20.0]\nvelocity = [1.0, 0.0]",
            "remove platform.velocity",
        ),
    ] {
        let src = base.replace(from, to);
        assert_ne!(src, base, "{from}");
        let e = common::setup_error("bad.toml", &src);
        assert!(
            e.contains("controller.start") && e.contains(why),
            "{from} -> {to}: {e}"
        );
    }
}

#[test]
fn a_robot_that_leaves_the_platform_stops_the_run() {
    // the circle's robot rolls about 1.5 m from its start within seconds: a 6 m x 6 m platform (the head reaches 2.3 m from the tail wheel)
    let src = limited(10.0).replace(
        "workspace = [20.0, 20.0]",
        "workspace = [20.0, 20.0]\nsize = [6.0, 6.0]",
    );
    let res = run_src("small.toml", &src);
    let st = res.stopped.expect("the robot leaves a 6 m platform");
    assert_eq!(st.limit, "platform_size");
    assert!(
        st.message.contains("robot 0 left the platform (6 m x 6 m)"),
        "{}",
        st.message
    );
    assert!(st.t < 10.0 && res.samples.last().unwrap().t <= st.t);
    // every kept row has the robot on the platform (its reference point, at least)
    for s in &res.samples {
        assert!(s.y[4].abs() <= 3.0 && s.y[5].abs() <= 3.0, "t = {}", s.t);
    }
    // a robot placed off the platform is refused before the run
    let off = src.replace("position = [0.0, 0.0]", "position = [8.0, 0.0]");
    let sc = Scenario::parse("off.toml", &off).unwrap();
    let setup = sc.setup("off.toml").unwrap();
    let e = run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("at t = 0: robot 0 left the platform"),
        "{e}"
    );
}

#[test]
fn bad_limits_name_the_key() {
    let base = limited(1.0);
    for (from, to, key, why) in [
        (
            "max_acceleration = 20.0",
            "max_acceleration = -1.0",
            "platform.max_acceleration",
            "must be positive",
        ),
        (
            "max_speed = 5.0",
            "max_speed = 0.0",
            "platform.max_speed",
            "must be positive",
        ),
        (
            "workspace = [20.0, 20.0]",
            "workspace = [20.0, -1.0]",
            "platform.workspace",
            "both positive",
        ),
        (
            "max_acceleration = 20.0\n",
            "",
            "platform.workspace",
            "needs platform.max_acceleration",
        ),
    ] {
        let src = base.replace(from, to);
        let e = common::setup_error("bad.toml", &src);
        assert!(e.contains(key) && e.contains(why), "{from} -> {to}: {e}");
    }
}

#[test]
fn a_workspace_of_one_number_is_a_square() {
    let base = limited(1.0);
    let square = base.replace("workspace = [20.0, 20.0]", "workspace = 20");
    assert_ne!(square, base);
    let a = Scenario::parse("a.toml", &base).unwrap();
    let b = Scenario::parse("b.toml", &square).unwrap();
    assert_eq!(a.platform, b.platform);
    let three = base.replace("workspace = [20.0, 20.0]", "workspace = [20.0, 20.0, 1.0]");
    let e = Scenario::parse("c.toml", &three).unwrap_err().to_string();
    assert!(e.contains("workspace") && e.contains("got 3 items"), "{e}");
}

#[test]
fn the_platform_path_figure_draws_the_workspace() {
    let out = std::env::temp_dir().join(format!("shoal-limits-fig-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(["run", ROLLING, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let svg = std::fs::read_to_string(out.join("platform_path.svg")).unwrap();
    assert!(svg.contains("workspace (its centre stays inside)"));
    // the notes say what the steady start set
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("controller.start = \\\"steady_turn\\\""),
        "{summary}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_circle_from_rest_with_a_planned_spin_up_meets_the_acceptance() {
    let src = std::fs::read_to_string(FROM_REST).unwrap();
    let setup = Scenario::parse(FROM_REST, &src)
        .unwrap()
        .setup_planned(FROM_REST, |_, _| {})
        .unwrap();
    let sys = &setup.system;
    let y0 = sys.initial_state();
    let s0 = sys.robot_state(0.0, &y0, 0);
    assert_eq!([y0[2], y0[3]], [0.0, 0.0], "the platform starts at rest");
    assert!(s0.u().iter().all(|&u| u == 0.0), "the robot starts at rest");
    assert!(
        setup.notes.iter().any(|n| n.contains("every margin kept")),
        "{:?}",
        setup.notes
    );
    run_clean_circle(&setup);
    // the planned run, as the planner ran it: the limits measured, not acting, at rtol 1e-9
    let mut ctrl = setup.controller.clone().expect("a controller");
    let shoal::control::Controller::Heading(h) = &mut ctrl else {
        panic!("a heading controller")
    };
    h.limits = shoal::control::limits::Limits {
        centre: h.limits.centre,
        size: h.limits.size,
        ..Default::default()
    };
    let mut opts = setup.options;
    opts.tol.rtol = opts.tol.rtol.max(1e-9);
    opts.tol.atol = opts.tol.atol.max(1e-11);
    let planned = run(&setup.system, Some(ctrl), &opts, |_| {}).unwrap();
    assert!(planned.stopped.is_none(), "{:?}", planned.stopped);
    let d = &planned.diagnostics;
    let slack = 1.0 + 1e-6;
    assert!(d.max_platform_speed <= 0.9 * 5.0 * slack, "{d:?}");
    for k in 0..2 {
        assert!(d.max_platform_offset[k] <= 0.8 * 10.0 * slack, "{d:?}");
    }
}

#[test]
fn a_planned_start_that_cannot_be_had_names_the_key() {
    let src = std::fs::read_to_string(FROM_REST).unwrap();
    let err = |s: &str| match Scenario::parse(FROM_REST, s)
        .unwrap()
        .setup_planned(FROM_REST, |_, _| {})
    {
        Ok(_) => panic!("set up without an error"),
        Err(e) => e.to_string(),
    };
    let no_limits = src
        .replace("max_acceleration = 20.0\n", "")
        .replace("max_speed = 5.0\n", "")
        .replace("workspace = [20.0, 20.0]\n", "");
    assert_ne!(no_limits, src);
    let e = err(&no_limits);
    assert!(
        e.contains("controller.start") && e.contains("limits"),
        "{e}"
    );
    let other = src.replace("law = \"drift_steering\"", "law = \"task_priority\"");
    assert_ne!(other, src);
    let e = err(&other);
    assert!(
        e.contains("controller.start") && e.contains("drift_steering"),
        "{e}"
    );
    let window = src.replace(
        "\nstart = \"plan\"",
        "\nstart = \"plan\"\nplan_window = 60.0",
    );
    assert_ne!(window, src);
    let e = err(&window);
    assert!(e.contains("controller.plan_window"), "{e}");
    let band = src.replace(
        "alpha_hold = 1.9",
        "alpha_hold = 1.9\ndrift_band = [-2.0, 0.2]",
    );
    let e = err(&band);
    assert!(e.contains("controller.drift_band"), "{e}");
    let moving = src.replace(
        "workspace = [20.0, 20.0]\n",
        "workspace = [20.0, 20.0]\nvelocity = [1.0, 0.0]\n",
    );
    assert_ne!(moving, src);
    let e = err(&moving);
    assert!(
        e.contains("platform.velocity") && e.contains("from rest"),
        "{e}"
    );
}

/// `circle_limited.toml` under a hold of `period` seconds, sampled every `interval` seconds.
fn held(duration: f64, period: f64, interval: f64) -> String {
    limited(duration)
        .replace(
            "output_interval = 0.01",
            &format!("output_interval = {interval}"),
        )
        .replace(
            "transient = 0.0",
            &format!("transient = 0.0\nperiod = {period}"),
        )
}

#[test]
fn a_held_command_is_constant_over_each_period() {
    let res = run_src("held.toml", &held(2.0, 0.05, 0.01));
    assert!(res.stopped.is_none());
    assert_eq!(res.samples.len(), 201);
    let cmds: Vec<_> = res.samples.iter().map(|s| s.command.unwrap()).collect();
    for (k, c) in cmds.iter().enumerate() {
        // sample k lies in period k / 5 (sample 5 j is the period's first)
        let first = &cmds[k - k % 5];
        assert_eq!(c.accel, first.accel, "sample {k}");
        assert_eq!(c.saturated, first.saturated, "sample {k}");
    }
    // the command does change from period to period (this is a controlled run)
    let changes = (5..cmds.len())
        .step_by(5)
        .filter(|&k| cmds[k].accel != cmds[k - 5].accel)
        .count();
    assert_eq!(changes, 40, "{changes} of 40 periods changed the command");
}

#[test]
fn the_limits_hold_under_a_held_command() {
    // five samples per period: inside periods too
    let res = run_src("held.toml", &held(4.0, 0.01, 0.002));
    assert!(res.stopped.is_none());
    assert_within_limits(&res, 20.0, 5.0, 10.0);
    assert!(res.diagnostics.saturated_seconds.unwrap() > 0.0);
    // the whole 40 s (stopped at its step budget near t = 16 s without a hold)
    let src = std::fs::read_to_string(LIMITED)
        .unwrap()
        .replace("transient = 15.0", "transient = 15.0\nperiod = 0.01");
    let res = run_src(LIMITED, &src);
    assert!(res.stopped.is_none(), "{:?}", res.stopped);
    assert_eq!(res.samples.last().unwrap().t, 40.0);
    assert_within_limits(&res, 20.0, 5.0, 10.0);
    assert!(res.diagnostics.saturated_seconds.unwrap() > 1.0);
    let f = "scenarios/limits/undulation_limited.toml";
    let res = run_src(f, &std::fs::read_to_string(f).unwrap());
    assert!(res.stopped.is_none(), "{:?}", res.stopped);
    assert_eq!(res.samples.last().unwrap().t, 40.0);
    assert_within_limits(&res, 20.0, 5.0, 10.0);
    assert!(res.diagnostics.saturated_seconds.unwrap() > 1.0);
}

#[test]
fn a_bad_period_names_the_key() {
    for (period, why) in [
        ("0.0", "must be a positive number of seconds"),
        ("-0.01", "must be a positive number of seconds"),
        ("1e-9", "control periods"),
    ] {
        let src = held(1.0, 0.01, 0.01).replace("period = 0.01", &format!("period = {period}"));
        let e = common::setup_error("bad.toml", &src);
        assert!(
            e.contains("controller.period") && e.contains(why),
            "{period}: {e}"
        );
    }
}

#[test]
fn the_circle_from_rest_meets_the_acceptance_under_a_10_ms_hold() {
    let src = std::fs::read_to_string(FROM_REST)
        .unwrap()
        .replace("transient = 15.0", "transient = 15.0\nperiod = 0.01");
    let res = run_src(FROM_REST, &src);
    assert!(res.stopped.is_none(), "{:?}", res.stopped);
    assert_eq!(res.samples.last().unwrap().t, 40.0);
    assert_within_limits(&res, 20.0, 5.0, 10.0);
    let d = &res.diagnostics;
    assert_eq!(d.saturated_seconds, Some(0.0));
    let rms = d.heading_rms_error.unwrap();
    assert!(rms <= 1e-3, "heading RMS {rms}");
}

#[test]
fn a_two_task_law_started_on_its_cheapest_steady_turn_meets_the_acceptance() {
    let f = "scenarios/limits/circle_by_speed_rolling_start.toml";
    let setup = setup_file(f);
    run_clean_circle(&setup);
}

#[test]
fn waypoints_are_reached_within_the_limits_by_steering_the_turns_circle() {
    check_circle_waypoints("scenarios/limits/circle_waypoints_limited.toml");
}

/// The same from rest: the planned spin-up, then the steering from `circle_start`.
#[test]
fn waypoints_are_reached_within_the_limits_from_rest() {
    check_circle_waypoints("scenarios/limits/circle_waypoints_from_rest.toml");
}

/// A circle-waypoints file under 20 m/s^2, 5 m/s and 20 m x 20 m: runs its 600 s within every
/// limit (from the samples), never saturated, and reaches every point in order.
fn check_circle_waypoints(f: &str) {
    let setup = setup_file(f);
    let res = run_setup(&setup);
    assert!(res.stopped.is_none(), "{:?}", res.stopped);
    assert_eq!(res.samples.last().unwrap().t, 600.0);
    assert_within_limits(&res, 20.0, 5.0, 10.0);
    assert_eq!(res.diagnostics.saturated_seconds, Some(0.0));
    let Some(shoal::control::Controller::Heading(hc)) = &setup.controller else {
        panic!("a heading controller")
    };
    let cw = hc.circle.as_ref().expect("circle waypoints");
    common::assert_points_reached(&setup, &res, &cw.points, cw.tolerance);
}

#[test]
fn circle_waypoints_need_a_ramp_target() {
    let f = "scenarios/limits/circle_waypoints_limited.toml";
    let base = std::fs::read_to_string(f).unwrap();
    let ramp = "target = { kind = \"ramp\", rate = 1.0, offset = 0.0 }";
    for (edits, why) in [
        (
            vec![
                (
                    ramp,
                    "target = { kind = \"sinusoid\", amplitude = 0.5, frequency = 1.0 }",
                ),
                ("law = \"drift_steering\"", "law = \"task_priority\""),
                ("start = \"steady_turn\"\n", ""),
            ],
            "controller.circle_waypoints",
        ),
        (
            vec![(
                ramp,
                "target = { kind = \"ramp\", rate = 0.0, offset = 0.0 }",
            )],
            "rate",
        ),
        (
            vec![("circle_gain = 0.1\n", "circle_gain = -0.1\n")],
            "controller.circle_gain",
        ),
        (
            vec![(
                "circle_gain = 0.1\n",
                "circle_gain = 0.1\ncircle_start = 600.0\n",
            )],
            "controller.circle_start",
        ),
    ] {
        let mut src = base.clone();
        for (from, to) in &edits {
            let next = src.replace(from, to);
            assert_ne!(next, src, "{from}");
            src = next;
        }
        let e = common::setup_error(f, &src);
        assert!(e.contains(why), "{edits:?}: {e}");
    }
}

/// Setting up a scenario never simulates: with `start = "plan"` the setup says the plan is
/// pending, and only `plan_start` runs the planner (its progress reported to the caller), which
/// moves the platform's start and adds the plan's note.
#[test]
fn a_planned_start_is_an_explicit_step() {
    let sc = Scenario::load(std::path::Path::new(FROM_REST)).unwrap();
    let mut setup = sc.setup(FROM_REST).unwrap();
    assert!(setup.needs_plan);
    let notes_before = setup.notes.len();
    let start_before = setup.system.initial_state();
    let mut iterations = Vec::new();
    sc.plan_start(FROM_REST, &mut setup, |k, excess| {
        iterations.push((k, excess))
    })
    .unwrap();
    assert!(!setup.needs_plan);
    assert!(!iterations.is_empty(), "the planner reports each iteration");
    assert_eq!(setup.notes.len(), notes_before + 1);
    assert!(setup.notes.last().unwrap().contains("spin-up planned"));
    assert_ne!(
        setup.system.initial_state(),
        start_before,
        "the plan moves the start"
    );
    // planning again is a no-op, and setup_planned gives the same setup in one call
    let again = sc.setup_planned(FROM_REST, |_, _| {}).unwrap();
    sc.plan_start(FROM_REST, &mut setup, |_, _| panic!("planned twice"))
        .unwrap();
    assert_eq!(again.system.initial_state(), setup.system.initial_state());
}
