//! The payload of a record: [`DriveSettings`] and the motor's nameplate as
//! a fixed sequence of little-endian fields, written and read by one
//! function per type, in the order the types declare their fields.
//!
//! - `f32`: its IEEE 754 bits (`to_bits`, 4 bytes), so a value reads back
//!   bit for bit (a NaN too: `try_build` refuses it after decoding).
//! - `u32`: 4 bytes.
//! - An enum: its variant's index (1 byte, in declaration order), then the
//!   variant's fields; an `Option` is an enum (`None` 0, `Some` 1).
//!
//! Nothing is self-describing: a payload is only meaningful for the
//! [`VERSION`](super::format::VERSION) it was written with, and any change
//! to a type here or to the order of its fields changes the layout (bump
//! the version with it; the test `the_payload_layout_is_pinned` in
//! `format` fails until then). The decoder refuses a payload that ends
//! early, has bytes left over or holds an unknown variant index.
//!
//! Written by hand instead of derived (serde and postcard): postcard's
//! serializer and deserializer of the settings types cost 4.9 KB more of
//! the image's 128 KiB flash than this (docs/firmware.md, "Image budget").

use erl_core::adapt::{MrasSettings, RotorAdaptation};
use erl_core::current::CurrentSmcSettings;
use erl_core::design::Nameplate;
use erl_core::drive::{CurrentDisturbance, SpeedLead};
use erl_core::irfoc::FluxModelSettings;
use erl_core::magnetizing::{CURVE_POINTS, MagnetizingCurve};
use erl_core::motor::MotorParams;
use erl_core::observer::ObserverSettings;
use erl_core::pi::{CurrentPiSettings, SpeedPiSettings};
use erl_core::position::PositionSmcSettings;
use erl_core::reaching::{ReachingLawSettings, Shape, Switching};
use erl_core::speed::{AntiWindup, SpeedSmcSettings};
use erl_core::svm::SvmSettings;
use erl_core::weakening::FieldWeakeningSettings;
use erl_core::{
    ComputationDelay, CurrentLaw, CurrentSensing, DriveSettings, FaultLimits, InverterCompensation,
    LoadCompensation, ReferenceDerivative, SpeedLaw, SpeedSource, VoltageLimit,
};

/// Writes fields into a buffer; remembers whether one did not fit.
struct Put<'a> {
    out: &'a mut [u8],
    at: usize,
    over: bool,
}

impl Put<'_> {
    fn bytes(&mut self, b: &[u8]) {
        match self.out.get_mut(self.at..self.at + b.len()) {
            Some(dst) => dst.copy_from_slice(b),
            None => self.over = true,
        }
        self.at += b.len();
    }

    fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }

    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }

    fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }

    fn f32s(&mut self, v: &[f32]) {
        for &x in v {
            self.f32(x);
        }
    }
}

/// Reads fields from a payload; remembers whether it ended early or held
/// an unknown variant index (then every later field reads as zero).
struct Take<'a> {
    bytes: &'a [u8],
    at: usize,
    bad: bool,
}

impl Take<'_> {
    fn array<const N: usize>(&mut self) -> [u8; N] {
        let mut v = [0u8; N];
        match self.bytes.get(self.at..self.at + N) {
            Some(src) if !self.bad => v.copy_from_slice(src),
            _ => self.bad = true,
        }
        self.at += N;
        v
    }

    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.array())
    }

    fn f32(&mut self) -> f32 {
        f32::from_bits(self.u32())
    }

    /// A variant index below `count` (0 after an error).
    fn variant(&mut self, count: u8) -> u8 {
        let [v] = self.array();
        if v >= count {
            self.bad = true;
            return 0;
        }
        v
    }
}

/// Writes the payload of `s` and `nameplate` into `out`; its length, or
/// `None` if it does not fit.
pub fn encode(s: &DriveSettings, nameplate: Option<&Nameplate>, out: &mut [u8]) -> Option<usize> {
    let mut w = Put {
        out,
        at: 0,
        over: false,
    };
    put_settings(&mut w, s);
    match nameplate {
        None => w.u8(0),
        Some(p) => {
            w.u8(1);
            w.f32s(&[p.power, p.voltage, p.current, p.frequency, p.speed]);
        }
    }
    (!w.over).then_some(w.at)
}

