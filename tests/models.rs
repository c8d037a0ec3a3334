//! The model-generic runtime: scenario files name their model, robots are given in the model's
//! own names, and models written only in `model/` run with control, figures and sweeps.
//!
//! Claims:
//! - the heading laws track on `two_link_offset` (head wheel at 0.3 of the head's length from
//!   the joint) as they do on the paper's robot: the closed-loop heading error obeys
//!   `e'' + d1 e' + d2 e = 0` whatever the wheel's place, because the laws take the dynamics
//!   from that model's generated kernels; with `d1 = d2 = 4` the bound after the 15 s transient
//!   is `(|e0| + (|e0'| + 2|e0|) t) exp(-2 t)`, about 1e-11; we assert 1e-6 (the integrator's
//!   tolerance is the floor);
//! - the same run with the paper's wheel place (`d_h = lambda_h / 2`) equals the two_link run;
//! - bad model names, parameters, coordinates and gaits are errors naming the key and line, and
//!   so is a parameter outside the range its model file declares;
//! - a kernel called by name (`model::call_kernel`, what the Python bindings use) gives the
//!   typed kernel's outputs bit for bit, in its descriptor's input and output order, and wrong
//!   names or lengths are errors naming them.

use shoal::dynamics::driver::run;
use shoal::scenario::{Scenario, ScenarioError};

fn scenario(src: &str) -> Scenario {
    Scenario::parse("test.toml", src).expect("parses")
}

const CIRCLE: &str = r#"
name = "offset-circle"
model = "two_link_offset"
duration = 40.0
output_interval = 0.05
rtol = 1e-10
atol = 1e-12
[platform]
kind = "driven"
[[robots]]
head = { mass = 2.0, length = 2.0, inertia = 2.0 }
tail = { mass = 1.0, length = 1.0, inertia = 0.25 }
joint = { kind = "spring", stiffness = 1.0, damping = 0.0, alpha0 = 0.5, alphadot0 = 0.0 }
params = { d_h = DH }
[controller]
kind = "heading"
law = "LAW"
alpha_hold = 0.5
d1 = 4.0
d2 = 4.0
epsilon = EPS
transient = 15.0
target = { kind = "ramp", rate = 1.0, offset = 0.0 }
"#;

fn circle(law: &str, d_h: f64, eps: f64) -> shoal::dynamics::driver::RunResult {
    let src = CIRCLE
        .replace("LAW", law)
        .replace("DH", &format!("{d_h:?}"))
        .replace("EPS", &format!("{eps:e}"));
    let sc = scenario(&src);
    let setup = sc.setup("test.toml").expect("valid");
    assert!(setup.notes.is_empty(), "{:?}", setup.notes);
    run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .expect("runs")
}

#[test]
fn heading_laws_track_with_the_head_wheel_off_the_midpoint() {
    for (law, eps) in [("heading_by_speed", 1e-12), ("task_priority", 1e-3)] {
        let res = circle(law, 0.6, eps);
        let rms = res.diagnostics.heading_rms_error.unwrap();
        let max = res.diagnostics.heading_max_error.unwrap();
        eprintln!("two_link_offset, d_h = 0.6, {law}: heading RMS {rms:e}, max {max:e}");
        assert!(
            rms <= 1e-6 && max <= 1e-6,
            "{law}: rms {rms:e}, max {max:e}"
        );
        assert!(res.diagnostics.max_constraint_residual <= 1e-9);
    }
}

#[test]
fn offset_model_at_the_midpoint_is_the_paper_robot() {
    let a = circle("heading_by_speed", 1.0, 1e-12);
    let file = "scenarios/paper/circle_by_speed.toml";
    let sc = Scenario::load(std::path::Path::new(file)).unwrap();
    let setup = sc.setup(file).unwrap();
    let b = run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .unwrap();
    assert_eq!(a.names, b.names);
    let (ya, yb) = (&a.samples.last().unwrap().y, &b.samples.last().unwrap().y);
    // different derivations of the same dynamics: equal to roundoff amplified over 40 s
    for (k, (u, v)) in ya.iter().zip(yb).enumerate() {
        let tol = 1e-6 * (1.0 + v.abs());
        assert!((u - v).abs() <= tol, "{}: {u} vs {v}", a.names[k]);
    }
}

