//! The plant: machine, mechanics, load, DC link and the integrator.
//!
//! # Design
//! One state vector holds the fluxes, the mechanics (Ω, θ unwrapped), the DC
//! bus voltage and five running energies (electrical input, copper losses,
//! air-gap power to the shaft, load work, friction work). They are integrated
//! together by classical fixed-step RK4 over segments in which the excitation
//! is a known function of time (piecewise-constant inverter legs, or a
//! sinusoidal grid), so the energy balance holds to the integrator's accuracy.
//!
//! # Accuracy
//! RK4 has a global error O(h⁴) (the convergence test checks the order). For
//! the paper's motor the fastest eigenvalue is the stator transient
//! R_eq/(σL_s) = 179 1/s and the rotor turns at up to 400 rad/s electrical, so
//! h·|λ| ≤ 0.08 at h = 200 µs: one RK4 step per PWM segment already gives
//! relative errors around 1e-8 per period (docs/plant.md).

use crate::error::{PlantParamError, check, finite, non_negative, positive};
use crate::machine::{Currents, Fluxes, Machine, MachineParams};

/// Mechanical parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MechanicsParams {
    /// Inertia J (kg·m²).
    pub j: f64,
    /// Viscous friction f_v (N·m·s/rad).
    pub f_v: f64,
}

impl MechanicsParams {
    /// The paper's J with this project's f_v (docs/design.md §2).
    pub const PAPER: Self = Self {
        j: 0.0154,
        f_v: 0.002,
    };
}

/// How the shaft moves.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Mechanics {
    /// J dΩ/dt = T_e − T_L(Ω) − f_v Ω.
    Free(MechanicsParams),
    /// The speed is imposed (a dynamometer, or a locked rotor at 0).
    FixedSpeed,
}

/// Load torque T_L(Ω) = t0 + k1·Ω + k2·Ω|Ω| (N·m), positive against motoring.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LoadTorque {
    /// Constant part (N·m).
    pub t0: f64,
    /// Linear part (N·m·s/rad).
    pub k1: f64,
    /// Quadratic part, fan-like (N·m·s²/rad²).
    pub k2: f64,
}

impl LoadTorque {
    /// A constant torque (N·m).
    pub const fn constant(t0: f64) -> Self {
        Self {
            t0,
            k1: 0.0,
            k2: 0.0,
        }
    }

    /// T_L at the speed Ω (rad/s).
    #[inline(always)]
    pub fn at(&self, omega: f64) -> f64 {
        self.t0 + self.k1 * omega + self.k2 * omega * omega.abs()
    }
}

/// The DC link.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DcLink {
    /// An ideal voltage source (V).
    Stiff(f64),
    /// A capacitor fed by a source through a resistance:
    /// C du/dt = (u_source − u)/r_source − i_dc.
    Capacitor {
        /// Capacitance (F).
        c: f64,
        /// Source voltage (V).
        u_source: f64,
        /// Source resistance (Ω).
        r_source: f64,
    },
}

impl DcLink {
    fn validate(&self) -> Result<(), PlantParamError> {
        match *self {
            Self::Stiff(u) => positive("dc_link.u_dc", u).map(|_| ()),
            Self::Capacitor {
                c,
                u_source,
                r_source,
            } => {
                positive("dc_link.c", c)?;
                non_negative("dc_link.u_source", u_source)?;
                positive("dc_link.r_source", r_source)?;
                Ok(())
            }
        }
    }
}

/// What drives the stator during a segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Excitation {
    /// Inverter legs: pole voltage of leg x = frac[x]·u_dc + offset[x] (V);
    /// frac is 0 or 1 for a switch state, a duty for the averaged model. The
    /// DC-link current is Σ frac[x]·i_x.
    Legs {
        /// Fraction of the bus on each pole.
        frac: [f64; 3],
        /// Additive pole voltage (dead-time and device drops) (V).
        offset: [f64; 3],
    },
    /// A balanced grid: u_a = amplitude·cos(ω t + phase), b and c lagging by
    /// 2π/3 and 4π/3, i.e. the αβ vector amplitude·e^(j(ωt + phase)).
    Grid {
        /// Phase peak voltage (V).
        amplitude: f64,
        /// Angular frequency (rad/s).
        omega: f64,
        /// Phase at t = 0 (rad).
        phase: f64,
    },
    /// All switches off with the stator current extinguished: the stator is
    /// open and only the rotor flux evolves (see [`Plant::open_stator`]).
    Open,
}

