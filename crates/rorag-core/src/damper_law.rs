//! Damper laws (docs/MODEL.md §6): the coil current while the wearer walks,
//! from the knee reference, the measured knee and what the generator knows
//! of the gait. Standing, a missing knee and the safe state are decided
//! before a law is asked (the damper stage); a law only ever sees a walking
//! wearer and a usable knee angle.
//!
//! Three laws behind one interface ([`DamperLaw`]):
//!
//! - **`rorag`** (the default): the knee held while the leg bears weight, a
//!   tracking law on `knee_ref` while it does not. Every gain follows from
//!   the shank's inertia and the coil's time constant; nothing is tuned on a
//!   walk.
//! - **`passive`**: one constant current, like a hydraulic knee set once.
//! - **`fsm`**: the finite-state variable damping of commercial
//!   microprocessor knees: stance damping, swing-flexion damping above a
//!   target angle, extension damping near the end of swing.
//!
//! # Support: is the leg loaded?
//!
//! The phases of gait (Perry & Burnfield 2010, Gait Analysis: Normal and
//! Pathological Function, 2nd ed.), with the gait phase `p` 0 at heel
//! strike: the thigh moves back through stance to its peak extension near
//! 50 %, where the other heel strikes and the body's weight starts passing
//! to the other leg; pre-swing, on the forefoot, ends at toe-off (about
//! 62 %), and the sound knee flexes to about 40 deg in it. A knee held stiff
//! through pre-swing starts its swing with neither the flexion nor the
//! speed it needs, and then reaches the next heel strike still flexed.
//!
//! **Pre-swing**, the release cue: `p` within `[release_phase,
//! PRE_SWING_END_PHASE)` (default 0.3 to 0.75: past mid-stance, before
//! mid-swing) and the thigh swinging forward at more than twice
//! [`release_thigh_rate_deg_s`]: out of its peak extension and on its way
//! into swing (a sinusoidal thigh gets there 3.2 % of a stride after its
//! reversal); a wearer who stops at the reversal never gets there.
//!
//! **Stopping**, the re-hold cue: a released knee whose thigh, still behind
//! the middle of its swing ([`LawInput::thigh_centre_deg`]), has slowed by
//! half the release rate from its fastest since the release, or slows at
//! all while under 2.5 times the release rate (just released). A walking
//! thigh accelerates forward from its peak extension to about mid-swing, so
//! one that slows earlier is stopping, and its wearer is about to stand on
//! the leg. After a stop no pre-swing release follows until the next heel
//! strike or a thigh moving back.
//!
//! **Which thigh rate.** The release cues (pre-swing, and thigh-only's
//! release on flag `A`) read the first-order filtered thigh's rate
//! ([`LawInput::thigh_rate_deg_s`]): prompt, since every millisecond of
//! pre-swing the knee is held costs it flexion for the swing, and their
//! thresholds sit well above its noise (twice the release rate, 26 deg/s
//! for a 46 deg swing in 1.1 s, against 8 deg/s rms for 0.3 deg of white
//! sensor noise at 1 kHz) except right at the thigh's reversal, inside the
//! window, where an early release is still pre-swing. The hold cues
//! (stopping, still, landing) read the same rate low-passed once more
//! ([`LawInput::thigh_rate_smooth_deg_s`]: 1.0 deg/s rms for the same
//! noise): "slower than its fastest" and "slowing at all" compare samples,
//! and on the prompt rate noise alone makes them true, holding a swinging
//! knee (the closed loop on a synthetic walk with 0.1 deg of noise at
//! 1 kHz swung 11 deg instead of 54). The price is one filter lag: a dead
//! stop just after the release shows within 0.96 of the thigh filter's
//! time constant (the smooth rate `r (1 + x) e^-x` down to 3/4, 25.5 ms at
//! 6 Hz), and a still thigh is still once the smooth rate has settled.
//!
//! With an axial load (`axial_load_n` finite, the pylon's load cell):
//! loaded above `load_on_n`; unloaded below half of it (hysteresis against
//! a noisy cell), or on the pre-swing cue while the cell still reads the
//! weight that is passing to the other leg, or earlier, at the thigh's peak
//! extension (its prompt rate past minus the release rate, inside the
//! pre-swing window) once the cell reads less than
//! [`WEIGHT_LEAVING_FRACTION`] of the stance's peak: the weight is leaving
//! for the other leg, and the knee gets the pre-swing flexion a sound knee
//! has by toe-off. A knee released that way is
//! held again on the stopping cue, and on a heel strike or a thigh moving
//! back (on both rates: the smooth one is still past the extension's
//! threshold for a filter lag after such a release) if the cell never read
//! the toe-off (a cell stuck high must not
//! leave the knee released into the next stance); once the cell reads less
//! than half of `load_on_n` (toe-off) the next loading holds it.
//!
//! Thigh-only: loaded from the heel strike (the phase wraps from near 1 to
//! near 0), on a thigh still for [`still_hold_s`] (a tenth of a stride,
//! longer than a walking thigh ever dwells at a turning point: a wearer who
//! stops dead, even with the foot in the air, is about to stand on it), on
//! a thigh moving back faster than the release rate (the foot lands as the
//! thigh reverses from its peak flexion, and the gait phase's heel strike
//! may come a few samples after the ground's), and on the stopping cue.
//! Released on the pre-swing cue, or, inside the same window, once flag `A`
//! says the wearer's thigh has left its stance half while it swings forward
//! (the hysteresis of a quarter swing: a thigh that accelerated too gently
//! for the cue).
//!
//! # The `rorag` law
//!
//! ```text
//! loaded, or landing low in the swing, the knee not extending:  i = max(i_track, i_stop, i_stance)
//! the same in the landing window, the knee extending:          i = max(i_track, i_stop, i_brake)
//! otherwise:                                                   i = max(i_track, i_stop)
//! landing = p >= 0.87 or p < 0.1 (terminal swing, loading response),  low = knee < knee_peak / 2
//! i_brake = the largest i since the knee started extending in the landing window (0 once held)
//! e       = knee_ref - knee,  e' = knee_ref' - knee'            [rad, rad/s]
//! tau_d   = I (K^2/4 (e + T e') + K e')                          I = shank inertia about the knee
//! i_track = smallest i with tau_y(i) + c(i) |knee'| >= |tau_d|   if tau_d knee' < 0 (the damper can resist)
//!         = i_min                                                otherwise (it cannot push), or the reference
//!                                                                already moves the other way
//! i_stop  = smallest i with tau_y(i) + c(i) knee' >= I knee'^2 / (2 d) + tau_n,   while the knee flexes
//!           d = max(knee_peak - knee - T knee', T knee'),  tau_n = m r (g sin(thigh - knee) - s L_t thigh'^2 sin knee)
//!           s = 1 with the thigh past the centre of its swing, else 0
//! T = tau_coil + 1 / (2 pi knee_cutoff_hz),   K = pi / (6 T)
//! ```
//!
//! `tau_d` is the torque a critically damped tracking loop would apply to a
//! shank of inertia `I`. A damper can only take energy out, so only the
//! part of `tau_d` that opposes the knee's motion is asked for, through the
//! Bingham model's inverse
//! ([`crate::mr_damper::BinghamModel::current_for_resistance_a`]).
//!
//! ## Gains
//!
//! The law acts on the knee through two lags: the coil (a first-order lag
//! of time constant `tau_coil`, the current behind the command) and the
//! knee filter (first order at `knee_cutoff_hz`, the measured rate behind
//! the knee's). Their sum `T` (31 ms with the defaults, 15 ms + 16 ms) is
//! what the loop cannot see. The inner loop is a velocity loop: torque
//! `I K e'` on an inertia `I` is an integrator of crossover `K`, and the
//! two lags cost it `atan(K tau_coil) + atan(K tau_filter)`, about `K T`,
//! of phase at the crossover. `K = pi / (6 T)` spends 30 deg there and
//! keeps a 60 deg phase margin (17 rad/s with the defaults): a margin well
//! below that is what makes a brake chatter between 0 and `i_max`, since
//! every overshoot is braked late and then held. The position gain `K^2 / 4`
//! makes the loop critically damped (`s^2 + K s + K^2/4 = (s + K/2)^2`).
//! The error is predicted `T` ahead at its present rate (`e + T e'`): what
//! the lags hide, to first order. The delay the closed loop reaches is
//! measured, not assumed: `rorag evaluate --plant`.
//!
//! ## What the tracking loop does not brake
//!
//! - Near the top of the swing (the reference in the upper half of its
//!   swing, above `knee_peak / 2`), a knee the reference has already turned
//!   away from (the two rates of opposite sign): gravity is about to reverse
//!   it. Braked, its measured rate (a filter's lag behind) keeps the brake
//!   on as it stops, and the yield torque then holds it where it stopped,
//!   at the top of the swing, while the reference extends without it.
//!   Lower down the same signs mean the opposite: in terminal swing a knee
//!   that flexes again while the reference extends is the shank swinging
//!   back as the thigh decelerates, and nothing turns it before the heel
//!   strikes; braked, it lands as straight as it was when it turned, where
//!   body weight has the least lever on it.
//! - A loaded knee that extends: extension is the safe direction, and a
//!   knee held while it still extends at heel strike lands flexed, where
//!   body weight has a lever on it.
//!
//! ## The swing-flexion stop
//!
//! The pre-swing gives the shank more speed than a linear loop with a
//! 60 deg margin can take out before the reference's peak (`knee_peak`,
//! `knee_offset + Ak4`, known from calibration): a knee flexing at `w`
//! stops within `d` under a resistance `I w^2 / (2 d)` (its kinetic energy
//! over the distance), `d` counted from where the knee will be once the
//! lags `T` have passed. `i_stop` asks for that much, less what gravity and
//! the thigh's swing already put against the flexion (`tau_n`,
//! [`natural_torque_nm`]: with it the knee is braked later and harder, and
//! swings higher). With less room than the lags cover, or past the peak, it
//! stops the knee within the lags' distance `T knee'` rather than at once:
//! all of the damper there holds the knee where it stops, at the top of its
//! swing, while the reference extends.
//!
//! From terminal swing ([`TERMINAL_SWING_PHASE`], `p >= 0.87`) through
//! loading response ([`LOADING_RESPONSE_END_PHASE`], `p < 0.1`) a knee low
//! in its swing (under half of `knee_peak`) is treated as loaded before the
//! ground or the cell says so: it may extend, but any flexion, or rest,
//! meets `i_stance`. A knee still high in its swing is not held there: the
//! yield torque would keep it from extending, and it would land flexed.
//!
//! In that window an extending knee's brake only rises until the knee is
//! at rest and held (`i_brake`): the tracking law eases as the knee slows
//! onto the reference, and the hold comes when the filtered rate reports
//! rest, one knee-filter lag after the end stop; eased and raised again in
//! those tens of ms, the current would reverse twice a stride for nothing.
//! Once held, `i_brake` starts from nothing: a loaded knee that extends
//! after the hold is let extend.
//!
//! `i_stance` (default `i_max`) holds the loaded knee: at 2 A the default
//! damper's yield torque (50 N m) holds a 75 kg wearer's weight on a knee
//! flexed up to about 17 deg (docs/PLANT.md). Rising currents are never slew
//! limited, falling ones are (the damper stage): the knee is held at once
//! and released at the rate the coil can follow. Until the knee's rate can
//! be believed after a restart of its filter (a sensor gap, a knee angle
//! back after missing; [`crate::stage::conditioning::FilteredKnee::settled`])
//! the current is at least `i_safe_a`: a rate that restarts from zero would
//! otherwise read as a knee at rest and release it.

