//! The scenario shorthand of two-link-style models: `position`, `heading`, `head`, `tail` and `joint` are names
//! for the model's own keys. The model file says what they mean (`[runtime.shorthand]`: which
//! parameters are each link's mass, length and inertia, which are the joint's stiffness and
//! damping, and which coordinate is the joint); `position` and `heading` are the runtime's
//! reference point and heading. Any model that declares a shorthand accepts it.

use super::{JointSpec, LinkSpec, RobotSpec};
use crate::dynamics::system::{Gait, Robot, SystemError};

/// One rigid link, in the shorthand's terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Mass \[kg\].
    pub mass: f64,
    /// Length \[m\].
    pub length: f64,
    /// Inertia about the midpoint [kg m^2].
    pub inertia: f64,
}

/// How the joint angle `alpha` evolves, in the shorthand's terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Joint {
    /// `alpha = amplitude cos(frequency t + phase)` [rad, rad/s, rad].
    Prescribed {
        amplitude: f64,
        frequency: f64,
        phase: f64,
    },
    /// Actuated: the joint's acceleration is set by a school controller; it starts at
    /// `alpha0`, `alphadot0` (spring and damping 0).
    Actuated { alpha0: f64, alphadot0: f64 },
    /// Passive torsional spring `k` [N m/rad] with damping `c` [N m s/rad].
    Spring {
        stiffness: f64,
        damping: f64,
        alpha0: f64,
        alphadot0: f64,
    },
}

/// Set a robot's link parameters, placement and joint from the shorthand.
pub fn set(
    robot: &mut Robot,
    position: Option<[f64; 2]>,
    heading: Option<f64>,
    head: Option<Link>,
    tail: Option<Link>,
    joint: Option<Joint>,
    given: &mut Vec<String>,
) -> Result<(), SystemError> {
    let d = robot.descriptor();
    let Some(sh) = d.shorthand else {
        return Err(SystemError::UnknownName {
            model: d.name,
            what: "[runtime.shorthand] for",
            name: "head/tail/joint".into(),
            have: "params, initial, prescribed".into(),
        });
    };
    let mut put = |robot: &mut Robot, i: usize, v: f64| {
        robot.params[i] = v;
        given.push(d.params[i].name.to_string());
    };
    for (idx, link) in [(sh.head, head), (sh.tail, tail)] {
        if let Some(l) = link {
            put(robot, idx[0], l.mass);
            put(robot, idx[1], l.length);
            put(robot, idx[2], l.inertia);
        }
    }
    let nq = d.coordinates.len();
    if let Some(p) = position {
        robot.initial[d.position[0]] = p[0];
        robot.initial[d.position[1]] = p[1];
    }
    if let (Some(h), Some(hc)) = (heading, d.heading) {
        robot.initial[hc] = h;
    }
    let jname = d.coordinates[sh.joint].name;
    match joint {
        None => {}
        Some(Joint::Prescribed {
            amplitude,
            frequency,
            phase,
        }) => {
            put(robot, sh.spring[0], 0.0);
            put(robot, sh.spring[1], 0.0);
            robot.prescribe(
                jname,
                Gait {
                    amplitude,
                    frequency,
                    phase,
                    offset: 0.0,
                    fourier: None,
                },
            )?;
        }
        Some(Joint::Actuated { alpha0, alphadot0 }) => {
            put(robot, sh.spring[0], 0.0);
            put(robot, sh.spring[1], 0.0);
            robot.actuate(jname, alpha0, alphadot0)?;
        }
        Some(Joint::Spring {
            stiffness,
            damping,
            alpha0,
            alphadot0,
        }) => {
            put(robot, sh.spring[0], stiffness);
            put(robot, sh.spring[1], damping);
            robot.initial[sh.joint] = alpha0;
            robot.initial[nq + sh.joint_velocity] = alphadot0;
        }
    }
    Ok(())
}

/// A robot of `model` from the shorthand (the model's file declares `[runtime.shorthand]`).
pub fn robot(
    model: &'static dyn crate::model::Model,
    position: [f64; 2],
    heading: f64,
    head: Link,
    tail: Link,
    joint: Joint,
) -> Result<Robot, SystemError> {
    let mut r = Robot::new(model)?;
    set(
        &mut r,
        Some(position),
        Some(heading),
        Some(head),
        Some(tail),
        Some(joint),
        &mut Vec::new(),
    )?;
    Ok(r)
}

/// A robot of `model` at its typical parameters and at the origin, with the given joint.
pub fn typical(
    model: &'static dyn crate::model::Model,
    joint: Joint,
) -> Result<Robot, SystemError> {
    let mut r = Robot::new(model)?;
    set(&mut r, None, None, None, None, Some(joint), &mut Vec::new())?;
    Ok(r)
}

/// Apply a `[[robots]]` entry's shorthand keys.
pub(super) fn apply(
    r: &RobotSpec,
    robot: &mut Robot,
    given: &mut Vec<String>,
) -> Result<(), String> {
    let any = r.position.is_some()
        || r.heading.is_some()
        || r.head.is_some()
        || r.tail.is_some()
        || r.joint.is_some();
    if !any {
        return Ok(());
    }
    let d = robot.descriptor();
    for (n, l) in [("head", r.head), ("tail", r.tail)] {
        if let Some(l) = l {
            let ok = [l.mass, l.length, l.inertia]
                .iter()
                .all(|v| v.is_finite() && *v > 0.0);
            if !ok {
                return Err(format!(
                    "{n}: mass, length and inertia must be positive and finite, got mass = {}, length = {}, inertia = {}",
                    l.mass, l.length, l.inertia
                ));
            }
        }
    }
    let link = |l: Option<LinkSpec>| {
        l.map(|l| Link {
            mass: l.mass,
            length: l.length,
            inertia: l.inertia,
        })
    };
    let joint = r.joint.as_ref().map(|j| match *j {
        JointSpec::Prescribed {
            amplitude,
            frequency,
            phase,
            ..
        } => Joint::Prescribed {
            amplitude,
            frequency,
            phase,
        },
        JointSpec::Actuated {
            alpha0, alphadot0, ..
        } => Joint::Actuated { alpha0, alphadot0 },
        JointSpec::Spring {
            stiffness,
            damping,
            alpha0,
            alphadot0,
        } => Joint::Spring {
            stiffness,
            damping,
            alpha0,
            alphadot0,
        },
    });
    let set_result = set(
        robot,
        r.position,
        r.heading,
        link(r.head),
        link(r.tail),
        joint,
        given,
    )
    .map_err(|e| {
        format!(
            "the shorthand position/heading/head/tail/joint is for two_link-style models; model `{}` does not have its names ({e}); use params, initial and prescribed",
            d.name
        )
    });
    set_result?;
    // a gait about a bent joint: `joint.offset` (the shorthand's `Joint` has none)
    if let Some(JointSpec::Prescribed {
        amplitude,
        frequency,
        phase,
        offset,
    }) = r.joint.as_ref()
    {
        let (amplitude, frequency, phase, offset) = (*amplitude, *frequency, *phase, *offset);
        if offset != 0.0 {
            let sh = d.shorthand.expect("set() checked the shorthand");
            robot
                .prescribe(
                    d.coordinates[sh.joint].name,
                    Gait {
                        amplitude,
                        frequency,
                        phase,
                        offset,
                        fourier: None,
                    },
                )
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}
