//! `rorag sim --plant`: the simulated knee that answers the daemon.

use rorag_plant::{Contact, PlantOutput};

use super::Sensor;

/// What one tick's plant step did: the plant's report, the load fraction it
/// was given and the current it integrated with.
#[derive(Clone, Copy, Debug)]
pub(super) struct PlantStep {
    pub(super) output: PlantOutput,
    pub(super) load_fraction: f64,
    /// That contact was pre-swing (the foot on its forefoot).
    pub(super) pre_swing: bool,
    pub(super) current_a: f64,
}

/// A simulated knee answering the daemon ([`rorag_plant::Driver`]): per
/// tick it takes the newest command's current and integrates the plant over
/// one period on the walk's thigh; the knee it reaches is the next sample's.
pub(super) struct KneePlant {
    driver: rorag_plant::Driver,
    current_a: f64,
    pub(super) commands: u64,
    started: bool,
}

impl KneePlant {
    pub(super) fn new(
        variant: rorag_plant::PlantVariant,
        thigh_deg: &[f64],
    ) -> Result<Self, String> {
        let driver = rorag_plant::Driver::new(&rorag_analysis::closed_loop::plant_config_for_walk(
            variant, thigh_deg,
        ))
        .map_err(|e| format!("plant: {e}"))?;
        // Until the first command: the safe current the daemon starts with.
        let current_a = rorag_core::DamperConfig::default().i_safe_a;
        Ok(Self {
            driver,
            current_a,
            commands: 0,
            started: false,
        })
    }

    pub(super) fn step(&mut self, sensor: &Sensor, thigh_deg: f64, period_s: f64) -> PlantStep {
        if let Some(commands) = &sensor.commands {
            while let Ok(Some(c)) = commands.receive() {
                if c.damper_current_a.is_finite() {
                    self.current_a = c.damper_current_a;
                }
                self.commands += 1;
            }
        }
        let since = if self.started { period_s } else { 0.0 };
        self.started = true;
        let output = self
            .driver
            .advance(thigh_deg, since, self.current_a, period_s, None);
        let contact = self.driver.contact();
        PlantStep {
            output,
            load_fraction: contact.fraction(),
            pre_swing: matches!(contact, Contact::PreSwing { .. }),
            current_a: self.current_a,
        }
    }

    /// What the knee's sensors read now: angle, rate and the pylon's axial
    /// load (0 in swing and on the bench).
    pub(super) fn reading(&self) -> rorag_plant::KneeReading {
        self.driver.knee()
    }
}