use crate::damper::{DamperConfig, DamperLaw};

/// What a law reads on one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawInput {
    /// Knee reference, deg.
    pub knee_ref_deg: f64,
    /// Its rate, deg/s.
    pub knee_ref_rate_deg_s: f64,
    /// Filtered knee angle, deg.
    pub knee_deg: f64,
    /// Its rate, deg/s.
    pub knee_rate_deg_s: f64,
    /// The knee reference's swing peak, deg: `knee_offset + Ak4`.
    pub knee_peak_deg: f64,
    /// Filtered thigh angle, deg (flexion positive).
    pub thigh_deg: f64,
    /// Centre of the wearer's thigh swing, deg: the thigh portrait's, stride
    /// by stride (the calibrated `At / 2 - ht` until its first turning
    /// points).
    pub thigh_centre_deg: f64,
    /// Filtered thigh rate, deg/s (flexion positive): the first-order
    /// filter's, prompt. The release cues read it.
    pub thigh_rate_deg_s: f64,
    /// The same rate low-passed once more, deg/s
    /// ([`crate::stage::conditioning::Conditioned::thigh_cue_rate_deg_per_s`]):
    /// smooth, one filter lag later. The hold cues read it (module docs,
    /// "Support").
    pub thigh_rate_smooth_deg_s: f64,
    /// Gait phase, `[0, 1)` per stride, 0 at heel strike.
    pub gait_phase: f64,
    /// Axial load on the pylon, N; NaN when the sensor has none.
    pub axial_load_n: f64,
    /// Thigh rate above which the thigh counts as swinging forward, deg/s
    /// ([`release_thigh_rate_deg_s`]); below it in magnitude, as still.
    pub release_thigh_rate_deg_s: f64,
    /// How long a still thigh takes to count as a stop, s
    /// ([`still_hold_s`]).
    pub still_hold_s: f64,
    /// Interval since the previous step, s.
    pub dt_s: f64,
    /// Flag `A` of eq. 9: the wearer's thigh in its stance half (debounced
    /// by the turning-point hysteresis, a quarter of the swing).
    pub wearer_in_stance: bool,
}

