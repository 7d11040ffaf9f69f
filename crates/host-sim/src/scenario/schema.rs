//! The scenario file's schema: the run, the plant, the sampling, the
//! profiles, the events and the comparison. The `[controller]` tree is in
//! [`super::controller`].

use std::collections::BTreeMap;

use closed_loop::board::Sampling;
use im_plant::machine::MachineParams;
use im_plant::plant::MechanicsParams;
use im_plant::sensors::{BusSensorParams, CurrentSensorParams};
use serde::Deserialize;

use super::controller::ControllerSection;
use crate::compare::Variant;

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// The scenario's name (output file stem).
    pub name: String,
    /// One or more lines; the first is what `list` prints.
    #[serde(default)]
    pub description: String,
    /// A base scenario this file was merged over (already applied).
    #[serde(default)]
    pub extends: Option<String>,
    /// `drive` (closed loop) or `dol` (the plant on the grid).
    #[serde(default = "default_kind")]
    pub kind: Kind,
    /// End time (s).
    pub duration: f64,
    /// Seed of every random number in the run.
    #[serde(default)]
    pub seed: u64,
    /// A named inverter board (`host-sim boards` lists them): the plant's
    /// current and bus sensors, the dead time, the drive's limits and duty
    /// window come from the firmware's profile, through its own conversion
    /// code; a motor or a bus the board cannot take is refused.
    #[serde(default)]
    pub board: Option<String>,
    /// The plant.
    #[serde(default)]
    pub plant: PlantSection,
    /// The controller (what the drive believes and how it is tuned).
    #[serde(default)]
    pub controller: ControllerSection,
    /// How the controller samples the plant.
    #[serde(default)]
    pub sampling: SamplingSection,
    /// The reference.
    #[serde(default)]
    pub reference: ReferenceSection,
    /// The load torque profile.
    #[serde(default)]
    pub load: LoadSection,
    /// Parameter changes of the plant at given times.
    #[serde(default)]
    pub events: Vec<EventSection>,
    /// The grid, for `kind = "dol"`.
    #[serde(default)]
    pub grid: GridSection,
    /// Named variants run side by side (`robust-inertia`, `compare-smc`).
    #[serde(default)]
    pub variants: Vec<VariantSection>,
    /// How `compare` sets the conventional-SMC gains.
    #[serde(default)]
    pub compare: CompareSection,
    /// The motor's nameplate (read by commissioning; `run` ignores it).
    #[serde(default)]
    pub nameplate: Option<super::nameplate::NameplateSection>,
    /// How `commission` runs (`run` ignores it).
    #[serde(default)]
    pub commission: Option<CommissionSection>,
}

/// `[commission]`: the commissioning run's options.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CommissionSection {
    /// The board's continuous current limit (A, peak); default
    /// `controller.limits.i_phase_max`/1.5.
    pub i_max: Option<f64>,
    /// DC levels of the standstill stage, 4..=9 (default 6).
    pub levels: Option<u32>,
    /// The longest the whole sequence may run (s, simulated; default 600).
    pub max_time: Option<f64>,
    /// A failure to inject (testing the stops): `disconnected`,
    /// `open-phase-a`, `open-phase-b`, `open-phase-c`, `locked-shaft`,
    /// `reversed-encoder`, `encoder-cut`.
    pub inject: Option<Inject>,
}

/// A failure `commission` injects.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Inject {
    /// No motor on the terminals.
    Disconnected,
    /// Phase a open.
    OpenPhaseA,
    /// Phase b open.
    OpenPhaseB,
    /// Phase c open.
    OpenPhaseC,
    /// The shaft cannot turn.
    LockedShaft,
    /// The encoder's A and B swapped.
    ReversedEncoder,
    /// The encoder's lines cut (no counts).
    EncoderCut,
}

fn default_kind() -> Kind {
    Kind::Drive
}

/// What a scenario simulates.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// The drive closed around the plant.
    Drive,
    /// The plant alone on an ideal grid (direct-on-line start).
    Dol,
}