/// The settings and nameplate of a whole payload, or `None` if the bytes
/// are not one (short, long, or an unknown variant).
pub fn decode(bytes: &[u8]) -> Option<(DriveSettings, Option<Nameplate>)> {
    let mut r = Take {
        bytes,
        at: 0,
        bad: false,
    };
    let s = take_settings(&mut r);
    let plate = match r.variant(2) {
        0 => None,
        _ => Some(Nameplate {
            power: r.f32(),
            voltage: r.f32(),
            current: r.f32(),
            frequency: r.f32(),
            speed: r.f32(),
        }),
    };
    (!r.bad && r.at == bytes.len()).then_some((s, plate))
}

fn put_settings(w: &mut Put, s: &DriveSettings) {
    let m = &s.motor;
    w.f32s(&[m.r_s, m.r_r, m.l_s, m.l_r, m.l_m]);
    w.u32(m.n_p);
    w.f32s(&[m.j, m.f_v, m.psi_r_ref, s.t_s]);
    w.u32(s.outer_decimation);
    w.u8(match s.delay {
        ComputationDelay::None => 0,
        ComputationDelay::OnePeriod => 1,
    });
    match &s.speed_law {
        SpeedLaw::SlidingMode => w.u8(0),
        SpeedLaw::Pi(p) => {
            w.u8(1);
            w.f32s(&[p.omega_n, p.zeta, p.i_sq_max]);
        }
    }
    match &s.current_law {
        CurrentLaw::SlidingMode => w.u8(0),
        CurrentLaw::Pi(p) => {
            w.u8(1);
            w.f32(p.bandwidth);
        }
    }
    w.f32(s.speed.k_omega);
    put_reaching(w, &s.speed.reaching);
    w.u8(match s.speed.anti_windup {
        AntiWindup::Hold => 0,
        AntiWindup::Track => 1,
    });
    w.f32s(&[s.speed.i_sq_max, s.position.lambda, s.position.braking]);
    put_reaching(w, &s.position.reaching);
    w.f32(s.position.i_sq_max);
    for c in [&s.current_speed, &s.current_position] {
        put_reaching(w, &c.reaching_d);
        put_reaching(w, &c.reaching_q);
    }
    match s.reference_derivative {
        ReferenceDerivative::Off => w.u8(0),
        ReferenceDerivative::Filtered { tau } => {
            w.u8(1);
            w.f32(tau);
        }
    }
    w.f32(s.observer.bandwidth);
    w.u8(match s.load {
        LoadCompensation::None => 0,
        LoadCompensation::Observer => 1,
        LoadCompensation::Measured => 2,
    });
    w.u8(match s.speed_source {
        SpeedSource::Observer => 0,
        SpeedSource::Sensor => 1,
    });
    w.f32(s.flux.psi_min);
    w.u8(s.flux.curve.points);
    w.f32s(&s.flux.curve.i);
    w.f32s(&s.flux.curve.psi);
    match &s.rotor_adaptation {
        RotorAdaptation::Off => w.u8(0),
        RotorAdaptation::Mras(a) => {
            w.u8(1);
            w.f32s(&[
                a.k_i,
                a.k_p,
                a.tau,
                a.omega_s_min,
                a.i_sq_min,
                a.omega_s_dot_max,
                a.settle,
                a.r_min,
                a.r_max,
                a.rate_max,
            ]);
            w.u8(u8::from(a.filtered_gate));
        }
    }
    w.f32s(&[s.svm.duty_min, s.svm.duty_max]);
    match s.voltage_limit {
        VoltageLimit::Hexagon => w.u8(0),
        VoltageLimit::DPriority { fraction } => {
            w.u8(1);
            w.f32(fraction);
        }
    }
    w.u32(s.encoder_counts_per_rev);
    match s.sensing {
        CurrentSensing::ThreePhase => w.u8(0),
        CurrentSensing::TwoPhase => w.u8(1),
        CurrentSensing::Selected { min_window } => {
            w.u8(2);
            w.f32(min_window);
        }
    }
    let l = &s.limits;
    w.f32s(&[
        l.i_phase_max,
        l.i_sense_full_scale,
        l.i_sum_max,
        l.i_offset_max,
        l.u_dc_max,
        l.u_dc_min,
        l.omega_max,
        l.encoder_timeout,
        l.sample_age_max,
        l.step_interval_max,
        l.temperature_max,
        l.magnetizing_timeout,
        l.phase_open_current,
    ]);
    w.u32(s.calibration_samples);
    w.f32(s.magnetized_fraction);
    w.f32(s.magnetizing_boost);
    // No slew as 0: the settings refuse a slew that is not positive.
    w.f32(s.current_slew.unwrap_or(0.0));
    match s.inverter_compensation {
        InverterCompensation::Off => w.u8(0),
        InverterCompensation::PhaseError { volts, i_0 } => {
            w.u8(1);
            w.f32s(&[volts, i_0]);
        }
    }
    match &s.field_weakening {
        FieldWeakeningSettings::Off => w.u8(0),
        FieldWeakeningSettings::VoltageFeedback {
            reserve,
            bandwidth,
            filter_tau,
            rate,
            i_sd_min,
        } => {
            w.u8(1);
            w.f32s(&[*reserve, *bandwidth, *filter_tau, *rate, *i_sd_min]);
        }
    }
    match s.current_disturbance {
        CurrentDisturbance::Off => w.u8(0),
        CurrentDisturbance::DAxis { time_constant } => {
            w.u8(1);
            w.f32(time_constant);
        }
    }
    w.u8(match s.speed_lead {
        SpeedLead::Off => 0,
        SpeedLead::Reversal => 1,
    });
}