/// The phase of the `fsm` law.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FsmPhase {
    /// Loaded: stance damping.
    #[default]
    Stance,
    /// Unloaded, the knee flexing.
    SwingFlexion,
    /// Unloaded, the knee extending.
    SwingExtension,
}

/// A law's memory between steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawState {
    /// Whether the leg counts as loaded (module docs, "Support").
    pub loaded: bool,
    /// The gait phase of the last step (the heel strike is its wrap).
    pub last_phase: f64,
    /// The `fsm` law's phase.
    pub fsm: FsmPhase,
    /// How long the thigh has been still, s.
    pub still_s: f64,
    /// The fastest forward thigh rate since the knee was released, deg/s
    /// (`-inf` while loaded).
    pub swing_rate_peak_deg_s: f64,
    /// The thigh rate of the last step, deg/s.
    pub last_thigh_rate_deg_s: f64,
    /// A stop held the knee again; no pre-swing release until the next
    /// heel strike or the thigh moving back.
    pub stopped: bool,
    /// Released for pre-swing while the load cell still reads load.
    pub pre_swing_release: bool,
    /// The largest axial load since the leg was last loaded, N (0 before
    /// the first loading).
    pub stance_load_peak_n: f64,
    /// The largest current asked of the landing brake since the knee came
    /// low into the landing window, A (0 outside it).
    pub landing_brake_a: f64,
}

