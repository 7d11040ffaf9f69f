//! The motor space: a generator of plausible induction motors from
//! per-unit ranges, the boards scaled to them, and the property test that
//! commissions each and checks its designed drive (`host-sim
//! commission-sweep`, [`sweep`]).
//!
//! # A motor from per-unit ranges
//! A motor is drawn as its rating class (power, line voltage, frequency,
//! poles) and a T-model circuit in per unit of its own impedance base
//! Z_b = V²_LL/S_b, S_b = P/(η·cos φ) with η·cos φ from [`eta_pf_guess`]
//! (only a scale: the rated current comes from the circuit afterwards). The
//! ranges are log-uniform around a trend in the rated power P (kW), each
//! anchored on published machines (docs/commissioning.md, "The motor
//! space", gives the table and the anchors):
//!
//! | quantity | trend | spread |
//! |---|---|---|
//! | r_s (pu) | 0.04·P^−0.18 | ×[0.6, 2.4] |
//! | r_r (pu, referred) | 0.035·P^−0.15 | ×[0.5, 3.0] |
//! | x_ls + x_lr (pu) | — | [0.1, 0.3], the stator's share [0.4, 0.6] |
//! | x_m (pu, secant at the no-load rated flux) | 1.9·P^0.12 | ×[0.6, 1.35] |
//! | saturation | i_m = ψ/L_m0·(1 + (βψ)^S) | S ∈ [5, 9], (βψ_n)^S ∈ [0.15, 0.6] |
//! | J (kg·m²) | 2·10⁻⁴·T^1.25 | ×[1, 20] (log-uniform) |
//! | friction at rated speed | — | [0.2, 2] % of rated torque |
//!
//! The nameplate is then the circuit's own: the slip at which the saturated
//! circuit delivers the rated shaft power at rated voltage and frequency
//! (im-plant's [`EquivalentCircuit`]) gives the rated speed (rounded to the
//! rpm, as plates are) and current (three significant digits). A draw whose
//! rated point is not that of a real motor (rated slip outside
//! [`SLIP_RANGE`], breakdown torque under [`BREAKDOWN_MIN`] times rated,
//! power factor under [`PF_MIN`], efficiency under [`ETA_MIN`]) is drawn
//! again; the count of such redraws is reported.

pub mod board;
pub mod duties;
pub mod sweep;

use im_plant::Rng;
use im_plant::machine::MachineParams;
use im_plant::saturation::Saturation;
use im_plant::steady_state::EquivalentCircuit;

/// The rated slips a generated motor may have (NEMA design A/B motors from
/// 0.5 % at MW ratings to 8 % at 100 W).
pub const SLIP_RANGE: (f64, f64) = (0.004, 0.09);
/// The smallest breakdown torque over rated torque accepted (IEC 60034-1
/// requires 1.6 for cage motors).
pub const BREAKDOWN_MIN: f64 = 1.6;
/// The smallest rated power factor accepted.
pub const PF_MIN: f64 = 0.55;
/// The smallest rated efficiency accepted (the circuit's copper losses
/// and friction only).
pub const ETA_MIN: f64 = 0.55;

/// The smallest and largest rated power drawn (W).
pub const POWER_RANGE: (f64, f64) = (100.0, 2.0e6);

/// A voltage class: line-to-line RMS voltage, frequency, and the rated
/// powers motors are built for at that voltage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoltageClass {
    /// Line-to-line RMS voltage (V).
    pub voltage: f64,
    /// Supply frequency (Hz).
    pub frequency: f64,
    /// Smallest rated power built at this voltage (W).
    pub p_min: f64,
    /// Largest (W).
    pub p_max: f64,
}