#[test]
fn model_own_names_and_typical_values() {
    let sc = scenario(
        r#"
name = "sleigh"
model = "chaplygin_sleigh"
duration = 2.0
output_interval = 0.5
[platform]
kind = "fixed"
[[robots]]
params = { m = 2.0 }
initial = { theta = 0.3, v = 1.0, omega = 0.2 }
"#,
    );
    let setup = sc.setup("test.toml").unwrap();
    // I_c and a were not given: typical values, with a note each
    assert_eq!(setup.notes.len(), 2, "{:?}", setup.notes);
    assert!(setup.notes[0].contains("`I_c`"));
    let res = run(&setup.system, None, &setup.options, |_| {}).unwrap();
    assert_eq!(
        res.names,
        [
            "platform_x",
            "platform_y",
            "platform_vx",
            "platform_vy",
            "r0_x",
            "r0_y",
            "r0_theta",
            "r0_v",
            "r0_omega"
        ]
    );
    assert!(res.diagnostics.max_energy_drift_rel.unwrap() <= 1e-9);
}

fn error_of(src: &str) -> String {
    let sc = match Scenario::parse("test.toml", src) {
        Ok(sc) => sc,
        Err(e) => return e.to_string(),
    };
    match sc.setup("test.toml") {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => {
            assert!(matches!(
                e,
                ScenarioError::InvalidAt { .. } | ScenarioError::Invalid { .. }
            ));
            e.to_string()
        }
    }
}

#[test]
fn bad_names_are_located_errors() {
    let head = "name = \"x\"\nduration = 1.0\noutput_interval = 0.1\n";
    let platform = "[platform]\nkind = \"fixed\"\n";
    let cases = [
        (
            "model = \"nonesuch\"\n[[robots]]\n",
            "test.toml:4:9: in `model`: unknown model `nonesuch`",
        ),
        (
            "model = \"chaplygin_sleigh\"\n[[robots]]\nparams = { mass = 1.0 }\n",
            "test.toml:8:12: in `robots[0].params.mass`: model `chaplygin_sleigh` has no parameter `mass`",
        ),
        (
            "model = \"chaplygin_sleigh\"\n[[robots]]\ninitial = { alpha = 1.0 }\n",
            "in `robots[0].initial.alpha`: model `chaplygin_sleigh` has no coordinate or chart velocity `alpha`",
        ),
        (
            "model = \"chaplygin_sleigh\"\n[[robots]]\nprescribed = { theta = { amplitude = 1.0, frequency = 1.0 } }\n",
            "in `robots[0].prescribed.theta`",
        ),
        (
            "[[robots]]\nprescribed = { x = { amplitude = 1.0, frequency = 1.0 } }\n",
            "test.toml:7:16: in `robots[0].prescribed.x`",
        ),
        (
            "model = \"chaplygin_sleigh\"\n[[robots]]\nhead = { mass = 1.0, length = 1.0, inertia = 1.0 }\n",
            "the shorthand position/heading/head/tail/joint is for two_link-style models",
        ),
        (
            "[[robots]]\nparams = { k = nan }\n",
            "in `robots[0].params.k`: must be a finite number",
        ),
        (
            "[[robots]]\nprescribed = { alpha = { amplitude = 0.5, frequency = 1.0 } }\ninitial = { alpha = 0.1 }\n",
            "`alpha` is prescribed",
        ),
        // the ranges model/three_link.toml declares: masses and lengths positive
        (
            "model = \"three_link\"\n[[robots]]\nparams = { m1 = -2.0 }\n",
            "test.toml:8:12: in `robots[0].params.m1`: model `three_link`: parameter `m1`: -2 is outside the range the model declares (positive = true)",
        ),
        (
            "model = \"three_link\"\n[[robots]]\nparams = { l1 = 0.0 }\n",
            "in `robots[0].params.l1`: model `three_link`: parameter `l1`: 0 is outside the range the model declares (positive = true)",
        ),
        (
            "model = \"two_link\"\n[[robots]]\nparams = { J_t = -0.25 }\n",
            "parameter `J_t`: -0.25 is outside the range the model declares (min = 0)",
        ),
    ];
    for (body, want) in cases {
        // top-level keys of the case first, then the platform, then its [[robots]]
        let (top, robots) = body.split_at(body.find("[[robots]]").unwrap());
        let src = format!("{head}{top}{platform}{robots}");
        let msg = error_of(&src);
        assert!(msg.contains(want), "expected `{want}` in:\n{msg}");
    }
    // a top-level key written after [platform] belongs to the platform table: an error
    let src = "name = \"x\"\nduration = 1.0\noutput_interval = 0.1\n[platform]\nkind = \"fixed\"\nmodel = \"two_link\"\n[[robots]]\n";
    let msg = error_of(src);
    assert!(
        msg.contains("test.toml:4:1") && msg.contains("unknown field `model`"),
        "{msg}"
    );
    // a model without a platform cannot ride a free one
    let src = "name = \"x\"\nmodel = \"chaplygin_sleigh\"\nduration = 1.0\noutput_interval = 0.1\n[platform]\nkind = \"free\"\nmass = 1.0\n[[robots]]\n";
    assert!(error_of(src).contains("does not ride a platform"));
}

