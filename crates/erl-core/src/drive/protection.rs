//! Stages 1 and 2: the timing and sensor checks. Each returns the first
//! check that tripped; the cold classifiers name the phase.

use super::config::DriveConfig;
use super::io::Measurements;
use super::settings::{ComputationDelay, CurrentSensing, LoadCompensation, SpeedSource};
use super::state::{DriveState, Mode};
use crate::fault::{Channel, FaultKind, Phase, Trip};
use crate::{math, sensing};

/// The measurements that passed the checks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Sensed {
    /// Raw phase currents (A), offsets not removed (the calibration sums them).
    pub(super) raw: [f32; 3],
    /// Phase currents with the offsets removed (A); c is −a − b with two
    /// shunts, the phase not selected −(sum of the others) with
    /// [`CurrentSensing::Selected`].
    pub(super) i_abc: [f32; 3],
    /// DC-bus voltage (V).
    pub(super) u_dc: f32,
    /// Encoder counter.
    pub(super) count: u32,
    /// The speed measurement (rad/s) with [`SpeedSource::Sensor`].
    pub(super) speed: Option<f32>,
    /// The load-torque measurement (N·m) with [`LoadCompensation::Measured`],
    /// else 0.
    pub(super) t_l: f32,
}

/// Stage 1: the interval since the last step (a missed deadline).
#[inline(always)]
pub(super) fn check_timing(
    cfg: &DriveConfig,
    st: &mut DriveState,
    m: &Measurements,
) -> Result<(), Trip> {
    let last = st.last_now;
    st.last_now = m.now;
    if st.primed {
        let dt = m.now.nanos_since(last);
        if dt > cfg.step_interval_max_ns {
            return Err(Trip::new(
                FaultKind::DeadlineMissed,
                dt as f32 * 1e-9,
                cfg.step_interval_max_ns as f32 * 1e-9,
            ));
        }
    }
    Ok(())
}

/// Stage 2: presence, age, finiteness, saturation, phase sum, overcurrent,
/// open phase, the hardware break input, DC bus, temperature and the
/// optional speed and load measurements. Offsets are removed.
#[inline(always)]
pub(super) fn sense(
    cfg: &DriveConfig,
    st: &mut DriveState,
    m: &Measurements,
) -> Result<Sensed, Trip> {
    let lim = &cfg.limits;
    if m.hardware_fault {
        return Err(Trip::new(FaultKind::HardwareOvercurrent, 1.0, 0.0));
    }
    let Some(raw) = m.i_abc else {
        return Err(missing(Channel::Currents));
    };
    let age = m.now.nanos_since(m.i_sampled_at);
    if age > cfg.sample_age_max_ns {
        return Err(Trip::new(
            FaultKind::MeasurementStale(Channel::Currents),
            age as f32 * 1e-9,
            cfg.sample_age_max_ns as f32 * 1e-9,
        ));
    }
    let i_abc = if let CurrentSensing::Selected { min_window } = cfg.sensing {
        selected(cfg, st, raw, min_window)?
    } else {
        // One comparison each for the common case; the cold paths name the
        // phase. NaN fails every comparison, and a NaN or ±∞ reading makes
        // the sum NaN or ±∞.
        let three = matches!(cfg.sensing, CurrentSensing::ThreePhase);
        let [ra, rb, rc] = raw;
        let rc_sensed = if three { rc } else { 0.0 };
        let raw_max = math::max(
            math::max(math::abs(ra), math::abs(rb)),
            math::abs(rc_sensed),
        );
        let raw_sum = ra + rb + rc_sensed;
        if raw_max >= lim.i_sense_full_scale || raw_sum.is_nan() {
            return Err(classify_raw(raw, three, lim.i_sense_full_scale));
        }
        let [oa, ob, oc] = st.offsets;
        let (ia, ib) = (ra - oa, rb - ob);
        let ic = if three {
            let ic = rc - oc;
            let sum = ia + ib + ic;
            if math::abs(sum) > lim.i_sum_max {
                return Err(Trip::new(FaultKind::CurrentSum, sum, lim.i_sum_max));
            }
            ic
        } else {
            -ia - ib
        };
        [ia, ib, ic]
    };
    let [ia, ib, ic] = i_abc;
    let abs_i = [math::abs(ia), math::abs(ib), math::abs(ic)];
    let i_max = math::max(math::max(abs_i[0], abs_i[1]), abs_i[2]);
    if i_max > lim.i_phase_max {
        return Err(classify_overcurrent(i_abc, lim.i_phase_max));
    }
    if st.mode.is_powered() {
        // The speed the current vector turns at: the flux model's frame, or
        // a commissioning stage's own (the flux model does not run there,
        // and its last ω_s is not the stage's: a stale ω_s gave a verdict
        // after a fraction of a turn of the encoder stage's slow field).
        let omega = match (&st.commission, st.mode) {
            (Some(run), Mode::Commissioning) => run.field_speed(),
            _ => st.flux.omega_s,
        };
        st.phase_open.accumulate(
            abs_i,
            math::abs(omega) * cfg.t_s,
            cfg.phase_open_periods_max,
            lim.phase_open_current,
        )?;
    } else {
        st.phase_open = Default::default();
    }
    let Some(u_dc) = m.u_dc else {
        return Err(missing(Channel::DcBus));
    };
    if !(u_dc <= lim.u_dc_max && u_dc > -lim.u_dc_max) {
        return Err(if u_dc.is_finite() {
            Trip::new(FaultKind::DcOvervoltage, u_dc, lim.u_dc_max)
        } else {
            Trip::new(FaultKind::MeasurementNonFinite(Channel::DcBus), u_dc, 0.0)
        });
    }
    if st.mode.is_powered() && u_dc < lim.u_dc_min {
        return Err(Trip::new(FaultKind::DcUndervoltage, u_dc, lim.u_dc_min));
    }
    if let Some(temp) = m.temperature
        && !(temp <= lim.temperature_max)
    {
        return Err(Trip::new(
            FaultKind::OverTemperature,
            temp,
            lim.temperature_max,
        ));
    }
    let Some(count) = m.encoder_count else {
        return Err(missing(Channel::Encoder));
    };
    let speed = match cfg.speed_source {
        SpeedSource::Observer => None,
        SpeedSource::Sensor => Some(finite(m.speed, Channel::Speed)?),
    };
    let t_l = match cfg.load {
        LoadCompensation::Measured => finite(m.load_torque, Channel::LoadTorque)?,
        _ => 0.0,
    };
    Ok(Sensed {
        raw,
        i_abc,
        u_dc,
        count,
        speed,
        t_l,
    })
}