/// The voltage classes, low to medium voltage (IEC 60038 and NEMA MG 1
/// utilization voltages; the power ranges are those catalogues list).
pub const VOLTAGE_CLASSES: [VoltageClass; 11] = [
    VoltageClass {
        voltage: 208.0,
        frequency: 60.0,
        p_min: 100.0,
        p_max: 75e3,
    },
    VoltageClass {
        voltage: 230.0,
        frequency: 60.0,
        p_min: 100.0,
        p_max: 110e3,
    },
    VoltageClass {
        voltage: 230.0,
        frequency: 50.0,
        p_min: 100.0,
        p_max: 30e3,
    },
    VoltageClass {
        voltage: 380.0,
        frequency: 50.0,
        p_min: 180.0,
        p_max: 630e3,
    },
    VoltageClass {
        voltage: 400.0,
        frequency: 50.0,
        p_min: 180.0,
        p_max: 800e3,
    },
    VoltageClass {
        voltage: 460.0,
        frequency: 60.0,
        p_min: 180.0,
        p_max: 800e3,
    },
    VoltageClass {
        voltage: 575.0,
        frequency: 60.0,
        p_min: 750.0,
        p_max: 1.0e6,
    },
    VoltageClass {
        voltage: 690.0,
        frequency: 50.0,
        p_min: 5.5e3,
        p_max: 2.0e6,
    },
    VoltageClass {
        voltage: 2300.0,
        frequency: 60.0,
        p_min: 150e3,
        p_max: 2.0e6,
    },
    VoltageClass {
        voltage: 3300.0,
        frequency: 50.0,
        p_min: 160e3,
        p_max: 2.0e6,
    },
    VoltageClass {
        voltage: 4160.0,
        frequency: 60.0,
        p_min: 200e3,
        p_max: 2.0e6,
    },
];

/// The rated efficiency times power factor assumed for the impedance
/// base only (a scale: the generated motor's own rated point follows from
/// its circuit): 0.55 at 100 W to 0.85 at 1 MW.
pub fn eta_pf_guess(power: f64) -> f64 {
    (0.55 + 0.075 * libm::log10(power / 100.0)).clamp(0.55, 0.85)
}

/// The nameplate of a generated motor, as a scenario's `[nameplate]` has
/// it (and as printed: speed in whole rpm, current to three significant
/// digits).
pub type Plate = crate::scenario::nameplate::NameplateSection;

/// A generated motor: the true plant and the nameplate derived from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motor {
    /// The T-model with its saturation (l_m is L_m0).
    pub machine: MachineParams,
    /// Inertia (kg·m²).
    pub j: f64,
    /// Viscous friction (N·m·s/rad).
    pub f_v: f64,
    /// The nameplate.
    pub plate: Plate,
    /// The circuit's rated point: slip, torque (N·m), power factor,
    /// efficiency, breakdown over rated torque.
    pub rated: RatedPoint,
    /// The secant L_m at the no-load rated flux (H).
    pub l_m_rated: f64,
    /// The no-load rated magnetizing flux (Wb, peak).
    pub psi_n: f64,
}

/// The generated motor's rated point, from its circuit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RatedPoint {
    /// Slip.
    pub slip: f64,
    /// Shaft torque (N·m).
    pub torque: f64,
    /// Mechanical speed (rad/s).
    pub omega: f64,
    /// Stator current (A RMS).
    pub current: f64,
    /// Power factor.
    pub power_factor: f64,
    /// Efficiency (copper losses and friction).
    pub efficiency: f64,
    /// Breakdown torque over rated.
    pub breakdown: f64,
}

impl Motor {
    /// The rotor time constant L_r/R_r of the T model at the rated secant
    /// inductance (s).
    pub fn tau_r(&self) -> f64 {
        let m = &self.machine;
        (m.l_r - m.l_m + self.l_m_rated) / m.r_r
    }

    /// The mechanical time constant J·Ω_n/T_n (s).
    pub fn t_mech(&self) -> f64 {
        self.j * self.rated.omega / self.rated.torque
    }

    /// Pole pairs.
    pub fn n_p(&self) -> u32 {
        self.machine.n_p
    }
}

/// What [`draw`] did: the motor and how many draws were refused on the
/// way.
#[derive(Clone, Copy, Debug)]
pub struct Drawn {
    /// The motor.
    pub motor: Motor,
    /// Draws refused as implausible before this one.
    pub redraws: u32,
}

fn log_uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    libm::exp(libm::log(lo) + rng.uniform() * (libm::log(hi) - libm::log(lo)))
}

fn uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    lo + rng.uniform() * (hi - lo)
}

