//! Stages 1 and 2: the timing and sensor checks. Each returns the first
//! check that tripped; the cold classifiers name the phase.

use super::config::DriveConfig;
use super::io::Measurements;
use super::settings::{CurrentSensing, LoadCompensation, SpeedSource};
use super::state::DriveState;
use crate::fault::{Channel, FaultKind, Phase, Trip};
use crate::math;

/// The measurements that passed the checks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Sensed {
    /// Raw phase currents (A), offsets not removed (the calibration sums them).
    pub(super) raw: [f32; 3],
    /// Phase currents with the offsets removed (A); c is −a − b with two
    /// shunts.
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
    // One comparison each for the common case; the cold paths name the
    // phase. NaN fails every comparison, and a NaN or ±∞ reading makes the
    // sum NaN or ±∞.
    let three = cfg.sensing == CurrentSensing::ThreePhase;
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
    let i_abc = [ia, ib, ic];
    let abs_i = [math::abs(ia), math::abs(ib), math::abs(ic)];
    let i_max = math::max(math::max(abs_i[0], abs_i[1]), abs_i[2]);
    if i_max > lim.i_phase_max {
        return Err(classify_overcurrent(i_abc, lim.i_phase_max));
    }
    if st.mode.is_powered() {
        st.phase_open.accumulate(
            abs_i,
            math::abs(st.flux.omega_s) * cfg.t_s,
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
