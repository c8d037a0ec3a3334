//! The physical system: a translating platform and N two-link robots on it.
//!
//! State layout (all SI units): `[X, Y, Xdot, Ydot]` for the platform in the inertial frame,
//! then six entries per robot `[x, y, theta, alpha, alphadot, v]`, relative to the platform
//! (`v` is the tail wheel's forward speed). The right-hand side calls only generated kernels
//! and small closed-form algebra; a free platform costs O(N) per evaluation.

use crate::generated::two_link as tl;

/// Per-robot state entries.
pub const ROBOT_DOF: usize = 6;
/// Platform state entries.
pub const PLATFORM_DOF: usize = 4;

/// One rigid link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Mass [kg]; the paper's head has 2, its tail 1.
    pub mass: f64,
    /// Length [m]; the wheel sits at the midpoint. Paper: head 2, tail 1.
    pub length: f64,
    /// Inertia about the midpoint [kg m^2]; the paper uses `m lambda^2 / 4`.
    pub inertia: f64,
}

/// How the joint angle evolves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Joint {
    /// `alpha = amplitude cos(frequency t + phase)` [rad, rad/s, rad].
    Prescribed {
        amplitude: f64,
        frequency: f64,
        phase: f64,
    },
    /// Passive torsional spring `k` [N m/rad] with damping `c` [N m s/rad].
    Spring {
        stiffness: f64,
        damping: f64,
        alpha0: f64,
        alphadot0: f64,
    },
}

impl Joint {
    /// `(alpha, alphadot, alphaddot)` of a prescribed joint at time `t`.
    pub fn prescribed(&self, t: f64) -> Option<(f64, f64, f64)> {
        match *self {
            Joint::Prescribed {
                amplitude,
                frequency,
                phase,
            } => {
                let s = frequency * t + phase;
                Some((
                    amplitude * s.cos(),
                    -amplitude * frequency * s.sin(),
                    -amplitude * frequency * frequency * s.cos(),
                ))
            }
            Joint::Spring { .. } => None,
        }
    }
}

/// One robot and its initial placement on the platform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    /// Tail wheel position on the platform [m].
    pub position: [f64; 2],
    /// Tail link heading `theta` [rad].
    pub heading: f64,
    pub head: Link,
    pub tail: Link,
    pub joint: Joint,
}

impl Robot {
    /// The paper's robot: `m_t = lambda_t = 1`, `m_h = lambda_h = 2`, `J = m lambda^2 / 4`.
    pub fn paper(joint: Joint) -> Robot {
        Robot {
            position: [0.0, 0.0],
            heading: 0.0,
            head: Link {
                mass: 2.0,
                length: 2.0,
                inertia: 2.0,
            },
            tail: Link {
                mass: 1.0,
                length: 1.0,
                inertia: 0.25,
            },
            joint,
        }
    }

    /// Kernel parameters for this robot.
    pub fn params(&self) -> tl::Params {
        let (k, c) = match self.joint {
            Joint::Spring {
                stiffness, damping, ..
            } => (stiffness, damping),
            Joint::Prescribed { .. } => (0.0, 0.0),
        };
        tl::Params {
            m_h: self.head.mass,
            m_t: self.tail.mass,
            lambda_h: self.head.length,
            lambda_t: self.tail.length,
            J_h: self.head.inertia,
            J_t: self.tail.inertia,
            k,
            c,
        }
    }

    /// Initial `(alpha, alphadot)`.
    pub fn initial_joint(&self) -> (f64, f64) {
        match self.joint {
            Joint::Prescribed { .. } => {
                let (a, ad, _) = self.joint.prescribed(0.0).expect("prescribed");
                (a, ad)
            }
            Joint::Spring {
                alpha0, alphadot0, ..
            } => (alpha0, alphadot0),
        }
    }
}

/// The platform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Platform {
    /// Stationary.
    Fixed,
    /// Free to translate, mass [kg]; coupled to the robots by conservation of linear momentum.
    Free { mass: f64 },
    /// Its acceleration is an input (the controller's).
    Driven,
}

/// A robot's state, read from the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotState {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub alpha: f64,
    pub alphadot: f64,
    pub v: f64,
}

/// Derivatives of one robot's state and its reconstructed velocities.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotRates {
    pub xdot: f64,
    pub ydot: f64,
    pub thetadot: f64,
    pub alphadot: f64,
    pub alphaddot: f64,
    pub vdot: f64,
}