/// The phase currents (A, offsets removed) from the two phases with the
/// widest low-side windows over the duties applied around the sample, the
/// third reconstructed ([`sensing::select_phases`], [`sensing::reconstruct`]).
/// A sampled phase whose window is still below `min_window` holds its last
/// value. Saturation and finiteness are checked on the readings used; when
/// the third phase's window is valid too, its reading is checked the same
/// way and the phase sum against `i_sum_max`.
#[inline(always)]
fn selected(
    cfg: &DriveConfig,
    st: &mut DriveState,
    raw: [f32; 3],
    min_window: f32,
) -> Result<[f32; 3], Trip> {
    let last = st.rec.duties;
    let d = match cfg.settings.delay {
        // The last output runs over the period starting at the sample, the
        // one before over the period ending at it (its low-side turn-on
        // edge precedes the sample): the narrower half-window counts.
        ComputationDelay::OnePeriod => {
            let b = st.duties_before;
            [
                math::max(last[0], b[0]),
                math::max(last[1], b[1]),
                math::max(last[2], b[2]),
            ]
        }
        ComputationDelay::None => last,
    };
    st.duties_before = last;
    let sel = sensing::select_phases(d, min_window);
    let lim = &cfg.limits;
    let full_scale = lim.i_sense_full_scale;
    let mut i = [0.0f32; 3];
    for k in sel.sampled {
        i[k] = if 1.0 - d[k] >= min_window {
            let r = raw[k];
            if !(math::abs(r) < full_scale) {
                return Err(classify_one(r, k, full_scale));
            }
            r - st.offsets[k]
        } else {
            st.rec.i_abc[k]
        };
    }
    let x = sel.reconstructed;
    if 1.0 - d[x] >= min_window {
        // All three windows are valid (low and medium modulation): the
        // third reading is good too, and the phase sum still catches a
        // stuck or offset sensor.
        let r = raw[x];
        if !(math::abs(r) < full_scale) {
            return Err(classify_one(r, x, full_scale));
        }
        let sum = i[0] + i[1] + i[2] + (r - st.offsets[x]);
        if math::abs(sum) > lim.i_sum_max {
            return Err(Trip::new(FaultKind::CurrentSum, sum, lim.i_sum_max));
        }
    }
    Ok(sensing::reconstruct(i, sel))
}