/// Everything the plant is built from.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PlantParams {
    /// The machine (T-model).
    pub machine: MachineParams,
    /// The shaft.
    pub mechanics: Mechanics,
    /// The load.
    pub load: LoadTorque,
    /// The DC link.
    pub dc_link: DcLink,
}

impl PlantParams {
    /// The paper's motor on a stiff 540 V bus, no load.
    pub const PAPER: Self = Self {
        machine: MachineParams::PAPER,
        mechanics: Mechanics::Free(MechanicsParams::PAPER),
        load: LoadTorque {
            t0: 0.0,
            k1: 0.0,
            k2: 0.0,
        },
        dc_link: DcLink::Stiff(540.0),
    };
}

/// Number of entries of the state vector.
pub const N_STATE: usize = 12;

/// Indices in the state vector.
pub mod ix {
    /// ψ_sα, ψ_sβ, ψ_rα, ψ_rβ (Wb).
    pub const PSI_S_A: usize = 0;
    /// ψ_sβ.
    pub const PSI_S_B: usize = 1;
    /// ψ_rα.
    pub const PSI_R_A: usize = 2;
    /// ψ_rβ.
    pub const PSI_R_B: usize = 3;
    /// Ω (rad/s, mechanical).
    pub const OMEGA: usize = 4;
    /// θ (rad, mechanical, unwrapped).
    pub const THETA: usize = 5;
    /// DC-bus voltage (V).
    pub const U_DC: usize = 6;
    /// ∫ electrical input power (3/2) v·i dt (J).
    pub const E_IN: usize = 7;
    /// ∫ copper losses (J).
    pub const E_CU: usize = 8;
    /// ∫ T_e Ω dt, air gap to shaft (J).
    pub const E_EM: usize = 9;
    /// ∫ T_L Ω dt, work on the load (J).
    pub const E_LOAD: usize = 10;
    /// ∫ f_v Ω² dt, friction (J).
    pub const E_FRIC: usize = 11;
}

/// The plant's state (SI units, see [`ix`]).
pub type StateVector = [f64; N_STATE];

/// The running energies (J) since the plant was built.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// Electrical input at the stator terminals.
    pub input: f64,
    /// Copper losses in stator and rotor.
    pub copper: f64,
    /// Air-gap power converted to the shaft, ∫T_e Ω dt.
    pub electromechanical: f64,
    /// Work done on the load.
    pub load: f64,
    /// Friction losses.
    pub friction: f64,
}

/// The induction machine with its shaft, load and DC link.
#[derive(Clone, Debug)]
pub struct Plant {
    params: PlantParams,
    machine: Machine,
    x: StateVector,
    t: f64,
    /// The unit αβ vector of a disconnected phase's axis, if one is open.
    open_axis: Option<[f64; 2]>,
    /// Where the saturation's solver left off in the last integration
    /// stage, the start for the next (`Machine::currents_from`). It changes
    /// the solver's start, not its root.
    psi_m_hint: [f64; 2],
}

/// The αβ axis of phase `k` (0, 1, 2 for a, b, c) in the amplitude-invariant
/// Clarke frame: the current of phase k is i_s · axis.
fn phase_axis(k: usize) -> [f64; 2] {
    const S3_2: f64 = 0.866_025_403_784_438_6;
    match k {
        0 => [1.0, 0.0],
        1 => [-0.5, S3_2],
        _ => [-0.5, -S3_2],
    }
}

/// `v` without its component along the unit vector `u`.
fn reject(v: [f64; 2], u: [f64; 2]) -> [f64; 2] {
    let c = v[0] * u[0] + v[1] * u[1];
    [v[0] - c * u[0], v[1] - c * u[1]]
}