/// One motor from the generator's ranges. Deterministic in `rng`.
pub fn draw(rng: &mut Rng) -> Drawn {
    let mut redraws = 0;
    loop {
        if let Some(motor) = try_draw(rng) {
            return Drawn { motor, redraws };
        }
        redraws += 1;
    }
}

/// The candidate for a motor; `None` when its rated point is implausible.
fn try_draw(rng: &mut Rng) -> Option<Motor> {
    let power = log_uniform(rng, POWER_RANGE.0, POWER_RANGE.1);
    let classes: Vec<&VoltageClass> = VOLTAGE_CLASSES
        .iter()
        .filter(|c| c.p_min <= power && power <= c.p_max)
        .collect();
    let class = classes[(rng.uniform() * classes.len() as f64) as usize % classes.len()];
    // Poles: four most often, two and six next, eight for the larger
    // machines only.
    let u = rng.uniform();
    let poles = if power < 750.0 {
        if u < 0.4 {
            2
        } else if u < 0.85 {
            4
        } else {
            6
        }
    } else if u < 0.25 {
        2
    } else if u < 0.7 {
        4
    } else if u < 0.9 {
        6
    } else {
        8
    };
    let n_p = poles / 2;
    let p_kw = power / 1000.0;
    let s_base = power / eta_pf_guess(power);
    let z_base = class.voltage * class.voltage / s_base;
    let omega_e = core::f64::consts::TAU * class.frequency;
    let r_s = z_base * 0.04 * libm::pow(p_kw, -0.18) * log_uniform(rng, 0.6, 2.4);
    let r_r = z_base * 0.035 * libm::pow(p_kw, -0.15) * log_uniform(rng, 0.5, 3.0);
    let x_l = uniform(rng, 0.1, 0.3);
    let share = uniform(rng, 0.4, 0.6);
    let l_ls = z_base * x_l * share / omega_e;
    let l_lr = z_base * x_l * (1.0 - share) / omega_e;
    let l_m = z_base * 1.9 * libm::pow(p_kw, 0.12) * log_uniform(rng, 0.6, 1.35) / omega_e;
    let s_exp = uniform(rng, 5.0, 9.0);
    let a = uniform(rng, 0.15, 0.6);
    let v_peak = class.voltage * core::f64::consts::SQRT_2 / libm::sqrt(3.0);
    // The no-load rated flux on the linear circuit with the secant L_m
    // (which is the saturated machine's at that flux by construction).
    let psi_n = {
        let (re, im) = (r_s, omega_e * (l_ls + l_m));
        let i0 = v_peak / libm::sqrt(re * re + im * im);
        l_m * i0
    };
    let l_m0 = (1.0 + a) * l_m;
    let machine = MachineParams {
        r_s,
        r_r,
        l_s: l_ls + l_m0,
        l_r: l_lr + l_m0,
        l_m: l_m0,
        n_p,
        saturation: Some(Saturation {
            beta: libm::pow(a, 1.0 / s_exp) / psi_n,
            s: s_exp,
        }),
    };
    machine.try_build().ok()?;
    let omega_sync = omega_e / f64::from(n_p);
    let t_guess = power / omega_sync;
    let j = 2e-4 * libm::pow(t_guess, 1.25) * log_uniform(rng, 1.0, 20.0);
    let friction_share = uniform(rng, 0.002, 0.02);
    let f_v = friction_share * t_guess / omega_sync;
    let circuit = EquivalentCircuit::new(machine);
    let op = circuit.operating_point(v_peak, omega_e, |w| power / w + f_v * w)?;
    let slip = op.slip;
    if !(SLIP_RANGE.0..=SLIP_RANGE.1).contains(&slip) {
        return None;
    }
    let torque = power / op.omega_m;
    let bd = circuit.breakdown(v_peak, omega_e);
    let breakdown = bd.torque / torque;
    let p_in = 1.5 * v_peak * op.i_s * op.power_factor;
    let efficiency = power / p_in;
    if breakdown < BREAKDOWN_MIN || op.power_factor < PF_MIN || efficiency < ETA_MIN {
        return None;
    }
    let current_rms = op.i_s / core::f64::consts::SQRT_2;
    let rpm = libm::round(60.0 * op.omega_m / core::f64::consts::TAU);
    // A plate's current to three significant digits.
    let digits = libm::floor(libm::log10(current_rms)) - 2.0;
    let scale = libm::pow(10.0, digits);
    let current = libm::round(current_rms / scale) * scale;
    Some(Motor {
        machine,
        j,
        f_v,
        plate: Plate {
            power,
            voltage: class.voltage,
            current,
            frequency: class.frequency,
            speed: rpm,
        },
        rated: RatedPoint {
            slip,
            torque,
            omega: op.omega_m,
            current: current_rms,
            power_factor: op.power_factor,
            efficiency,
            breakdown,
        },
        l_m_rated: l_m,
        psi_n,
    })
}

