//! shoal runtime.
pub mod generated {
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}