/// A reading `r` of phase `k` that is non-finite or at the full scale.
#[cold]
fn classify_one(r: f32, k: usize, full_scale: f32) -> Trip {
    let phase = Phase::from_index(k);
    if r.is_finite() {
        Trip::new(FaultKind::CurrentSaturation(phase), r, full_scale)
    } else {
        Trip::new(FaultKind::CurrentNonFinite(phase), r, 0.0)
    }
}

/// A channel's reading that must be present and finite.
#[inline(always)]
fn finite(x: Option<f32>, channel: Channel) -> Result<f32, Trip> {
    match x {
        None => Err(missing(channel)),
        Some(v) if !v.is_finite() => {
            Err(Trip::new(FaultKind::MeasurementNonFinite(channel), v, 0.0))
        }
        Some(v) => Ok(v),
    }
}

#[inline(always)]
fn missing(channel: Channel) -> Trip {
    Trip::new(FaultKind::MeasurementMissing(channel), 0.0, 0.0)
}

/// Which raw reading is non-finite or at the sensor's full scale.
#[cold]
fn classify_raw(raw: [f32; 3], three: bool, full_scale: f32) -> Trip {
    let n = if three { 3 } else { 2 };
    for (k, r) in raw.iter().take(n).enumerate() {
        if !r.is_finite() {
            return Trip::new(FaultKind::CurrentNonFinite(Phase::from_index(k)), *r, 0.0);
        }
    }
    for (k, r) in raw.iter().take(n).enumerate() {
        if !(math::abs(*r) < full_scale) {
            return Trip::new(
                FaultKind::CurrentSaturation(Phase::from_index(k)),
                *r,
                full_scale,
            );
        }
    }
    Trip::new(FaultKind::CurrentNonFinite(Phase::A), f32::NAN, 0.0)
}