impl Default for LawState {
    /// Loaded: a law starts holding the knee.
    fn default() -> Self {
        Self {
            loaded: true,
            last_phase: 0.0,
            fsm: FsmPhase::Stance,
            still_s: 0.0,
            swing_rate_peak_deg_s: f64::NEG_INFINITY,
            last_thigh_rate_deg_s: 0.0,
            stopped: false,
            pre_swing_release: false,
            stance_load_peak_n: 0.0,
            landing_brake_a: 0.0,
        }
    }
}

/// Thigh rate above which the thigh counts as swinging forward, deg/s: a
/// tenth of the calibrated stride's mean thigh speed `2 At / T` times
/// `pi / 2` (a sinusoid's peak over its mean), i.e. a tenth of the peak
/// rate of a thigh swinging `At` peak to peak in `T`. Well above a standing
/// wearer's sway (a fraction of a degree per second); a sinusoidal thigh
/// reaches it `asin(0.1) / (2 pi)` of a stride after its peak extension
/// (1.6 %, 18 ms at a 1.1 s stride).
pub fn release_thigh_rate_deg_s(thigh_amplitude_deg: f64, cycle_time_s: f64) -> f64 {
    0.1 * core::f64::consts::PI * thigh_amplitude_deg / cycle_time_s
}

/// How long a still thigh (slower than [`release_thigh_rate_deg_s`]) takes
/// to count as a stop, s: a tenth of the calibrated stride. A walking thigh
/// is that slow only around its turning points, for about 6 % of a stride at
/// each (a sinusoid is within a tenth of its peak rate for `2 asin(0.1) / pi`
/// of a cycle), so a tenth is never reached in walking; a wearer who stops
/// dead, even with the foot in the air, is about to stand on the leg.
pub fn still_hold_s(cycle_time_s: f64) -> f64 {
    0.1 * cycle_time_s
}

/// Gait phase after which a loaded knee is not released, the end of the
/// window that starts at `release_phase`: mid-swing (73 % of the cycle,
/// Perry & Burnfield 2010). The thigh's peak extension comes near 50 % and
/// toe-off at about 62 %, so pre-swing is well inside; after mid-swing a
/// thigh that moves forward is terminal swing's last wobble before the heel
/// strike, and a knee held there stays held into stance.
pub const PRE_SWING_END_PHASE: f64 = 0.75;