impl Plant {
    /// A plant at rest, unmagnetized, at t = 0.
    pub fn new(params: PlantParams) -> Result<Self, PlantParamError> {
        let machine = params
            .machine
            .try_build()
            .map_err(|e| e.within("machine"))?;
        Self::validate_rest(&params)?;
        let mut x = [0.0; N_STATE];
        x[ix::U_DC] = match params.dc_link {
            DcLink::Stiff(u) => u,
            DcLink::Capacitor { u_source, .. } => u_source,
        };
        Ok(Self {
            params,
            machine,
            x,
            t: 0.0,
            open_axis: None,
            psi_m_hint: [f64::NAN; 2],
        })
    }

    fn validate_rest(params: &PlantParams) -> Result<(), PlantParamError> {
        if let Mechanics::Free(m) = params.mechanics {
            positive("mechanics.j", m.j)?;
            non_negative("mechanics.f_v", m.f_v)?;
        }
        finite("load.t0", params.load.t0)?;
        finite("load.k1", params.load.k1)?;
        finite("load.k2", params.load.k2)?;
        params.dc_link.validate()
    }

    /// The parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// The validated machine.
    pub fn machine(&self) -> &Machine {
        &self.machine
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The whole state vector.
    pub fn state(&self) -> &StateVector {
        &self.x
    }

    /// Replaces the machine parameters (an R_r step, say). The fluxes,
    /// speed and position are continuous; the currents follow from the new
    /// inductances.
    pub fn set_machine(&mut self, p: MachineParams) -> Result<(), PlantParamError> {
        self.machine = p.try_build().map_err(|e| e.within("machine"))?;
        self.params.machine = p;
        Ok(())
    }

    /// Replaces the mechanics (another J). The speed is continuous.
    pub fn set_mechanics(&mut self, m: Mechanics) -> Result<(), PlantParamError> {
        let mut p = self.params;
        p.mechanics = m;
        Self::validate_rest(&p)?;
        self.params = p;
        Ok(())
    }

    /// Replaces the load.
    pub fn set_load(&mut self, load: LoadTorque) -> Result<(), PlantParamError> {
        let mut p = self.params;
        p.load = load;
        Self::validate_rest(&p)?;
        self.params = p;
        Ok(())
    }

    /// Replaces the DC link. For a stiff link the bus voltage jumps to it.
    pub fn set_dc_link(&mut self, dc: DcLink) -> Result<(), PlantParamError> {
        dc.validate()?;
        if let DcLink::Stiff(u) = dc {
            self.x[ix::U_DC] = u;
        }
        self.params.dc_link = dc;
        Ok(())
    }

    /// Sets the speed (rad/s); with [`Mechanics::FixedSpeed`] it stays there.
    pub fn set_speed(&mut self, omega: f64) -> Result<(), PlantParamError> {
        self.x[ix::OMEGA] = finite("omega", omega)?;
        Ok(())
    }

    /// Sets the fluxes (e.g. [`Machine::magnetized`]).
    pub fn set_fluxes(&mut self, f: Fluxes) {
        self.x[ix::PSI_S_A] = f.psi_s[0];
        self.x[ix::PSI_S_B] = f.psi_s[1];
        self.x[ix::PSI_R_A] = f.psi_r[0];
        self.x[ix::PSI_R_B] = f.psi_r[1];
    }

    /// The fluxes.
    pub fn fluxes(&self) -> Fluxes {
        fluxes_of(&self.x)
    }

    /// Stator and rotor currents (A, αβ).
    pub fn currents(&self) -> Currents {
        // Started where the integration left off: near the root.
        self.machine
            .currents_from(&self.fluxes(), self.psi_m_hint)
            .0
    }

    /// Phase currents a, b, c (A).
    pub fn phase_currents(&self) -> [f64; 3] {
        let i = self.currents().i_s;
        inverse_clarke(i)
    }

    /// Electromagnetic torque (N·m).
    pub fn torque(&self) -> f64 {
        let f = self.fluxes();
        self.machine.torque(&f, &self.currents())
    }

    /// Load torque at the present speed (N·m).
    pub fn load_torque(&self) -> f64 {
        self.params.load.at(self.x[ix::OMEGA])
    }

    /// Speed Ω (rad/s, mechanical).
    pub fn speed(&self) -> f64 {
        self.x[ix::OMEGA]
    }

    /// Position θ (rad, mechanical, unwrapped).
    pub fn position(&self) -> f64 {
        self.x[ix::THETA]
    }

    /// DC-bus voltage (V).
    pub fn u_dc(&self) -> f64 {
        self.x[ix::U_DC]
    }

    /// The running energies.
    pub fn energy(&self) -> Energy {
        Energy {
            input: self.x[ix::E_IN],
            copper: self.x[ix::E_CU],
            electromechanical: self.x[ix::E_EM],
            load: self.x[ix::E_LOAD],
            friction: self.x[ix::E_FRIC],
        }
    }

    /// Magnetic energy stored in the machine (J).
    pub fn magnetic_energy(&self) -> f64 {
        self.machine.magnetic_energy(&self.fluxes())
    }

    /// Kinetic energy of the shaft (J), 0 at a fixed speed.
    pub fn kinetic_energy(&self) -> f64 {
        match self.params.mechanics {
            Mechanics::Free(m) => 0.5 * m.j * self.x[ix::OMEGA] * self.x[ix::OMEGA],
            Mechanics::FixedSpeed => 0.0,
        }
    }

    /// Extinguishes the stator current at once (the switches are off and the
    /// current has decayed through the diodes): ψ_s = (L_m/L_r)ψ_r. The
    /// magnetic energy of the stator current leaves the energy account here
    /// (into the DC link, not modelled).
    pub fn open_stator(&mut self) {
        if self.machine.saturation().is_some() {
            let (psi_s, _) = self
                .machine
                .open_stator_state([self.x[ix::PSI_R_A], self.x[ix::PSI_R_B]]);
            self.x[ix::PSI_S_A] = psi_s[0];
            self.x[ix::PSI_S_B] = psi_s[1];
            return;
        }
        let p = &self.params.machine;
        let k = p.l_m / p.l_r;
        self.x[ix::PSI_S_A] = k * self.x[ix::PSI_R_A];
        self.x[ix::PSI_S_B] = k * self.x[ix::PSI_R_B];
    }

    /// With saturation and an open phase along `u`: moves ψ_s along u until
    /// i_s·u = 0 (a scalar root; the secant L_m of the present state gives
    /// each next estimate, ψ_s·u = k ψ_r·u).
    fn project_open_phase(&mut self, u: [f64; 2]) {
        for _ in 0..50 {
            let f = self.fluxes();
            let k = self.machine.stator_rotor_ratio(&f);
            let target = k * (f.psi_r[0] * u[0] + f.psi_r[1] * u[1]);
            let now = f.psi_s[0] * u[0] + f.psi_s[1] * u[1];
            let d = target - now;
            self.x[ix::PSI_S_A] += d * u[0];
            self.x[ix::PSI_S_B] += d * u[1];
            let scale = libm::fabs(now) + libm::fabs(target) + 1e-300;
            if !(libm::fabs(d) > 1e-15 * scale) {
                break;
            }
        }
    }

    /// Disconnects stator phase `k` (0, 1, 2 for a, b, c) from the inverter,
    /// or reconnects every phase (`None`): a broken cable or a blown fuse.
    ///
    /// The star point is isolated, so an open phase forces its current to
    /// zero: the current vector loses its component along that phase's
    /// axis, and the other two windings in series see the voltage between
    /// their two poles. On opening, the phase's current is extinguished at
    /// once (like [`Plant::open_stator`], for one axis); its magnetic energy
    /// leaves the energy account.
    pub fn set_open_phase(&mut self, k: Option<usize>) {
        self.open_axis = k.map(|k| phase_axis(k.min(2)));
        if let (Some(u), Some(_)) = (self.open_axis, self.machine.saturation()) {
            self.project_open_phase(u);
        } else if let Some(u) = self.open_axis {
            // ψ_s·u = (L_m/L_r) ψ_r·u makes i_s·u = 0.
            let p = &self.params.machine;
            let kr = p.l_m / p.l_r;
            let psi_s = [self.x[ix::PSI_S_A], self.x[ix::PSI_S_B]];
            let psi_r = [self.x[ix::PSI_R_A], self.x[ix::PSI_R_B]];
            let target = kr * (psi_r[0] * u[0] + psi_r[1] * u[1]);
            let now = psi_s[0] * u[0] + psi_s[1] * u[1];
            self.x[ix::PSI_S_A] += (target - now) * u[0];
            self.x[ix::PSI_S_B] += (target - now) * u[1];
        }
    }

    /// The open phase's αβ axis, if one is open.
    pub fn open_phase_axis(&self) -> Option<[f64; 2]> {
        self.open_axis
    }

    /// The stator voltage (V, αβ) that `exc` applies at time `t` and state `x`.
    #[inline(always)]
    fn stator_voltage(&self, exc: &Excitation, t: f64, u_dc: f64) -> [f64; 2] {
        match *exc {
            Excitation::Legs { frac, offset } => {
                let p = [
                    frac[0] * u_dc + offset[0],
                    frac[1] * u_dc + offset[1],
                    frac[2] * u_dc + offset[2],
                ];
                clarke(p)
            }
            Excitation::Grid {
                amplitude,
                omega,
                phase,
            } => {
                let a = omega * t + phase;
                [amplitude * libm::cos(a), amplitude * libm::sin(a)]
            }
            Excitation::Open => [0.0, 0.0],
        }
    }

    /// The right-hand side at (t, x).
    #[inline(always)]
    fn rhs(&mut self, exc: &Excitation, t: f64, x: &StateVector) -> StateVector {
        let m = &self.machine;
        let f = fluxes_of(x);
        let (mut i, psi_m) = m.currents_from(&f, self.psi_m_hint);
        self.psi_m_hint = psi_m;
        let omega = x[ix::OMEGA];
        let u_dc = x[ix::U_DC];
        let open = matches!(exc, Excitation::Open);
        let v = if open {
            // Open stator: i_s = 0, ψ_s follows (L_m/L_r)ψ_r.
            i.i_s = [0.0, 0.0];
            i.i_r = m.open_stator_state(f.psi_r).1;
            [0.0, 0.0]
        } else {
            let v = self.stator_voltage(exc, t, u_dc);
            // An open phase: only the voltage across the two connected
            // windings (perpendicular to its axis) drives current.
            match self.open_axis {
                Some(u) => reject(v, u),
                None => v,
            }
        };
        let mut d = m.flux_derivative(&f, &i, v, m.n_p() * omega);
        if open {
            // (With saturation the ratio is the secant one; the step ends
            // with ψ_s projected onto the constraint.)
            let k = m.stator_rotor_ratio(&f);
            d.psi_s = [k * d.psi_r[0], k * d.psi_r[1]];
        } else if let Some(u) = self.open_axis {
            // Keep i_s·u = 0: the stator flux follows (L_m/L_r)ψ_r along u
            // (with saturation, the secant ratio; the step ends with a
            // projection onto the constraint).
            let k = m.stator_rotor_ratio(&f);
            let along = k * (d.psi_r[0] * u[0] + d.psi_r[1] * u[1]);
            let perp = reject(d.psi_s, u);
            d.psi_s = [perp[0] + along * u[0], perp[1] + along * u[1]];
        }
        let t_e = m.torque(&f, &i);
        let t_l = self.params.load.at(omega);
        let (d_omega, f_v) = match self.params.mechanics {
            Mechanics::Free(mp) => ((t_e - t_l - mp.f_v * omega) / mp.j, mp.f_v),
            Mechanics::FixedSpeed => (0.0, 0.0),
        };
        let d_u_dc = match (self.params.dc_link, exc) {
            (
                DcLink::Capacitor {
                    c,
                    u_source,
                    r_source,
                },
                Excitation::Legs { frac, .. },
            ) => {
                let ip = inverse_clarke(i.i_s);
                let i_dc = frac[0] * ip[0] + frac[1] * ip[1] + frac[2] * ip[2];
                ((u_source - u_dc) / r_source - i_dc) / c
            }
            (
                DcLink::Capacitor {
                    c,
                    u_source,
                    r_source,
                },
                _,
            ) => ((u_source - u_dc) / r_source) / c,
            (DcLink::Stiff(_), _) => 0.0,
        };
        let p_in = 1.5 * (v[0] * i.i_s[0] + v[1] * i.i_s[1]);
        [
            d.psi_s[0],
            d.psi_s[1],
            d.psi_r[0],
            d.psi_r[1],
            d_omega,
            omega,
            d_u_dc,
            p_in,
            m.copper_loss(&i),
            t_e * omega,
            t_l * omega,
            f_v * omega * omega,
        ]
    }

    /// Integrates over `duration` seconds under `exc` with RK4 steps no longer
    /// than `h_max` (at least one step).
    pub fn integrate(&mut self, exc: &Excitation, duration: f64, h_max: f64) {
        if !(duration > 0.0) {
            return;
        }
        let n = if duration <= h_max {
            1
        } else {
            libm::ceil(duration / h_max) as usize
        };
        let h = duration / n as f64;
        for _ in 0..n {
            self.rk4(exc, h);
        }
    }

    /// One RK4 step of length h.
    #[inline]
    pub fn rk4(&mut self, exc: &Excitation, h: f64) {
        let t = self.t;
        let x = self.x;
        let k1 = self.rhs(exc, t, &x);
        let k2 = self.rhs(exc, t + 0.5 * h, &axpy(&x, 0.5 * h, &k1));
        let k3 = self.rhs(exc, t + 0.5 * h, &axpy(&x, 0.5 * h, &k2));
        let k4 = self.rhs(exc, t + h, &axpy(&x, h, &k3));
        let h6 = h / 6.0;
        for j in 0..N_STATE {
            self.x[j] = x[j] + h6 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
        }
        if matches!(exc, Excitation::Open) {
            // Keep the open-stator constraint exact against rounding.
            self.open_stator();
        } else if let (Some(u), Some(_)) = (self.open_axis, self.machine.saturation()) {
            self.project_open_phase(u);
        }
        self.t = t + h;
    }

    /// Overrides the simulated time (s), e.g. to start a scenario at t₀.
    pub fn set_time(&mut self, t: f64) -> Result<(), PlantParamError> {
        self.t = check("t", t, true, "finite")?;
        Ok(())
    }
}

#[inline(always)]
fn axpy(x: &StateVector, a: f64, y: &StateVector) -> StateVector {
    let mut r = *x;
    for j in 0..N_STATE {
        r[j] += a * y[j];
    }
    r
}

#[inline(always)]
fn fluxes_of(x: &StateVector) -> Fluxes {
    Fluxes {
        psi_s: [x[ix::PSI_S_A], x[ix::PSI_S_B]],
        psi_r: [x[ix::PSI_R_A], x[ix::PSI_R_B]],
    }
}

const SQRT_3: f64 = 1.732_050_807_568_877_2;

/// Amplitude-invariant Clarke transform of three pole or phase values; the
/// common mode drops out.
#[inline(always)]
pub fn clarke(p: [f64; 3]) -> [f64; 2] {
    [(2.0 * p[0] - p[1] - p[2]) / 3.0, (p[1] - p[2]) / SQRT_3]
}

/// Inverse Clarke transform (no zero sequence).
#[inline(always)]
pub fn inverse_clarke(x: [f64; 2]) -> [f64; 3] {
    let h = 0.5 * SQRT_3 * x[1];
    [x[0], -0.5 * x[0] + h, -0.5 * x[0] - h]
}