/// Platform plus robots.
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    pub platform: Platform,
    pub robots: Vec<Robot>,
    params: Vec<tl::Params>,
}

/// What a right-hand-side evaluation found besides the derivative.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlatformMotion {
    /// Platform acceleration [m/s^2].
    pub accel: [f64; 2],
}

impl System {
    pub fn new(platform: Platform, robots: Vec<Robot>) -> System {
        let params = robots.iter().map(Robot::params).collect();
        System {
            platform,
            robots,
            params,
        }
    }

    pub fn dim(&self) -> usize {
        PLATFORM_DOF + ROBOT_DOF * self.robots.len()
    }

    pub fn params(&self, i: usize) -> &tl::Params {
        &self.params[i]
    }

    /// Initial state: platform at rest at the origin, robots at rest relative to it (`v = 0`),
    /// joints at their initial angle and rate.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut y = vec![0.0; self.dim()];
        for (i, r) in self.robots.iter().enumerate() {
            let (a, ad) = r.initial_joint();
            let o = PLATFORM_DOF + ROBOT_DOF * i;
            y[o..o + ROBOT_DOF].copy_from_slice(&[
                r.position[0],
                r.position[1],
                r.heading,
                a,
                ad,
                0.0,
            ]);
        }
        y
    }

    /// Robot `i`'s state; prescribed joints take their exact value at `t`.
    pub fn robot_state(&self, t: f64, y: &[f64], i: usize) -> RobotState {
        let o = PLATFORM_DOF + ROBOT_DOF * i;
        let mut s = RobotState {
            x: y[o],
            y: y[o + 1],
            theta: y[o + 2],
            alpha: y[o + 3],
            alphadot: y[o + 4],
            v: y[o + 5],
        };
        if let Some((a, ad, _)) = self.robots[i].joint.prescribed(t) {
            s.alpha = a;
            s.alphadot = ad;
        }
        s
    }

    /// Rates of robot `i` on a platform with given velocity and acceleration (fixed or driven).
    pub fn robot_rates_given(
        &self,
        t: f64,
        s: &RobotState,
        i: usize,
        vel: [f64; 2],
        acc: [f64; 2],
    ) -> RobotRates {
        let p = &self.params[i];
        match self.robots[i].joint.prescribed(t) {
            Some((_, ad, add)) => {
                let o = tl::regular_prescribed(
                    p,
                    &tl::RegularPrescribedIn {
                        x: s.x,
                        y: s.y,
                        theta: s.theta,
                        alpha: s.alpha,
                        alphadot: ad,
                        v: s.v,
                        alphaddot: add,
                        Xdot: vel[0],
                        Ydot: vel[1],
                        Xddot: acc[0],
                        Yddot: acc[1],
                    },
                );
                RobotRates {
                    xdot: o.xdot,
                    ydot: o.ydot,
                    thetadot: o.thetadot,
                    alphadot: ad,
                    alphaddot: add,
                    vdot: o.vdot,
                }
            }
            None => {
                let o = tl::regular_spring(
                    p,
                    &tl::RegularSpringIn {
                        x: s.x,
                        y: s.y,
                        theta: s.theta,
                        alpha: s.alpha,
                        alphadot: s.alphadot,
                        v: s.v,
                        Xdot: vel[0],
                        Ydot: vel[1],
                        Xddot: acc[0],
                        Yddot: acc[1],
                    },
                );
                RobotRates {
                    xdot: o.xdot,
                    ydot: o.ydot,
                    thetadot: o.thetadot,
                    alphadot: s.alphadot,
                    alphaddot: o.alphaddot,
                    vdot: o.vdot,
                }
            }
        }
    }

    /// Coupling terms of robot `i` at platform velocity `vel`: its linear momentum, and its
    /// rates and momentum rate as affine functions of the platform acceleration.
    pub fn coupling(&self, t: f64, s: &RobotState, i: usize, vel: [f64; 2]) -> Coupling {
        let p = &self.params[i];
        match self.robots[i].joint.prescribed(t) {
            Some((_, ad, add)) => {
                let o = tl::coupling_prescribed(
                    p,
                    &tl::CouplingPrescribedIn {
                        x: s.x,
                        y: s.y,
                        theta: s.theta,
                        alpha: s.alpha,
                        alphadot: ad,
                        v: s.v,
                        alphaddot: add,
                        Xdot: vel[0],
                        Ydot: vel[1],
                    },
                );
                Coupling {
                    momentum: [o.p_Xdot, o.p_Ydot],
                    dp0: [o.dp_Xdot_0, o.dp_Ydot_0],
                    dp_da: [
                        [o.dp_Xdot_Xddot, o.dp_Xdot_Yddot],
                        [o.dp_Ydot_Xddot, o.dp_Ydot_Yddot],
                    ],
                    alphaddot: [add, 0.0, 0.0],
                    vdot: [o.vdot_0, o.vdot_Xddot, o.vdot_Yddot],
                    qdot: [o.xdot, o.ydot, o.thetadot],
                    alphadot: ad,
                }
            }
            None => {
                let o = tl::coupling_spring(
                    p,
                    &tl::CouplingSpringIn {
                        x: s.x,
                        y: s.y,
                        theta: s.theta,
                        alpha: s.alpha,
                        alphadot: s.alphadot,
                        v: s.v,
                        Xdot: vel[0],
                        Ydot: vel[1],
                    },
                );
                Coupling {
                    momentum: [o.p_Xdot, o.p_Ydot],
                    dp0: [o.dp_Xdot_0, o.dp_Ydot_0],
                    dp_da: [
                        [o.dp_Xdot_Xddot, o.dp_Xdot_Yddot],
                        [o.dp_Ydot_Xddot, o.dp_Ydot_Yddot],
                    ],
                    alphaddot: [o.alphaddot_0, o.alphaddot_Xddot, o.alphaddot_Yddot],
                    vdot: [o.vdot_0, o.vdot_Xddot, o.vdot_Yddot],
                    qdot: [o.xdot, o.ydot, o.thetadot],
                    alphadot: s.alphadot,
                }
            }
        }
    }

    /// Right-hand side. `control` is the platform acceleration for a driven platform
    /// (ignored otherwise). Returns the platform acceleration used.
    pub fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64], control: [f64; 2]) -> PlatformMotion {
        let vel = [y[2], y[3]];
        dy[0] = vel[0];
        dy[1] = vel[1];
        let accel = match self.platform {
            Platform::Fixed | Platform::Driven => {
                let (vel, acc) = if self.platform == Platform::Fixed {
                    ([0.0; 2], [0.0; 2])
                } else {
                    (vel, control)
                };
                if self.platform == Platform::Fixed {
                    dy[0] = 0.0;
                    dy[1] = 0.0;
                }
                for i in 0..self.robots.len() {
                    let s = self.robot_state(t, y, i);
                    let r = self.robot_rates_given(t, &s, i, vel, acc);
                    write_rates(dy, i, &r);
                }
                acc
            }
            Platform::Free { mass } => {
                // d/dt (M V + sum_i p_i) = 0 with dp_i/dt = dp0_i + G_i A: (M I + sum G_i) A = -sum dp0_i
                let mut g = [[mass, 0.0], [0.0, mass]];
                let mut f = [0.0; 2];
                let mut cs = Vec::with_capacity(self.robots.len());
                for i in 0..self.robots.len() {
                    let s = self.robot_state(t, y, i);
                    let c = self.coupling(t, &s, i, vel);
                    for (a, (fa, ga)) in f.iter_mut().zip(g.iter_mut()).enumerate() {
                        *fa -= c.dp0[a];
                        ga[0] += c.dp_da[a][0];
                        ga[1] += c.dp_da[a][1];
                    }
                    cs.push(c);
                }
                let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
                let acc = [
                    (f[0] * g[1][1] - g[0][1] * f[1]) / det,
                    (g[0][0] * f[1] - g[1][0] * f[0]) / det,
                ];
                for (i, c) in cs.iter().enumerate() {
                    let r = c.rates(acc);
                    write_rates(dy, i, &r);
                }
                acc
            }
        };
        dy[2] = accel[0];
        dy[3] = accel[1];
        PlatformMotion { accel }
    }

    /// Total linear momentum of platform and robots [kg m/s] (inertial frame).
    pub fn momentum(&self, t: f64, y: &[f64]) -> [f64; 2] {
        let vel = self.platform_velocity(y);
        let m = match self.platform {
            Platform::Free { mass } => mass,
            _ => 0.0,
        };
        let mut p = [m * vel[0], m * vel[1]];
        for i in 0..self.robots.len() {
            let s = self.robot_state(t, y, i);
            let c = self.coupling(t, &s, i, vel);
            p[0] += c.momentum[0];
            p[1] += c.momentum[1];
        }
        p
    }

    /// Platform velocity as the robots feel it.
    pub fn platform_velocity(&self, y: &[f64]) -> [f64; 2] {
        match self.platform {
            Platform::Fixed => [0.0, 0.0],
            _ => [y[2], y[3]],
        }
    }

    /// Reconstructed coordinate velocities of robot `i` (the rates do not depend on the
    /// platform acceleration).
    pub fn robot_qdot(&self, t: f64, y: &[f64], i: usize) -> [f64; 4] {
        let s = self.robot_state(t, y, i);
        let vel = self.platform_velocity(y);
        let r = self.robot_rates_given(t, &s, i, vel, [0.0; 2]);
        [r.xdot, r.ydot, r.thetadot, s.alphadot]
    }

    /// Total energy: kinetic (inertial frame) of robots and platform plus spring energy [J].
    pub fn energy(&self, t: f64, y: &[f64]) -> f64 {
        let vel = self.platform_velocity(y);
        let mut e = match self.platform {
            Platform::Free { mass } => 0.5 * mass * (vel[0] * vel[0] + vel[1] * vel[1]),
            _ => 0.0,
        };
        for i in 0..self.robots.len() {
            let s = self.robot_state(t, y, i);
            let qd = self.robot_qdot(t, y, i);
            let o = tl::energy(
                &self.params[i],
                &tl::EnergyIn {
                    x: s.x,
                    y: s.y,
                    theta: s.theta,
                    alpha: s.alpha,
                    xdot: qd[0],
                    ydot: qd[1],
                    thetadot: qd[2],
                    alphadot: qd[3],
                    Xdot: vel[0],
                    Ydot: vel[1],
                },
            );
            e += o.kinetic + o.potential;
        }
        e
    }

    /// Largest lateral wheel velocity over all robots [m/s].
    pub fn constraint_residual(&self, t: f64, y: &[f64]) -> f64 {
        let mut worst: f64 = 0.0;
        for i in 0..self.robots.len() {
            let s = self.robot_state(t, y, i);
            let qd = self.robot_qdot(t, y, i);
            let o = tl::residuals(
                &self.params[i],
                &tl::ResidualsIn {
                    x: s.x,
                    y: s.y,
                    theta: s.theta,
                    alpha: s.alpha,
                    xdot: qd[0],
                    ydot: qd[1],
                    thetadot: qd[2],
                    alphadot: qd[3],
                },
            );
            worst = worst.max(o.tail.abs()).max(o.head.abs());
        }
        worst
    }
}

