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
//! - without limits nothing changes (the paper regression and heading-law tests cover the
//!   unlimited laws).

use shoal::scenario::Scenario;
use shoal::sim::run;

const LIMITED: &str = "scenarios/limits/circle_limited.toml";

fn limited(duration: f64) -> String {
    std::fs::read_to_string(LIMITED)
        .unwrap()
        .replace("duration = 40.0", &format!("duration = {duration}"))
        .replace("output_interval = 0.05", "output_interval = 0.01")
        .replace("transient = 15.0", "transient = 0.0")
}

#[test]
fn the_limits_hold_along_the_trajectory() {
    let sc = Scenario::parse("limited.toml", &limited(2.0)).unwrap();
    let setup = sc.setup("limited.toml").unwrap();
    let res = run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .unwrap();
    assert!(res.stopped.is_none());
    let (amax, vmax, half) = (20.0, 5.0, 10.0);
    let slack = 1.0 + 1e-9;
    let mut prev: Option<&shoal::sim::Sample> = None;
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
    assert!(d.saturated_seconds.unwrap() > 0.0);
    assert!(d.peak_demand.unwrap() > amax);
    assert!(d.max_platform_speed <= vmax * slack);
    assert!(d.max_platform_offset[0] <= half * slack && d.max_platform_offset[1] <= half * slack);
}

#[test]
fn a_robot_that_leaves_the_platform_stops_the_run() {
    // the circle's robot rolls about 1.5 m from its start within seconds: a 6 m x 6 m platform (the head reaches 2.3 m from the tail wheel)
    let src = limited(10.0).replace(
        "workspace = [20.0, 20.0]",
        "workspace = [20.0, 20.0]\nsize = [6.0, 6.0]",
    );
    let sc = Scenario::parse("small.toml", &src).unwrap();
    let setup = sc.setup("small.toml").unwrap();
    let res = run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .unwrap();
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
        let e = Scenario::parse("bad.toml", &src)
            .and_then(|sc| sc.setup("bad.toml").map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains(why), "{from} -> {to}: {e}");
    }
}