/// Gait phase from which the knee may extend but not flex: terminal swing,
/// 87 % to 100 % of the cycle (Perry & Burnfield 2010), where the sound
/// knee extends to meet the ground and the leg is about to bear weight. A
/// knee that flexes there is the shank swinging back as the thigh
/// decelerates, or the heel already on the ground before the sensors can
/// tell (a thigh-only knee knows the heel strike only from the thigh's
/// reversal, which can come late; the coil needs `tau_coil` to build the
/// holding torque). Held from here, the knee lands as straight as it got.
pub const TERMINAL_SWING_PHASE: f64 = 0.87;

/// Below this knee speed the knee counts as at rest and the tracking law
/// asks for no resistance, deg/s: a tenth of a degree per 100 ms, far below
/// any motion the law tracks (swing rates are hundreds of deg/s) and above
/// the filtered rate's numerical residue at a stop.
pub const REST_SPEED_DEG_S: f64 = 1.0;

/// Share of its stance peak below which the load cell's reading counts as
/// the body weight leaving the leg, at the thigh's peak extension: the
/// trailing leg's load falls from its second peak (about 1.1 body weights at
/// 50 % of the cycle) to nothing at toe-off over pre-swing (Winter 2009,
/// Biomechanics and Motor Control of Human Movement, 4th ed., ch. 5; Perry &
/// Burnfield 2010), so 10 % below the peak is early in that fall; a
/// standing wearer's sway moves the load on a leg by a few percent.
pub const WEIGHT_LEAVING_FRACTION: f64 = 0.9;

/// Gait phase at which loading response ends, 10 % of the cycle (Perry &
/// Burnfield 2010): until then a knee the load cell does not yet report as
/// loaded is treated as about to be, as in terminal swing.
pub const LOADING_RESPONSE_END_PHASE: f64 = 0.1;

/// What the swing-flexion stop knows of the shank (module docs, "The
/// swing-flexion stop"), from the configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShankModel {
    /// Shank and foot inertia about the knee `I`, kg m^2.
    pub inertia_kg_m2: f64,
    /// Their first moment about the knee `m r`, kg m.
    pub moment_kg_m: f64,
    /// Hip to knee `L_t`, m.
    pub thigh_length_m: f64,
}

impl ShankModel {
    /// The shank of a damper configuration.
    pub fn of(cfg: &DamperConfig) -> Self {
        Self {
            inertia_kg_m2: cfg.shank_inertia_kg_m2,
            moment_kg_m: cfg.shank_moment_kg_m,
            thigh_length_m: cfg.thigh_length_m,
        }
    }
}

/// Standard gravity, m/s^2.
const GRAVITY_M_S2: f64 = 9.806_65;

/// The torque on the knee that is not the damper's, N m (flexion positive):
/// gravity on the shank and, once the thigh is past the centre of its
/// swing, the centripetal acceleration of the knee about a hip at rest
/// (docs/PLANT.md §3 with the hip still):
///
/// ```text
/// tau_n = m r (g sin phi - s L_t theta_t'^2 sin theta_k),   phi = theta_t - theta_k
/// s     = 1 if theta_t >= thigh centre, else 0
/// ```
///
/// `phi` is the shank's inclination from the vertical (ankle ahead of the
/// knee positive). Both terms extend a flexed knee whose shank hangs behind
/// the vertical, as in late swing flexion: gravity turns the shank toward
/// the vertical, and the knee's circle about the hip flings the shank out
/// in line with the thigh. The thigh's angular acceleration is left out:
/// it adds `(I + m r L_t cos theta_k) theta_t''` (the knee angle is the
/// thigh's less the shank's), which a knee measuring the thigh's angle
/// knows only twice differentiated, a filter lag or two late. Its sign is
/// known, though: the thigh accelerates forward out of its peak extension
/// to the centre of its swing (a swinging thigh is near harmonic about its
/// centre, `theta_t'' = -w^2 (theta_t - centre)`) and decelerates after
/// it. Behind the centre it flexes the knee by as much as the centripetal
/// term extends it (at the peak extension all of it, at the centre none),
/// so there the centripetal term is not counted on; past it the two extend
/// the knee together, and counting the centripetal one alone stays on the
/// side of braking. 0 for a non-finite input.
#[inline]
pub fn natural_torque_nm(shank: &ShankModel, input: &LawInput) -> f64 {
    const DEG: f64 = core::f64::consts::PI / 180.0;
    let phi = (input.thigh_deg - input.knee_deg) * DEG;
    let thigh_rate = input.thigh_rate_deg_s * DEG;
    let swing = if input.thigh_deg >= input.thigh_centre_deg {
        shank.thigh_length_m * thigh_rate * thigh_rate * libm::sin(input.knee_deg * DEG)
    } else {
        0.0
    };
    let tau = shank.moment_kg_m * (GRAVITY_M_S2 * libm::sin(phi) - swing);
    if tau.is_finite() { tau } else { 0.0 }
}