fn put_reaching(w: &mut Put, r: &ReachingLawSettings) {
    w.f32(r.k);
    match r.shape {
        Shape::ConstantRate => w.u8(0),
        Shape::Exponential { delta0, alpha, p } => {
            w.u8(1);
            w.f32s(&[delta0, alpha]);
            w.u32(p);
        }
    }
    match r.switching {
        Switching::Sign => w.u8(0),
        Switching::Saturation { epsilon } => {
            w.u8(1);
            w.f32(epsilon);
        }
    }
}

// Struct expressions evaluate their fields in the order written, so every
// `take_*` reads in the order the matching `put_*` writes.
fn take_settings(r: &mut Take) -> DriveSettings {
    DriveSettings {
        motor: MotorParams {
            r_s: r.f32(),
            r_r: r.f32(),
            l_s: r.f32(),
            l_r: r.f32(),
            l_m: r.f32(),
            n_p: r.u32(),
            j: r.f32(),
            f_v: r.f32(),
            psi_r_ref: r.f32(),
        },
        t_s: r.f32(),
        outer_decimation: r.u32(),
        delay: match r.variant(2) {
            0 => ComputationDelay::None,
            _ => ComputationDelay::OnePeriod,
        },
        speed_law: match r.variant(2) {
            0 => SpeedLaw::SlidingMode,
            _ => SpeedLaw::Pi(SpeedPiSettings {
                omega_n: r.f32(),
                zeta: r.f32(),
                i_sq_max: r.f32(),
            }),
        },
        current_law: match r.variant(2) {
            0 => CurrentLaw::SlidingMode,
            _ => CurrentLaw::Pi(CurrentPiSettings { bandwidth: r.f32() }),
        },
        speed: SpeedSmcSettings {
            k_omega: r.f32(),
            reaching: take_reaching(r),
            anti_windup: match r.variant(2) {
                0 => AntiWindup::Hold,
                _ => AntiWindup::Track,
            },
            i_sq_max: r.f32(),
        },
        position: PositionSmcSettings {
            lambda: r.f32(),
            braking: r.f32(),
            reaching: take_reaching(r),
            i_sq_max: r.f32(),
        },
        current_speed: take_current(r),
        current_position: take_current(r),
        reference_derivative: match r.variant(2) {
            0 => ReferenceDerivative::Off,
            _ => ReferenceDerivative::Filtered { tau: r.f32() },
        },
        observer: ObserverSettings { bandwidth: r.f32() },
        load: match r.variant(3) {
            0 => LoadCompensation::None,
            1 => LoadCompensation::Observer,
            _ => LoadCompensation::Measured,
        },
        speed_source: match r.variant(2) {
            0 => SpeedSource::Observer,
            _ => SpeedSource::Sensor,
        },
        flux: FluxModelSettings {
            psi_min: r.f32(),
            curve: {
                let points = r.variant(CURVE_POINTS as u8 + 1);
                let mut c = MagnetizingCurve {
                    points,
                    ..MagnetizingCurve::LINEAR
                };
                for x in c.i.iter_mut() {
                    *x = r.f32();
                }
                for x in c.psi.iter_mut() {
                    *x = r.f32();
                }
                c
            },
        },
        rotor_adaptation: match r.variant(2) {
            0 => RotorAdaptation::Off,
            _ => RotorAdaptation::Mras(MrasSettings {
                k_i: r.f32(),
                k_p: r.f32(),
                tau: r.f32(),
                omega_s_min: r.f32(),
                i_sq_min: r.f32(),
                omega_s_dot_max: r.f32(),
                settle: r.f32(),
                r_min: r.f32(),
                r_max: r.f32(),
                rate_max: r.f32(),
                filtered_gate: r.variant(2) == 1,
            }),
        },
        svm: SvmSettings {
            duty_min: r.f32(),
            duty_max: r.f32(),
        },
        voltage_limit: match r.variant(2) {
            0 => VoltageLimit::Hexagon,
            _ => VoltageLimit::DPriority { fraction: r.f32() },
        },
        encoder_counts_per_rev: r.u32(),
        sensing: match r.variant(3) {
            0 => CurrentSensing::ThreePhase,
            1 => CurrentSensing::TwoPhase,
            _ => CurrentSensing::Selected {
                min_window: r.f32(),
            },
        },
        limits: FaultLimits {
            i_phase_max: r.f32(),
            i_sense_full_scale: r.f32(),
            i_sum_max: r.f32(),
            i_offset_max: r.f32(),
            u_dc_max: r.f32(),
            u_dc_min: r.f32(),
            omega_max: r.f32(),
            encoder_timeout: r.f32(),
            sample_age_max: r.f32(),
            step_interval_max: r.f32(),
            temperature_max: r.f32(),
            magnetizing_timeout: r.f32(),
            phase_open_current: r.f32(),
        },
        calibration_samples: r.u32(),
        magnetized_fraction: r.f32(),
        magnetizing_boost: r.f32(),
        current_slew: Some(r.f32()).filter(|x| *x != 0.0),
        inverter_compensation: match r.variant(2) {
            0 => InverterCompensation::Off,
            _ => InverterCompensation::PhaseError {
                volts: r.f32(),
                i_0: r.f32(),
            },
        },
        field_weakening: match r.variant(2) {
            0 => FieldWeakeningSettings::Off,
            _ => FieldWeakeningSettings::VoltageFeedback {
                reserve: r.f32(),
                bandwidth: r.f32(),
                filter_tau: r.f32(),
                rate: r.f32(),
                i_sd_min: r.f32(),
            },
        },
        current_disturbance: match r.variant(2) {
            0 => CurrentDisturbance::Off,
            _ => CurrentDisturbance::DAxis {
                time_constant: r.f32(),
            },
        },
        speed_lead: match r.variant(2) {
            0 => SpeedLead::Off,
            _ => SpeedLead::Reversal,
        },
    }
}