/// `[plant]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSection {
    /// `magnetized` (standstill, ψ_r on the α axis) or `rest` (zero flux).
    pub initial: Initial,
    /// Rotor flux of the magnetized start (Wb).
    pub psi_r0: f64,
    /// T-model parameters.
    pub machine: MachineSection,
    /// Shaft.
    pub mechanics: MechanicsSection,
    /// DC link.
    pub dc_link: DcLinkSection,
    /// Inverter.
    pub inverter: InverterSection,
    /// Phase-current channels.
    pub current_sensor: CurrentSensorSection,
    /// DC-bus channel.
    pub bus_sensor: BusSensorSection,
    /// Encoder.
    pub encoder: EncoderSection,
}

impl Default for PlantSection {
    fn default() -> Self {
        Self {
            initial: Initial::Magnetized,
            psi_r0: 0.99,
            machine: MachineSection::default(),
            mechanics: MechanicsSection::default(),
            dc_link: DcLinkSection::default(),
            inverter: InverterSection::default(),
            current_sensor: CurrentSensorSection::default(),
            bus_sensor: BusSensorSection::default(),
            encoder: EncoderSection::default(),
        }
    }
}

/// Initial state of the plant.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Initial {
    /// Standstill, magnetized steady state.
    Magnetized,
    /// Standstill, zero flux; the drive calibrates and magnetizes first.
    Rest,
}

/// `[plant.machine]`, T-model.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MachineSection {
    /// R_s (Ω).
    pub r_s: f64,
    /// R_r (Ω).
    pub r_r: f64,
    /// L_s (H).
    pub l_s: f64,
    /// L_r (H).
    pub l_r: f64,
    /// L_m (H).
    pub l_m: f64,
    /// Pole pairs.
    pub n_p: u32,
    /// `[plant.machine.saturation]`: the main-flux saturation curve; with
    /// it `l_m` is the unsaturated L_m0. Absent: the linear machine.
    pub saturation: Option<SaturationSection>,
}

/// `[plant.machine.saturation]`: i_m = ψ_m/L_m0·(1 + (β|ψ_m|)^S)
/// (im-plant's `saturation` module).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaturationSection {
    /// β (1/Wb).
    pub beta: f64,
    /// The exponent S.
    pub s: f64,
}

impl Default for MachineSection {
    fn default() -> Self {
        let p = MachineParams::PAPER;
        Self {
            r_s: p.r_s,
            r_r: p.r_r,
            l_s: p.l_s,
            l_r: p.l_r,
            l_m: p.l_m,
            n_p: p.n_p,
            saturation: None,
        }
    }
}

impl MachineSection {
    pub(super) fn params(&self) -> MachineParams {
        MachineParams {
            r_s: self.r_s,
            r_r: self.r_r,
            l_s: self.l_s,
            l_r: self.l_r,
            l_m: self.l_m,
            n_p: self.n_p,
            saturation: self.saturation.map(|c| im_plant::Saturation {
                beta: c.beta,
                s: c.s,
            }),
        }
    }
}

/// `[plant.mechanics]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MechanicsSection {
    /// J (kg·m²).
    pub j: f64,
    /// f_v (N·m·s/rad).
    pub f_v: f64,
}

impl Default for MechanicsSection {
    fn default() -> Self {
        Self {
            j: MechanicsParams::PAPER.j,
            f_v: MechanicsParams::PAPER.f_v,
        }
    }
}

/// `[plant.dc_link]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DcLinkSection {
    /// `stiff` or `capacitor`.
    pub kind: DcLinkKind,
    /// Bus (stiff) or source (capacitor) voltage (V).
    pub u_dc: f64,
    /// Capacitance (F).
    pub c: f64,
    /// Source resistance (Ω).
    pub r_source: f64,
}

/// DC-link model.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum DcLinkKind {
    /// Ideal source.
    Stiff,
    /// Capacitor fed through a resistance.
    Capacitor,
}