/// Gains of the `rorag` tracking law (module docs, "Gains"), fixed with
/// the configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingGains {
    /// Velocity gain `K`, 1/s.
    pub velocity_gain_per_s: f64,
    /// Position gain `K^2 / 4`, 1/s^2 (critically damped).
    pub position_gain_per_s2: f64,
    /// How far ahead the law predicts the error, s: the loop's lag `T`.
    pub lookahead_s: f64,
}

/// The `rorag` law's gains from the loop's lag (module docs, "Gains"):
/// `T = tau_coil + 1 / (2 pi knee_cutoff_hz)`, `K = pi / (6 T)`, with
/// `tau_coil` taken as at least 5 ms (a coil reported without lag still
/// has the driver's and the sample's).
pub fn tracking_gains(coil_time_constant_s: f64, knee_cutoff_hz: f64) -> TrackingGains {
    let tau = if coil_time_constant_s > 0.005 {
        coil_time_constant_s
    } else {
        0.005
    };
    let lag_s = tau + 1.0 / (2.0 * core::f64::consts::PI * knee_cutoff_hz);
    let k = core::f64::consts::PI / (6.0 * lag_s);
    TrackingGains {
        velocity_gain_per_s: k,
        position_gain_per_s2: 0.25 * k * k,
        lookahead_s: lag_s,
    }
}

/// Updates whether the leg is loaded (module docs, "Support").
#[inline]
pub fn update_support(cfg: &DamperConfig, state: &mut LawState, input: &LawInput) -> bool {
    let p = input.gait_phase;
    let rate = input.thigh_rate_deg_s;
    let in_pre_swing_window = p >= cfg.release_phase && p < PRE_SWING_END_PHASE;
    let margin = input.release_thigh_rate_deg_s;
    // Pre-swing: the thigh out of its peak extension and swinging forward
    // at twice the release rate (a stop that comes at the reversal never
    // gets there).
    let pre_swing = in_pre_swing_window && rate > 2.0 * margin && !state.stopped;
    // The hold cues read the smooth rate: misfired by noise, they would
    // hold a swinging knee (module docs, "Support").
    let rate = input.thigh_rate_smooth_deg_s;
    // A released thigh that slows down by the release rate from its fastest
    // before it reaches the middle of its swing is not walking on into
    // swing: a stop. The margin keeps sensor noise from reading as one.
    let stopping = !state.loaded
        && input.thigh_deg < input.thigh_centre_deg
        && (rate < state.swing_rate_peak_deg_s - 0.5 * margin
            || (rate < state.last_thigh_rate_deg_s && rate < 2.5 * margin));
    // A heel strike (the phase wraps from near 1 to near 0), or the thigh
    // moving back: the swing is over.
    let landing = state.last_phase - p > 0.5 || rate < -margin;
    if input.axial_load_n.is_finite() {
        let load = input.axial_load_n;
        let off = load < 0.5 * cfg.load_on_n;
        // The weight leaving the leg at the thigh's peak extension: the
        // knee may start its pre-swing flexion. A release cue, it reads the
        // prompt rate (module docs, "Which thigh rate").
        let leaving = in_pre_swing_window
            && !state.stopped
            && load < WEIGHT_LEAVING_FRACTION * state.stance_load_peak_n
            && input.thigh_rate_deg_s > -margin;
        if state.loaded {
            state.stance_load_peak_n = state.stance_load_peak_n.max(load);
            if off || pre_swing || leaving {
                state.loaded = false;
                state.pre_swing_release = !off;
            }
        } else if state.pre_swing_release {
            // Released for pre-swing while the cell still reads the
            // weight passing to the other leg: toe-off (the cell reads
            // none) re-arms the cell; a stop, a heel strike or the thigh
            // moving back (the swing over) without one holds the knee, as
            // it would without a cell. The thigh moving back is read on
            // both rates: released at the peak extension on the prompt rate,
            // the knee would otherwise be held again at once while the
            // smooth one, a filter lag behind, still reads the extension.
            let swing_over =
                state.last_phase - p > 0.5 || (rate < -margin && input.thigh_rate_deg_s < -margin);
            if off {
                state.pre_swing_release = false;
            } else if stopping || swing_over {
                state.loaded = true;
                state.pre_swing_release = false;
                state.stance_load_peak_n = load;
            }
        } else if load > cfg.load_on_n {
            state.loaded = true;
            state.stance_load_peak_n = load;
        }
    } else {
        if update_still(state, input) >= input.still_hold_s || landing {
            // A stop (a thigh still for a while), a heel strike, or the
            // thigh moving back (the swing is over: the foot lands as the
            // thigh reverses from its peak flexion).
            state.loaded = true;
        } else if state.loaded
            && (pre_swing
                || (in_pre_swing_window
                    && input.thigh_rate_deg_s > input.release_thigh_rate_deg_s
                    && !input.wearer_in_stance))
        {
            state.loaded = false;
        }
        if !state.loaded && stopping {
            state.loaded = true;
        }
    }
    if stopping && state.loaded {
        state.stopped = true;
    }
    if landing {
        state.stopped = false;
    }
    state.last_thigh_rate_deg_s = rate;
    state.swing_rate_peak_deg_s = if state.loaded {
        f64::NEG_INFINITY
    } else {
        state.swing_rate_peak_deg_s.max(rate)
    };
    state.last_phase = p;
    state.loaded
}

