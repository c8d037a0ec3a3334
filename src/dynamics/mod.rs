//! The system (platform and robots), its right-hand side, the integrator and the driver.
pub mod adams;
pub mod dop853;
pub mod driver;
pub mod integrator;
pub mod plan;
pub mod system;
