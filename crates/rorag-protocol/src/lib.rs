//! The IPC contract of RORAG over iceoryx2 0.10: the `#[repr(C)]` payloads
//! ([`payload`]), the service names of an instance ([`names`]), the one
//! function that opens every service with the documented settings
//! ([`services::Services::open`]), the iceoryx2 domain they live in
//! ([`domain`]: a directory of the service user's), the clock samples are
//! stamped with ([`clock`]), and the latency histogram behind every
//! status's quantiles ([`latency`]). `docs/PROTOCOL.md` is the
//! human-readable form.
//!
//! This crate is what a sensor or actuator bridge, `rorag sim`, the tests
//! and the benches depend on: iceoryx2, libc and the core's types, nothing
//! heavier (no clap, no mcap, no logging subscriber; serde only with the
//! `serde` feature, which the recorder uses for the status message).

pub mod clock;
pub mod domain;
pub mod latency;
pub mod names;
pub mod payload;
pub mod services;

pub use domain::{DEFAULT_ROOT_DIR, Domain, DomainError};
pub use names::{DEFAULT_INSTANCE, InstanceError, ServiceNames, validate_instance};
pub use payload::*;
pub use services::{DamperBridgeServices, ImuBridgeServices, IpcError, Services};