/// The swing-flexion stop's current, A (module docs): what stops a knee
/// flexing at `w` within the room `d` left below the reference's swing
/// peak once the loop's lag has passed, `I w^2 / (2 d)` less the torque
/// gravity and the thigh's swing already put against the flexion
/// ([`natural_torque_nm`]), through the Bingham inverse. With less room
/// than the lag covers (`w T`), or past the peak, it stops the knee within
/// `w T`: all of the damper at once would hold the knee where it stops, at
/// the top of its swing, while the reference extends. 0 for a knee that
/// does not flex (or a NaN), or that the natural torque alone stops in
/// time.
#[inline]
pub fn stop_current_a(
    model: &crate::mr_damper::BinghamModel,
    shank: &ShankModel,
    gains: &TrackingGains,
    input: &LawInput,
) -> f64 {
    const DEG: f64 = core::f64::consts::PI / 180.0;
    let w = input.knee_rate_deg_s * DEG;
    if !(input.knee_rate_deg_s >= REST_SPEED_DEG_S) {
        return 0.0;
    }
    let lag_rad = w * gains.lookahead_s;
    let room = ((input.knee_peak_deg - input.knee_deg) * DEG - lag_rad).max(lag_rad);
    let tau = if room > 0.0 {
        0.5 * shank.inertia_kg_m2 * w * w / room + natural_torque_nm(shank, input)
    } else {
        f64::INFINITY
    };
    if tau > 0.0 {
        model.current_for_resistance_a(tau, w)
    } else {
        0.0
    }
}

/// Advances how long the thigh has been still (slower than the release
/// rate), s.
#[inline]
fn update_still(state: &mut LawState, input: &LawInput) -> f64 {
    if libm::fabs(input.thigh_rate_smooth_deg_s) < input.release_thigh_rate_deg_s {
        if input.dt_s > 0.0 {
            state.still_s = (state.still_s + input.dt_s).min(1.0e6);
        }
    } else {
        state.still_s = 0.0;
    }
    state.still_s
}

