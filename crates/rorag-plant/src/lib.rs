#![doc = include_str!("../README.md")]
#![no_std]
#![forbid(unsafe_code)]

mod config;
mod contact;
mod driver;
mod error;
mod forefoot;
mod plant;
mod thigh;

pub use config::{
    BodyConfig, GRAVITY_M_S2, MAX_SUB_STEP_S, MrDamperConfig, PlantConfig, PlantVariant,
    ShankConfig, StopConfig, THIGH_LENGTH_M,
};
pub use contact::{Contact, ContactDetector, ContactDetectorConfig, DetectedPhase};
pub use driver::{Driver, KneeReading};
pub use error::{PlantConfigError, Reason};
pub use forefoot::ForefootConfig;
pub use plant::{
    MAX_KNEE_RATE_RAD_S, MAX_SUB_STEPS, MAX_THIGH_ACCEL_DEG_S2, MAX_THIGH_RATE_DEG_S, Plant,
    PlantInput, PlantOutput, PlantState,
};
pub use thigh::{
    DIFFERENTIATOR_CUTOFF_HZ, DIFFERENTIATOR_DAMPING, ThighDifferentiator,
    ThighDifferentiatorState, ThighKinematics,
};