impl Default for DcLinkSection {
    fn default() -> Self {
        Self {
            kind: DcLinkKind::Stiff,
            u_dc: 540.0,
            c: 1.0e-3,
            r_source: 1.0,
        }
    }
}

/// `[plant.inverter]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InverterSection {
    /// `switching` or `averaged`.
    pub model: InverterKind,
    /// Dead time (s).
    pub dead_time: f64,
    /// Device drop (V).
    pub v_device: f64,
    /// Longest RK4 step (s).
    pub h_max: f64,
}

/// Inverter model.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum InverterKind {
    /// Switch states with analytic switching instants.
    Switching,
    /// Period-averaged.
    Averaged,
}

impl Default for InverterSection {
    fn default() -> Self {
        Self {
            model: InverterKind::Switching,
            dead_time: 0.0,
            v_device: 0.0,
            h_max: 2e-4,
        }
    }
}

/// `[plant.current_sensor]`: three channels.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurrentSensorSection {
    /// Transresistance (V/A).
    pub gain: f64,
    /// Gain error of each channel (relative).
    pub gain_error: [f64; 3],
    /// Bias (V).
    pub bias: f64,
    /// Offset error of each channel (V).
    pub offset: [f64; 3],
    /// Noise at the pin, RMS (V).
    pub noise_rms: f64,
    /// ADC bits.
    pub bits: u32,
    /// ADC reference (V).
    pub v_ref: f64,
}

impl Default for CurrentSensorSection {
    fn default() -> Self {
        let c = CurrentSensorParams::IDEAL_33A;
        Self {
            gain: c.gain,
            gain_error: [0.0; 3],
            bias: c.bias,
            offset: [0.0; 3],
            noise_rms: 0.0,
            bits: c.adc.bits,
            v_ref: c.adc.v_ref,
        }
    }
}

/// `[plant.bus_sensor]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BusSensorSection {
    /// Divider ratio (V/V).
    pub ratio: f64,
    /// Noise at the pin, RMS (V).
    pub noise_rms: f64,
}

impl Default for BusSensorSection {
    fn default() -> Self {
        Self {
            ratio: BusSensorParams::IDEAL_1000V.ratio,
            noise_rms: 0.0,
        }
    }
}

/// `[plant.encoder]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderSection {
    /// Lines per revolution.
    pub lines: u32,
    /// ×4 decoding.
    pub quadrature: bool,
}

impl Default for EncoderSection {
    fn default() -> Self {
        Self {
            lines: 2500,
            quadrature: true,
        }
    }
}

/// `[sampling]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplingSection {
    /// `digital` or `ideal`.
    pub mode: Sampling,
    /// Control (and PWM) period (s).
    pub t_s: f64,
}

impl Default for SamplingSection {
    fn default() -> Self {
        Self {
            mode: Sampling::Digital,
            t_s: 2e-4,
        }
    }
}

/// `[reference]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceSection {
    /// `speed` (rad/s) or `position` (rad).
    pub kind: ReferenceKind,
    /// Piecewise-constant steps `[t (s), value]`, times non-decreasing.
    pub steps: Vec<[f64; 2]>,
}

/// Which loop the reference drives.
#[derive(Clone, Copy, Debug, Deserialize, serde::Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ReferenceKind {
    /// Speed (rad/s).
    Speed,
    /// Position (rad).
    Position,
}

impl std::fmt::Display for ReferenceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Speed => "speed",
            Self::Position => "position",
        })
    }
}

impl Default for ReferenceSection {
    fn default() -> Self {
        Self {
            kind: ReferenceKind::Speed,
            steps: vec![[0.0, 0.0]],
        }
    }
}

/// `[load]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadSection {
    /// Piecewise-constant load torque `[t (s), T_L (N·m)]`.
    pub steps: Vec<[f64; 2]>,
    /// Speed-proportional part (N·m·s/rad).
    pub k1: f64,
    /// Quadratic part (N·m·s²/rad²).
    pub k2: f64,
}

