//! Stopping dead at every point of a stride, in closed loop on the walking
//! plant (docs/PLANT.md): the knee the damper command produces must hold
//! its wearer. Each real walk, calibrated on its first 15 s as `rorag
//! evaluate` does, is frozen at 24 points of one stride after 20 s (the
//! angles held for 3 s, the foot's contact kept as it was at the stop: a
//! wearer who stops in stance stands on the leg, one who stops in swing
//! stands on the other). The `rorag` law, with and without a load cell,
//! must then
//!
//! - never let a loaded knee buckle (stance flexion beyond 25 deg, or a
//!   loaded knee still flexing 0.3 s after loading: the closed-loop
//!   metrics' definition), and
//! - keep a knee that is loaded during the stop within 5 deg of where it
//!   was when the stop began.

use rorag_analysis::calibrate::calibrate;
use rorag_analysis::closed_loop::{ContactTiming, LoadCell, contact_of_scenario, simulate};
use rorag_analysis::metrics::closed_loop_metrics;
use rorag_cli::closed_loop::WalkEvents;
use rorag_core::{DamperLaw, Generator};
use rorag_plant::{Plant, PlantConfig, PlantVariant};
use rorag_suite::{load_csv, real_walks};

/// Stops per stride.
const STOPS: u32 = 24;
/// Calibration window, s (as `rorag evaluate`).
const CALIBRATION_S: f64 = 15.0;
/// The first stop, s.
const FIRST_STOP_S: f64 = 20.0;
/// How long each stop is held, s: longer than the gait state needs to
/// call it standing (a stride or so) and than any stance of the walks.
const HOLD_S: f64 = 3.0;
/// Largest motion of a loaded knee during a stop, deg.
const MAX_STOPPED_MOTION_DEG: f64 = 5.0;

#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn a_stop_anywhere_in_the_stride_never_buckles_or_moves_a_loaded_knee() {
    let (mut runs, mut loaded_stops, mut most_moved) = (0, 0, 0.0_f64);
    for path in real_walks() {
        let walk = load_csv(&path).unwrap();
        let knee = walk.knee_deg.clone().expect("the real walks have knees");
        let cal = calibrate(&walk.window(0.0, CALIBRATION_S).as_core(), None).unwrap();
        let stride = cal.gait.cycle_time_s;
        let events = WalkEvents::beside(&path).unwrap();
        assert!(
            !events.heel_strikes_s.is_empty(),
            "{}: the stops need the walk's events",
            path.display()
        );
        let dt = walk.t_s[1] - walk.t_s[0];
        let plant = Plant::new(&PlantConfig {
            variant: PlantVariant::Walk,
            ..PlantConfig::default()
        })
        .unwrap();
        for k in 0..STOPS {
            let ts = FIRST_STOP_S + stride * f64::from(k) / f64::from(STOPS);
            let i = walk.t_s.partition_point(|&t| t < ts);
            assert!(i > 1 && i < walk.t_s.len(), "{}: too short", path.display());
            // The walk up to the stop, then its last sample held.
            let mut t: Vec<f64> = walk.t_s[..i].to_vec();
            let mut thigh: Vec<f64> = walk.thigh_deg[..i].to_vec();
            let mut wearer: Vec<f64> = knee[..i].to_vec();
            let mut source = t.clone();
            let held = (HOLD_S / dt).round() as usize;
            for j in 1..=held {
                t.push(walk.t_s[i - 1] + j as f64 * dt);
                thigh.push(walk.thigh_deg[i - 1]);
                wearer.push(knee[i - 1]);
                source.push(walk.t_s[i - 1]);
            }
            let contact = contact_of_scenario(&events.heel_strikes_s, &events.toe_offs_s, &source);
            for cell in [LoadCell::Fitted, LoadCell::Absent] {
                let mut cfg = cal.config();
                cfg.damper.law = DamperLaw::Rorag;
                let mut g = Generator::new(&cfg).unwrap();
                let rows = simulate(
                    &mut g,
                    &plant,
                    &t,
                    &thigh,
                    &wearer,
                    ContactTiming::PerRow(&contact),
                    cell,
                )
                .unwrap();
                let name = format!("{} / stop at {ts:.2} s / {cell:?}", path.display());
                let m = closed_loop_metrics(
                    &rows,
                    CALIBRATION_S,
                    cfg.damper.i_max_a,
                    PlantConfig::default().damper.coil_resistance_ohm,
                );
                assert_eq!(m.buckles, 0, "{name}: {} buckles", m.buckles);
                // During the stop, a loaded knee stays where the stop found it.
                let at_stop = rows[i - 1].knee_plant_deg;
                let loaded: Vec<f64> = rows[i..]
                    .iter()
                    .filter(|r| r.load_fraction > 0.0 && !r.pre_swing)
                    .map(|r| (r.knee_plant_deg - at_stop).abs())
                    .collect();
                loaded_stops += usize::from(!loaded.is_empty());
                let moved = loaded.iter().copied().fold(0.0, f64::max);
                most_moved = most_moved.max(moved);
                assert!(
                    moved < MAX_STOPPED_MOTION_DEG,
                    "{name}: the loaded knee moved {moved:.1} deg from {at_stop:.1} deg"
                );
                runs += 1;
            }
        }
    }
    println!(
        "{runs} stops, {loaded_stops} with the knee loaded; the most a loaded knee moved: {most_moved:.2} deg"
    );
    assert!(runs == 0 || loaded_stops > runs / 4, "few stops are loaded");
    assert!(runs > 0 || real_walks().is_empty());
}
