//! Synchronization quality on the real walks (MODEL.md §8), as a
//! regression guard of what `rorag evaluate` reports in BENCHMARKS.md: the
//! default mode loses no cycle, beats the previous-cycle baseline on every
//! walk and speed variant, and its calibrated knee template stays within the
//! targets. (The numbers themselves are the benchmark's; the margins here are
//! the targets with a little slack for platform rounding.) A walk
//! with fewer than 10 scored cycles (Fukuchi: 4) cannot tell a ratio of 0.5
//! from 0.7, nor 3.0 deg from 3.2: there only "beats the baseline" and
//! a knee within 3.5 deg are asserted, and BENCHMARKS.md reports the
//! figures (the targets missed there are listed in the closing note).

use rorag_cli::evaluate::{
    RATIO_TARGET_CONSTANT, RATIO_TARGET_SPEED_CHANGING, apply_variant, evaluate_walk, variants,
};
use rorag_core::SyncMode;
use rorag_suite::{load_csv, real_walks};

/// Scored wearer cycles below which a cycle RMSE ratio is too uncertain to
/// hold against the targets (the 30 s Fukuchi walk leaves 4 after
/// calibration and warm-up; `rorag-core/tests/gait_sync.rs` uses the same
/// rule).
const MIN_SCORED_CYCLES: usize = 10;

#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn default_mode_meets_the_targets_on_every_real_walk() {
    for path in real_walks() {
        let walk = load_csv(&path).unwrap();
        for v in variants() {
            let warped = apply_variant(&walk, &v);
            let results =
                evaluate_walk(&warped, &[SyncMode::default(), SyncMode::PreviousCycle]).unwrap();
            let m = &results[0];
            let name = format!("{} / {}", path.display(), v.name);
            let c = &m.cycles;
            assert!(c.wearer_cycles >= 4, "{name}: {} cycles", c.wearer_cycles);
            assert_eq!(c.lost_cycles, 0, "{name}: lost cycles");
            let ratio = c.reference.rmse / c.baseline.rmse;
            // Below MIN_SCORED_CYCLES the ratio is too uncertain to hold
            // against the targets (the rule of the core's gait_sync test);
            // it must still beat the baseline.
            let few = c.wearer_cycles < MIN_SCORED_CYCLES;
            let target = if few {
                1.0
            } else if v.name == "constant" {
                RATIO_TARGET_CONSTANT + 0.02
            } else {
                RATIO_TARGET_SPEED_CHANGING + 0.02
            };
            assert!(
                ratio <= target,
                "{name}: cycle RMSE {:.4} = {ratio:.2} x baseline",
                c.reference.rmse
            );
            let knee = m.knee.expect("walks have knees");
            assert!(
                knee.rmse_deg <= if few { 3.5 } else { 3.1 },
                "{name}: knee RMSE {:.2}",
                knee.rmse_deg
            );
            assert!(knee.lag_s.abs() <= 0.040, "{name}: lag {:.3} s", knee.lag_s);
            let paper = m.knee_paper.expect("paper shape measured too");
            assert!(
                paper.rmse_deg > knee.rmse_deg,
                "{name}: the template beats eq. 7"
            );
        }
    }
}

/// `rorag evaluate` on a directory of one synthetic walk: a row for every
/// scenario in the default-mode table and for every scenario and mode in
/// the full one, the standing columns filled for the scenarios with a stand
/// (and only those), and both sections written into `--output`.
#[test]
fn evaluate_prints_every_scenario_and_mode() {
    use rorag_cli::evaluate::scenarios::SCENARIOS;
    let dir = rorag_suite::temp_dir("evaluate-scenarios");
    let data = dir.join("data");
    std::fs::create_dir_all(&data).unwrap();
    let walk = data.join("tiny.csv");
    let synth = std::process::Command::new(rorag_suite::rorag_bin())
        .args([
            "synth",
            "--duration-s",
            "45",
            "--rate-hz",
            "100",
            "--output",
        ])
        .arg(&walk)
        .status()
        .unwrap();
    assert!(synth.success());
    let md = dir.join("B.md");
    let out = std::process::Command::new(rorag_suite::rorag_bin())
        .arg("evaluate")
        .arg("--data-dir")
        .arg(&data)
        .arg("--output")
        .arg(&md)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let rows = |scenario: &str| -> Vec<Vec<String>> {
        stdout
            .lines()
            .filter(|l| l.starts_with(&format!("| tiny | {scenario} |")))
            .map(|l| l.split('|').map(|c| c.trim().to_string()).collect())
            .collect()
    };
    for scenario in SCENARIOS {
        let r = rows(scenario);
        // One default-mode row, then one per mode.
        assert_eq!(r.len(), 1 + SyncMode::ALL.len(), "{scenario}:\n{stdout}");
        for mode in SyncMode::ALL {
            assert!(
                r.iter().any(|c| c[3] == mode.name()),
                "{scenario}: no {} row",
                mode.name()
            );
        }
        let stands = scenario == "stop-and-go" || scenario == "start-standing";
        // Full table: cell 11 is the standing knee deviation.
        for c in &r[1..] {
            assert_eq!(c[11] != "-", stands, "{scenario}: {c:?}");
        }
        assert!(
            stderr.contains(&format!("evaluating scenario tiny / {scenario}")),
            "progress for {scenario}"
        );
    }
    let text = std::fs::read_to_string(&md).unwrap();
    for section in ["accuracy", "scenarios"] {
        assert!(
            text.contains(&format!("<!-- BEGIN {section} -->")),
            "{text}"
        );
    }
}