impl Default for LoadSection {
    fn default() -> Self {
        Self {
            steps: vec![[0.0, 0.0]],
            k1: 0.0,
            k2: 0.0,
        }
    }
}

/// `[[events]]`: plant parameters that change at `at`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventSection {
    /// When (s).
    pub at: f64,
    /// Machine parameters to set.
    #[serde(default)]
    pub machine: Option<MachinePatch>,
    /// Machine parameters to multiply (`r_r = 1.7`: a +70 % step of
    /// whatever R_r the plant has).
    #[serde(default)]
    pub machine_scale: Option<MachinePatch>,
    /// Shaft parameters to change.
    #[serde(default)]
    pub mechanics: Option<MechanicsPatch>,
    /// The bus voltage from then on (V): a stiff bus jumps to it, a
    /// capacitor link's source changes to it.
    #[serde(default)]
    pub u_dc: Option<f64>,
}

/// A partial `[plant.machine]`.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachinePatch {
    /// R_s (Ω).
    pub r_s: Option<f64>,
    /// R_r (Ω).
    pub r_r: Option<f64>,
    /// L_s (H).
    pub l_s: Option<f64>,
    /// L_r (H).
    pub l_r: Option<f64>,
    /// L_m (H).
    pub l_m: Option<f64>,
}

impl MachinePatch {
    /// The field `name` (`r_s`, `r_r`, `l_s`, `l_r`, `l_m`), if given.
    pub fn get(&self, name: &str) -> Option<f64> {
        match name {
            "r_s" => self.r_s,
            "r_r" => self.r_r,
            "l_s" => self.l_s,
            "l_r" => self.l_r,
            "l_m" => self.l_m,
            _ => None,
        }
    }
}

/// A partial `[plant.mechanics]`.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MechanicsPatch {
    /// J (kg·m²).
    pub j: Option<f64>,
    /// f_v (N·m·s/rad).
    pub f_v: Option<f64>,
}

/// `[grid]` of the `dol` scenario.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridSection {
    /// Phase peak voltage (V).
    pub amplitude: f64,
    /// Frequency (Hz).
    pub frequency: f64,
    /// Output interval (s).
    pub output_interval: f64,
    /// RK4 step (s).
    pub h: f64,
}

impl Default for GridSection {
    fn default() -> Self {
        Self {
            amplitude: 310.27,
            frequency: 50.0,
            output_interval: 1e-4,
            h: 1e-5,
        }
    }
}

/// `[[variants]]`: a named set of `key = value` overrides.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantSection {
    /// Output folder name.
    pub name: String,
    /// Dotted keys and their values.
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
}

/// `[compare]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CompareSection {
    /// When not empty, `run` performs the controller comparison with these
    /// variants.
    pub variants: Vec<Variant>,
    /// How the conventional SMC's gains relate to the ERL's.
    pub conventional_gain: ConventionalGain,
    /// |S₀| of the speed surface for the equal-reaching-time rule (rad/s).
    pub s0_speed: f64,
    /// |S₀| of the position surface (rad/s).
    pub s0_position: f64,
    /// |S₀| of the d-current surface (A).
    pub s0_d: f64,
    /// |S₀| of the q-current surface (A).
    pub s0_q: f64,
}

/// Gain rule for conventional SMC in `compare`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ConventionalGain {
    /// The same k as the ERL: the ERL then reaches faster.
    SameK,
    /// k chosen so that (10) equals the ERL's (15) from S₀: the paper's
    /// "same reaching time" comparison.
    SameReachingTime,
}

impl Default for CompareSection {
    fn default() -> Self {
        Self {
            variants: Vec::new(),
            conventional_gain: ConventionalGain::SameReachingTime,
            s0_speed: 1.0,
            s0_position: 1.0,
            s0_d: 1.0,
            s0_q: 1.0,
        }
    }
}