/// The `rorag` law's tracking current, A, before the stance floor and the
/// current limits (module docs).
#[inline]
pub fn tracking_current_a(
    model: &crate::mr_damper::BinghamModel,
    inertia_kg_m2: f64,
    gains: &TrackingGains,
    input: &LawInput,
) -> f64 {
    const DEG: f64 = core::f64::consts::PI / 180.0;
    let e_rate = (input.knee_ref_rate_deg_s - input.knee_rate_deg_s) * DEG;
    let e = (input.knee_ref_deg - input.knee_deg) * DEG + gains.lookahead_s * e_rate;
    let tau = inertia_kg_m2 * (gains.position_gain_per_s2 * e + gains.velocity_gain_per_s * e_rate);
    let w = input.knee_rate_deg_s * DEG;
    // A knee at rest (a stop, or a held knee) is not resisted: there is no
    // motion to oppose, and a filtered rate a hair off zero would otherwise
    // ask for full current against a motion that does not exist. Nor is a
    // knee the reference already moves away from (module docs): braked, it
    // would be held where it stops.
    let leaving = input.knee_ref_rate_deg_s * input.knee_rate_deg_s < 0.0
        && libm::fabs(input.knee_ref_rate_deg_s) >= REST_SPEED_DEG_S
        && input.knee_ref_deg > 0.5 * input.knee_peak_deg;
    if tau * w < 0.0 && libm::fabs(input.knee_rate_deg_s) >= REST_SPEED_DEG_S && !leaving {
        model.current_for_resistance_a(libm::fabs(tau), libm::fabs(w))
    } else {
        0.0
    }
}

/// The current of the configured law, A, within `[i_min, i_max]`, before
/// the slew limit (module docs). `model` is `cfg.model()`, `gains`
/// [`tracking_gains`] of the coil and the knee filter: both fixed with the
/// configuration, passed in so that a step does not rebuild them.
#[inline]
pub fn law_current_a(
    cfg: &DamperConfig,
    model: &crate::mr_damper::BinghamModel,
    gains: &TrackingGains,
    state: &mut LawState,
    input: &LawInput,
) -> f64 {
    let loaded = update_support(cfg, state, input);
    let i = match cfg.law {
        DamperLaw::Rorag => {
            let shank = ShankModel::of(cfg);
            let track = tracking_current_a(model, shank.inertia_kg_m2, gains, input)
                .max(stop_current_a(model, &shank, gains, input));
            // A loaded knee that extends is let extend: extension is the
            // safe direction, and holding a knee that is still extending at
            // heel strike would land it flexed. Nor is a knee held that is
            // high in its swing: held there, it lands flexed. Otherwise a
            // knee about to be loaded, from terminal swing until the load
            // cell reads the weight (or loading response is over), is held
            // as a loaded one.
            let landing = input.gait_phase >= TERMINAL_SWING_PHASE
                || input.gait_phase < LOADING_RESPONSE_END_PHASE;
            let due = loaded || (landing && input.knee_deg < 0.5 * input.knee_peak_deg);
            // The landing brake only rises until the hold (module docs).
            let extending = input.knee_rate_deg_s < -REST_SPEED_DEG_S;
            let braking = due && landing && extending;
            let i = if due && !extending {
                track.max(cfg.loaded_current_a())
            } else if braking {
                track.max(state.landing_brake_a)
            } else {
                track
            };
            state.landing_brake_a = if braking { i } else { 0.0 };
            i
        }
        DamperLaw::Passive => cfg.passive_current_a,
        DamperLaw::Fsm => fsm_current_a(cfg, state, loaded, input),
    };
    if i > cfg.i_max_a {
        cfg.i_max_a
    } else if i > cfg.i_min_a {
        i
    } else {
        cfg.i_min_a
    }
}

/// The `fsm` law's current, A (module docs): the phase advances on the
/// support and the knee's own motion.
#[inline]
pub fn fsm_current_a(
    cfg: &DamperConfig,
    state: &mut LawState,
    loaded: bool,
    input: &LawInput,
) -> f64 {
    state.fsm = match (state.fsm, loaded) {
        (_, true) => FsmPhase::Stance,
        (FsmPhase::Stance, false) => FsmPhase::SwingFlexion,
        (FsmPhase::SwingFlexion, false) if input.knee_rate_deg_s < 0.0 => FsmPhase::SwingExtension,
        (phase, false) => phase,
    };
    match state.fsm {
        FsmPhase::Stance => cfg.fsm_stance_current_a,
        FsmPhase::SwingFlexion if input.knee_deg > cfg.fsm_flexion_target_deg => {
            cfg.fsm_flexion_current_a
        }
        FsmPhase::SwingExtension if input.knee_deg < cfg.fsm_extension_target_deg => {
            cfg.fsm_extension_current_a
        }
        _ => 0.0,
    }
}

#[cfg(test)]
#[path = "damper_law_tests.rs"]
mod tests;