#[test]
fn new_models_run_and_sweep_from_the_cli() {
    let exe = env!("CARGO_BIN_EXE_shoal");
    let dir = std::env::temp_dir().join(format!("shoal-models-{}", std::process::id()));
    for f in ["sleigh", "three_link_gait", "three_link_gait_head"] {
        let out = dir.join(f);
        let st = std::process::Command::new(exe)
            .args(["run", &format!("scenarios/models/{f}.toml"), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        for file in [
            "trajectory.csv",
            "summary.json",
            "paths.svg",
            "animation.html",
        ] {
            assert!(out.join(file).is_file(), "{f}: no {file}");
        }
        let html = std::fs::read_to_string(out.join("animation.html")).unwrap();
        assert!(
            html.contains("wheels:[["),
            "{f}: the animation draws the model's wheels"
        );
    }
    let out = dir.join("sweep");
    let st = std::process::Command::new(exe)
        .args([
            "sweep",
            "scenarios/models/three_link_gait.toml",
            "--param",
            "robots.0.prescribed.a1.amplitude=0.3:0.6:3",
            "--metric",
            "r0_displacement",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.ends_with(",ok")), "{csv}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn kernels_called_by_name_equal_the_typed_kernels() {
    use shoal::generated::two_link as tl;
    use shoal::model::{call_kernel, model_named, KernelCallError};
    let m = model_named("two_link").unwrap();
    let p = tl::Params::TYPICAL;
    let input = tl::RegularSpringIn {
        x: 0.3,
        y: -1.2,
        theta: 0.7,
        alpha: 0.4,
        alphadot: -0.2,
        v: 1.1,
        Xddot: 0.5,
        Xdot: -0.3,
        Yddot: 0.25,
        Ydot: 0.9,
    };
    let want = tl::regular_spring(&p, &input);
    let info = m
        .descriptor()
        .kernels
        .iter()
        .find(|k| k.name == "regular_spring")
        .unwrap();
    assert_eq!(
        info.inputs,
        ["x", "y", "theta", "alpha", "alphadot", "v", "Xddot", "Xdot", "Yddot", "Ydot"]
    );
    let cols: Vec<Vec<f64>> = [0.3, -1.2, 0.7, 0.4, -0.2, 1.1, 0.5, -0.3, 0.25, 0.9]
        .iter()
        .map(|&v| vec![v, v])
        .collect();
    let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
    let got = call_kernel(m, "regular_spring", &p.to_vec(), &refs).unwrap();
    let typed = [
        want.alphaddot,
        want.vdot,
        want.xdot,
        want.ydot,
        want.thetadot,
        want.alphadot,
    ];
    assert_eq!(info.outputs.len(), typed.len());
    for (o, w) in got.iter().zip(typed) {
        assert_eq!(o.len(), 2);
        assert_eq!(o[0].to_bits(), w.to_bits());
        assert_eq!(o[1].to_bits(), w.to_bits());
    }
    // every kernel of every model answers by name with its declared number of outputs
    for model in shoal::model::all() {
        let d = model.descriptor();
        for k in d.kernels {
            let ones: Vec<Vec<f64>> = k.inputs.iter().map(|_| vec![0.3]).collect();
            let refs: Vec<&[f64]> = ones.iter().map(|c| c.as_slice()).collect();
            let out = call_kernel(*model, k.name, &d.typical(), &refs).unwrap();
            assert_eq!(out.len(), k.outputs.len(), "{}.{}", d.name, k.name);
        }
    }
    assert!(matches!(
        call_kernel(m, "nope", &p.to_vec(), &refs),
        Err(KernelCallError::NoKernel { .. })
    ));
    let e = call_kernel(m, "regular_spring", &p.to_vec(), &refs[..3]).unwrap_err();
    assert!(e.to_string().contains("takes 10 inputs"), "{e}");
    let short = [1.0, 2.0, 3.0];
    let mut bad = refs.clone();
    bad[1] = &short;
    let e = call_kernel(m, "regular_spring", &p.to_vec(), &bad).unwrap_err();
    assert!(e.to_string().contains("input `y` has 3 values"), "{e}");
    let e = call_kernel(m, "regular_spring", &[1.0], &refs).unwrap_err();
    assert!(e.to_string().contains("1 parameters given"), "{e}");
    assert!(model_named("nope")
        .unwrap_err()
        .to_string()
        .contains("two_link"));
}