fn write_rates(dy: &mut [f64], i: usize, r: &RobotRates) {
    let o = PLATFORM_DOF + ROBOT_DOF * i;
    dy[o] = r.xdot;
    dy[o + 1] = r.ydot;
    dy[o + 2] = r.thetadot;
    dy[o + 3] = r.alphadot;
    dy[o + 4] = r.alphaddot;
    dy[o + 5] = r.vdot;
}

/// One robot's coupling terms (see [`System::coupling`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Coupling {
    /// Linear momentum `dL/dXdot`, `dL/dYdot` [kg m/s].
    pub momentum: [f64; 2],
    /// Momentum rate at zero platform acceleration [N].
    pub dp0: [f64; 2],
    /// Momentum rate per unit platform acceleration [kg].
    pub dp_da: [[f64; 2]; 2],
    /// `alphaddot` as `[at zero, per Xddot, per Yddot]`.
    pub alphaddot: [f64; 3],
    /// `vdot` as `[at zero, per Xddot, per Yddot]`.
    pub vdot: [f64; 3],
    /// Reconstructed `xdot, ydot, thetadot`.
    pub qdot: [f64; 3],
    pub alphadot: f64,
}

impl Coupling {
    /// Rates at platform acceleration `a`.
    pub fn rates(&self, a: [f64; 2]) -> RobotRates {
        RobotRates {
            xdot: self.qdot[0],
            ydot: self.qdot[1],
            thetadot: self.qdot[2],
            alphadot: self.alphadot,
            alphaddot: self.alphaddot[0] + self.alphaddot[1] * a[0] + self.alphaddot[2] * a[1],
            vdot: self.vdot[0] + self.vdot[1] * a[0] + self.vdot[2] * a[1],
        }
    }
}