/// The phase with the largest current.
#[cold]
fn classify_overcurrent(i: [f32; 3], limit: f32) -> Trip {
    let mut worst = 0;
    for k in 1..3 {
        if math::abs(i[k]) > math::abs(i[worst]) {
            worst = k;
        }
    }
    Trip::new(
        FaultKind::Overcurrent(Phase::from_index(worst)),
        i[worst],
        limit,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::DriveSettings;

    /// The STEVAL-IPM15B's 2·(1 + 2 + 1.5) µs at 5 kHz.
    const W: f32 = 0.045;

    fn setup(delay: ComputationDelay) -> (DriveConfig, DriveState) {
        let mut s = DriveSettings::digital(2e-4);
        s.delay = delay;
        s.sensing = CurrentSensing::Selected { min_window: W };
        let cfg = s.try_build().unwrap();
        let mut st = DriveState::new(0.05);
        st.offsets = [0.25, -0.5, 0.125];
        st.rec.i_abc = [7.0, -3.0, -4.0];
        (cfg, st)
    }

    #[test]
    fn the_largest_duty_is_reconstructed_and_its_reading_ignored() {
        let (cfg, mut st) = setup(ComputationDelay::OnePeriod);
        st.rec.duties = [0.99, 0.4, 0.1];
        st.duties_before = [0.98, 0.45, 0.1];
        // Phase a's reading is ringing (NaN even): not used.
        let i = selected(&cfg, &mut st, [f32::NAN, 2.5, -4.875], W).unwrap();
        assert_eq!(i, [-(3.0 - 5.0), 3.0, -5.0]);
        // The last output is now the one before.
        assert_eq!(st.duties_before, [0.99, 0.4, 0.1]);
    }

    #[test]
    fn with_one_period_of_delay_both_periods_around_the_sample_count() {
        // The period ending at the sample ran phase b near full duty; the
        // one starting at it is centred: b is reconstructed.
        let (cfg, mut st) = setup(ComputationDelay::OnePeriod);
        st.rec.duties = [0.5, 0.5, 0.5];
        st.duties_before = [0.3, 0.97, 0.2];
        let i = selected(&cfg, &mut st, [1.25, 99.0, 2.125], W).unwrap();
        assert_eq!(i, [1.0, -3.0, 2.0]);
        // Without delay only the last output counts: all equal, c is
        // reconstructed from a and b (its reading, 0.5 A off, only joins
        // the sum check).
        let (cfg, mut st) = setup(ComputationDelay::None);
        st.rec.duties = [0.5, 0.5, 0.5];
        st.duties_before = [0.3, 0.97, 0.2];
        let i = selected(&cfg, &mut st, [1.25, 9.5, -10.375], W).unwrap();
        assert_eq!(i, [1.0, 10.0, -11.0]);
    }

    #[test]
    fn with_all_three_windows_valid_the_third_reading_and_the_sum_are_checked() {
        let (cfg, mut st) = setup(ComputationDelay::OnePeriod);
        st.rec.duties = [0.9, 0.4, 0.1];
        st.duties_before = [0.9, 0.4, 0.1];
        // a's window is 10 % ≥ 4.5 %: its reading (+0.25 offset) joins the
        // sum. 2.0 + 3.0 − 5.0 = 0: a is still reconstructed from b and c.
        let i = selected(&cfg, &mut st, [2.25, 2.5, -4.875], W).unwrap();
        assert_eq!(i, [2.0, 3.0, -5.0]);
        // a 3 A off (a stuck or offset sensor): the sum trips.
        let e = selected(&cfg, &mut st, [5.25, 2.5, -4.875], W).unwrap_err();
        assert_eq!(e.kind, FaultKind::CurrentSum);
        assert_eq!((e.value, e.limit), (3.0, 2.0));
        // 1.5 A off: within the 2 A limit.
        assert!(selected(&cfg, &mut st, [3.75, 2.5, -4.875], W).is_ok());
        // a non-finite third reading is named.
        let e = selected(&cfg, &mut st, [f32::NAN, 2.5, -4.875], W).unwrap_err();
        assert_eq!(e.kind, FaultKind::CurrentNonFinite(Phase::A));
        // At 96 % duty a's window is short: its reading is not used.
        st.rec.duties = [0.96, 0.4, 0.1];
        st.duties_before = [0.96, 0.4, 0.1];
        assert!(selected(&cfg, &mut st, [5.25, 2.5, -4.875], W).is_ok());
    }

    #[test]
    fn a_sampled_phase_without_a_valid_window_holds_its_last_value() {
        // Near a hexagon vertex: a and b both above 1 − W. b is
        // reconstructed (the tie keeps the higher index), a is held at
        // 7 A, c is read.
        let (cfg, mut st) = setup(ComputationDelay::OnePeriod);
        st.rec.duties = [0.99, 0.2, 0.0];
        st.duties_before = [0.5, 0.99, 0.0];
        let i = selected(&cfg, &mut st, [50.0, 50.0, -3.875], W).unwrap();
        assert_eq!(i, [7.0, -3.0, -4.0]);
    }

    #[test]
    fn the_readings_used_are_checked_and_the_others_are_not() {
        let (cfg, mut st) = setup(ComputationDelay::None);
        st.rec.duties = [0.99, 0.4, 0.1];
        // a is reconstructed: its 40 A (beyond the 33 A full scale) is
        // ignored; b's is a saturation, c's NaN a non-finite reading.
        let e = selected(&cfg, &mut st, [40.0, 40.0, 0.0], W).unwrap_err();
        assert_eq!(e.kind, FaultKind::CurrentSaturation(Phase::B));
        assert_eq!((e.value, e.limit), (40.0, 33.0));
        let e = selected(&cfg, &mut st, [40.0, -33.0, 0.0], W).unwrap_err();
        assert_eq!(e.kind, FaultKind::CurrentSaturation(Phase::B));
        let e = selected(&cfg, &mut st, [0.0, 1.0, f32::NAN], W).unwrap_err();
        assert_eq!(e.kind, FaultKind::CurrentNonFinite(Phase::C));
        let e = selected(&cfg, &mut st, [0.0, f32::NEG_INFINITY, 0.0], W).unwrap_err();
        assert_eq!(e.kind, FaultKind::CurrentNonFinite(Phase::B));
        assert!(selected(&cfg, &mut st, [f32::INFINITY, 32.9, -32.9], W).is_ok());
    }
}
