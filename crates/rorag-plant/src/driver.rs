//! The plant driven from thigh-angle samples alone: what a real-time
//! simulator needs when it only has the walk's angle and the daemon's
//! current. One [`Driver`] per simulated leg: a causal
//! [`ThighDifferentiator`] for the thigh's rate and acceleration, a
//! [`ContactDetector`] for foot contact (unless the caller gives it), and the
//! plant's state.
//!
//! Per sample: [`Driver::knee`] is what the sensor reports now (the plant's
//! knee and axial load), then [`Driver::advance`] integrates the plant to the
//! next sample with the current that answered it. No allocation, bounded
//! work.

use crate::PlantConfig;
use crate::contact::{Contact, ContactDetector, ContactDetectorConfig, DetectedPhase};
use crate::error::PlantConfigError;
use crate::plant::{Plant, PlantInput, PlantOutput, PlantState};
use crate::thigh::{ThighDifferentiator, ThighDifferentiatorState, ThighKinematics};

/// What the plant's sensors read now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KneeReading {
    /// Knee angle, deg.
    pub knee_deg: f64,
    /// Knee rate, deg/s.
    pub knee_rate_deg_s: f64,
    /// Axial load on the pylon, N (0 in swing and on the bench).
    pub axial_load_n: f64,
}

/// A plant with its thigh differentiator, contact detector and state
/// (module docs).
#[derive(Clone, Copy, Debug)]
pub struct Driver {
    plant: Plant,
    state: PlantState,
    thigh: ThighDifferentiator,
    thigh_state: ThighDifferentiatorState,
    contact: ContactDetector,
    last: Option<PlantOutput>,
    kinematics: ThighKinematics,
    last_contact: Contact,
}

impl Driver {
    /// A driver for `cfg`, the knee straight and at rest, standing on the
    /// leg (the contact detector starts in stance).
    pub fn new(cfg: &PlantConfig) -> Result<Self, PlantConfigError> {
        let plant = Plant::new(cfg)?;
        Ok(Self {
            state: plant.initial_state(0.0),
            plant,
            thigh: ThighDifferentiator::default(),
            thigh_state: ThighDifferentiatorState::default(),
            contact: ContactDetector::new(
                &ContactDetectorConfig::default(),
                DetectedPhase::Stance,
            )?,
            last: None,
            kinematics: ThighKinematics::default(),
            last_contact: Contact::Stance,
        })
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// What the knee's sensors read now.
    pub fn knee(&self) -> KneeReading {
        KneeReading {
            knee_deg: self.state.knee_deg(),
            knee_rate_deg_s: self.state.knee_rate_deg_s(),
            axial_load_n: self.last.map_or(0.0, |o| o.axial_load_n),
        }
    }

    /// The contact the plant was given on the last step (the caller's, or
    /// the detector's).
    pub fn contact(&self) -> Contact {
        self.last_contact
    }

    /// The thigh's filtered kinematics of the last sample.
    pub fn thigh(&self) -> ThighKinematics {
        self.kinematics
    }

    /// Takes the thigh sample `thigh_deg`, `since_last_s` after the last
    /// one (0 for the first), and integrates the plant over `dt_s` with coil
    /// current `current_a`. `contact`: the caller's foot contact, or `None`
    /// for the thigh-only detector's.
    pub fn advance(
        &mut self,
        thigh_deg: f64,
        since_last_s: f64,
        current_a: f64,
        dt_s: f64,
        contact: Option<Contact>,
    ) -> PlantOutput {
        self.kinematics = self
            .thigh
            .update(&mut self.thigh_state, thigh_deg, since_last_s);
        let detected = self.contact.update(&self.kinematics, since_last_s);
        self.last_contact = contact.unwrap_or(detected);
        let out = self.plant.step(
            &mut self.state,
            &PlantInput {
                thigh: self.kinematics,
                current_a,
                contact: self.last_contact,
            },
            dt_s,
        );
        self.last = Some(out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PlantVariant;

    #[test]
    fn a_held_leg_stays_straight_and_a_free_one_swings() {
        for (current, swings) in [(2.0, false), (0.0, true)] {
            let mut d = Driver::new(&PlantConfig {
                variant: PlantVariant::Bench,
                ..PlantConfig::default()
            })
            .unwrap();
            let mut max: f64 = 0.0;
            for k in 0..3000 {
                let t = k as f64 * 0.001;
                let thigh = 10.0 + 25.0 * (2.0 * core::f64::consts::PI * t).sin();
                d.advance(
                    thigh,
                    if k == 0 { 0.0 } else { 0.001 },
                    current,
                    0.001,
                    None,
                );
                max = max.max(d.knee().knee_deg);
            }
            assert_eq!(max > 10.0, swings, "{current} A: knee up to {max} deg");
        }
    }
}