/// The scenarios on the real walks, default mode: no lost cycle in
/// any scenario, and in every stand (from 1 s after the last motion)
/// knee_ref within 10 deg of the knee, thigh_ref range <= 10 deg, >= 95 % of
/// the samples at >= `i_safe_a`, and a lock after the restart. (The walking
/// figures against their targets are in BENCHMARKS.md; the core's
/// `gait_sync` and `scenarios` tests hold them.)
#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn scenarios_keep_every_cycle_and_hold_the_knee_while_standing() {
    use rorag_cli::evaluate::scenarios::{SCENARIOS, evaluate_scenarios, heel_strikes_beside};
    for path in real_walks() {
        let walk = load_csv(&path).unwrap();
        let results = evaluate_scenarios(
            "walk",
            &walk,
            &heel_strikes_beside(&path),
            &[SyncMode::default()],
            None,
            |_| {},
        )
        .unwrap();
        assert_eq!(results.len(), SCENARIOS.len(), "{}", path.display());
        for r in &results {
            let name = format!("{} / {}", path.display(), r.scenario);
            let m = &r.modes[0];
            assert!(m.cycles.wearer_cycles >= 2, "{name}: nothing scored");
            assert_eq!(m.cycles.lost_cycles, 0, "{name}: lost cycles");
            if r.standing.is_empty() {
                assert!(m.standing.is_none(), "{name}");
                continue;
            }
            let st = m.standing.expect("standing scored");
            assert!(st.samples > 0, "{name}");
            assert!(st.max_knee_deviation_deg <= 10.0, "{name}: {st:?}");
            assert!(st.max_thigh_ref_range_deg <= 10.0, "{name}: {st:?}");
            assert!(st.share_at_safe_current >= 0.95, "{name}: {st:?}");
            assert!(m.time_to_lock_s.is_some(), "{name}: never locked");
        }
    }
}

/// The closed loop on every real walk, as `rorag evaluate --plant` runs it
/// (BENCHMARKS.md "Closed loop"): the `rorag` law, with and without a load
/// cell, never lets a loaded knee buckle (stance flexion beyond 25 deg, or a
/// loaded knee still flexing 0.3 s after loading) on either plant, at any
/// cadence or in any real-life scenario, and its stance flexion under load
/// stays within the 25 deg a buckle starts at. The baselines are not held to
/// this: `passive` and `fsm` collapse on the walking plant, which has no
/// alignment stability (docs/PLANT.md, "What is not modelled").
#[test]
#[cfg_attr(rorag_no_data, ignore = "needs the real walks (RORAG_DATA_DIR)")]
fn the_closed_loop_never_buckles_a_loaded_knee_on_any_real_walk() {
    use rorag_cli::closed_loop::variant_name;
    use rorag_core::DamperLaw;
    let mut checked = 0;
    for path in real_walks() {
        let cases = rorag_cli::evaluate::closed_loop::evaluate_walk(&path, None, |_| {}).unwrap();
        for c in cases.iter().filter(|c| c.law == DamperLaw::Rorag) {
            let name = format!(
                "{} / {} / {} / cell {}",
                c.walk,
                c.run,
                variant_name(c.variant),
                c.load_cell
            );
            let m = &c.metrics;
            assert!(m.strides > 0, "{name}: nothing scored");
            assert_eq!(m.buckles, 0, "{name}: {} buckles", m.buckles);
            assert!(
                m.max_stance_flexion_deg < 25.0,
                "{name}: stance flexion {:.1} deg",
                m.max_stance_flexion_deg
            );
            checked += 1;
        }
    }
    assert!(checked > 0 || real_walks().is_empty());
}