fn take_current(r: &mut Take) -> CurrentSmcSettings {
    CurrentSmcSettings {
        reaching_d: take_reaching(r),
        reaching_q: take_reaching(r),
    }
}

fn take_reaching(r: &mut Take) -> ReachingLawSettings {
    ReachingLawSettings {
        k: r.f32(),
        shape: match r.variant(2) {
            0 => Shape::ConstantRate,
            _ => Shape::Exponential {
                delta0: r.f32(),
                alpha: r.f32(),
                p: r.u32(),
            },
        },
        switching: match r.variant(2) {
            0 => Switching::Sign,
            _ => Switching::Saturation { epsilon: r.f32() },
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::{STEVAL_IHM023V3 as DEFAULT, STEVAL_IPM15B};

    fn round_trip(s: &DriveSettings, plate: Option<&Nameplate>) {
        let mut buf = [0u8; 1000];
        let n = encode(s, plate, &mut buf).unwrap();
        assert_eq!(decode(&buf[..n]), Some((*s, plate.copied())));
        // One byte short, or one byte left over: not a payload.
        assert_eq!(decode(&buf[..n - 1]), None);
        assert_eq!(decode(&buf[..n + 1]), None);
        // It does not fit one byte less.
        assert_eq!(encode(s, plate, &mut buf[..n - 1]), None);
    }

    #[test]
    fn the_profiles_settings_round_trip() {
        for p in [DEFAULT, STEVAL_IPM15B] {
            let s = p.drive_settings();
            round_trip(&s, None);
            round_trip(&s, Some(&Nameplate::PAPER));
        }
    }

    /// Every variant of every enum, with distinct field values, so that a
    /// field written in one order and read in another shows.
    #[test]
    fn every_variant_round_trips() {
        let mut s = DEFAULT.drive_settings();
        let exp = |k: f32| ReachingLawSettings {
            k,
            shape: Shape::Exponential {
                delta0: k + 0.25,
                alpha: k + 0.5,
                p: 3,
            },
            switching: Switching::Saturation { epsilon: k + 0.75 },
        };
        let plain = |k: f32| ReachingLawSettings {
            k,
            shape: Shape::ConstantRate,
            switching: Switching::Sign,
        };
        s.delay = ComputationDelay::None;
        s.speed_law = SpeedLaw::Pi(SpeedPiSettings {
            omega_n: 11.0,
            zeta: 12.0,
            i_sq_max: 13.0,
        });
        s.current_law = CurrentLaw::Pi(CurrentPiSettings { bandwidth: 14.0 });
        s.speed.reaching = exp(20.0);
        s.position.reaching = plain(30.0);
        s.current_speed.reaching_d = exp(40.0);
        s.current_speed.reaching_q = plain(50.0);
        s.current_position.reaching_d = plain(60.0);
        s.current_position.reaching_q = exp(70.0);
        s.reference_derivative = ReferenceDerivative::Filtered { tau: 15.0 };
        s.load = LoadCompensation::Measured;
        s.speed_source = SpeedSource::Sensor;
        s.rotor_adaptation = RotorAdaptation::Mras(MrasSettings {
            k_i: 1.0,
            k_p: 2.0,
            tau: 3.0,
            omega_s_min: 4.0,
            i_sq_min: 5.0,
            omega_s_dot_max: 6.0,
            settle: 7.0,
            r_min: 8.0,
            r_max: 9.0,
            rate_max: 10.0,
            filtered_gate: true,
        });
        s.voltage_limit = VoltageLimit::DPriority { fraction: 16.0 };
        s.sensing = CurrentSensing::Selected { min_window: 17.0 };
        s.inverter_compensation = InverterCompensation::PhaseError {
            volts: 18.0,
            i_0: 19.0,
        };
        s.field_weakening = FieldWeakeningSettings::VoltageFeedback {
            reserve: 21.0,
            bandwidth: 22.0,
            filter_tau: 23.0,
            rate: 24.0,
            i_sd_min: 25.0,
        };
        s.magnetizing_boost = 26.0;
        s.current_slew = Some(28.0);
        s.current_disturbance = CurrentDisturbance::DAxis {
            time_constant: 27.0,
        };
        s.speed_lead = SpeedLead::Reversal;
        s.speed.anti_windup = AntiWindup::Track;
        s.position.braking = 29.0;
        s.flux.curve = MagnetizingCurve::from_points(
            &[31.0, 32.0, 33.0, 34.0, 35.0, 36.0],
            &[41.0, 42.0, 43.0, 44.0, 45.0, 46.0],
        );
        round_trip(&s, Some(&Nameplate::PAPER));
        s.flux.curve = MagnetizingCurve::from_points(&[1.0, 2.0], &[0.3, 0.5]);
        round_trip(&s, Some(&Nameplate::PAPER));
        s.speed_law = SpeedLaw::SlidingMode;
        s.current_law = CurrentLaw::SlidingMode;
        s.load = LoadCompensation::Observer;
        s.sensing = CurrentSensing::TwoPhase;
        s.rotor_adaptation = RotorAdaptation::Off;
        s.field_weakening = FieldWeakeningSettings::Off;
        s.inverter_compensation = InverterCompensation::Off;
        s.voltage_limit = VoltageLimit::Hexagon;
        s.reference_derivative = ReferenceDerivative::Off;
        s.current_disturbance = CurrentDisturbance::Off;
        s.speed_lead = SpeedLead::Off;
        s.speed.anti_windup = AntiWindup::Hold;
        round_trip(&s, None);
        s.load = LoadCompensation::None;
        s.sensing = CurrentSensing::ThreePhase;
        s.delay = ComputationDelay::OnePeriod;
        s.speed_source = SpeedSource::Observer;
        round_trip(&s, None);
    }

    #[test]
    fn an_unknown_variant_is_refused() {
        let s = DEFAULT.drive_settings();
        let mut buf = [0u8; 1000];
        let n = encode(&s, None, &mut buf).unwrap();
        // The last byte is the nameplate's variant (None).
        assert_eq!(buf[n - 1], 0);
        buf[n - 1] = 2;
        assert_eq!(decode(&buf[..n]), None);
    }

    #[test]
    fn floats_read_back_bit_for_bit() {
        let mut s = DEFAULT.drive_settings();
        s.motor.r_s = f32::from_bits(0x3F80_0001);
        s.t_s = -0.0;
        let mut buf = [0u8; 1000];
        let n = encode(&s, None, &mut buf).unwrap();
        let (back, _) = decode(&buf[..n]).unwrap();
        assert_eq!(back.motor.r_s.to_bits(), 0x3F80_0001);
        assert_eq!(back.t_s.to_bits(), (-0.0f32).to_bits());
    }
}