/// The `i`th motor of the sample of `seed`: each index has its own
/// generator, so one motor is reproduced alone.
pub fn motor(seed: u64, i: u64) -> Drawn {
    let mut rng = Rng::new(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ i);
    draw(&mut rng)
}

/// The motors `first..first + count` of the sample `seed`, one line each:
/// rating, per-unit circuit, rated point, τ_r, J and the redraws.
pub fn listing(seed: u64, first: u64, count: u64) -> String {
    let mut out = String::from(
        "index      P (W)      V   f  poles   I (A)   rpm   slip  cos φ   η     T_b/T  r_s pu  r_r pu  x_l pu  x_m pu  τ_r (s)  J (kg·m²)  t_m (s) redraws\n",
    );
    for i in first..first + count {
        let d = motor(seed, i);
        let m = &d.motor;
        let p = &m.plate;
        let omega_e = core::f64::consts::TAU * p.frequency;
        let z = p.voltage / (libm::sqrt(3.0) * p.current);
        let mc = &m.machine;
        out += &format!(
            "{i:>5} {:>10.1} {:>6} {:>3} {:>3} {:>9.3} {:>6} {:.4} {:.3} {:.3} {:>5.2} {:>7.4} {:>7.4} {:>7.4} {:>7.3} {:>8.3} {:>10.4e} {:>7.3} {:>3}\n",
            p.power,
            p.voltage,
            p.frequency,
            2 * mc.n_p,
            p.current,
            p.speed,
            m.rated.slip,
            m.rated.power_factor,
            m.rated.efficiency,
            m.rated.breakdown,
            mc.r_s / z,
            mc.r_r / z,
            omega_e * (mc.l_s + mc.l_r - 2.0 * mc.l_m) / z,
            omega_e * m.l_m_rated / z,
            m.tau_r(),
            m.j,
            m.t_mech(),
            d.redraws
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_motors_meet_their_own_nameplates() {
        for i in 0..200 {
            let d = motor(7, i);
            let m = d.motor;
            let p = m.plate;
            assert!((POWER_RANGE.0..=POWER_RANGE.1).contains(&p.power));
            let sync = 60.0 * p.frequency / f64::from(m.n_p());
            let slip = 1.0 - p.speed / sync;
            assert!(
                (slip - m.rated.slip).abs() < 0.5 / sync + 1e-9,
                "{i}: plate slip {slip} against the circuit's {}",
                m.rated.slip
            );
            assert!((p.current / m.rated.current - 1.0).abs() < 5e-3);
            assert!(m.rated.breakdown >= BREAKDOWN_MIN);
            // The secant at the no-load rated flux is the drawn L_m.
            let sat = m.machine.saturation.unwrap();
            let l = sat.secant(m.machine.l_m, m.psi_n);
            assert!((l / m.l_m_rated - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn the_sample_spans_the_range() {
        let motors: Vec<Motor> = (0..400).map(|i| motor(1, i).motor).collect();
        let min = motors
            .iter()
            .map(|m| m.plate.power)
            .fold(f64::MAX, f64::min);
        let max = motors.iter().map(|m| m.plate.power).fold(0.0, f64::max);
        assert!(min < 200.0 && max > 1.0e6, "{min} {max}");
        assert!(motors.iter().any(|m| m.plate.voltage >= 4000.0));
        assert!(motors.iter().any(|m| m.plate.voltage <= 210.0));
        assert!(motors.iter().any(|m| m.n_p() == 4));
        assert!(motors.iter().any(|m| m.n_p() == 1));
        assert!(motors.iter().any(|m| m.tau_r() > 1.0));
    }
}
