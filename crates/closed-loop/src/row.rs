//! One row per control period: what host-sim writes to its CSV and what
//! the PIL image streams back over semihosting.

use erl_core::Drive;

use crate::board::HostBoard;

/// The CSV columns of a drive run, in order (SI units).
pub const COLUMNS: [&str; 30] = [
    "t",
    "speed_ref",
    "speed",
    "pos_ref",
    "pos",
    "i_sd_ref",
    "i_sd",
    "i_sq_ref",
    "i_sq",
    "i_a",
    "i_b",
    "i_c",
    "flux_rd",
    "flux_rq",
    "flux_est",
    "torque",
    "load_torque",
    "u_sd",
    "u_sq",
    "duty_a",
    "duty_b",
    "duty_c",
    "s_speed",
    "s_pos",
    "s_d",
    "s_q",
    "u_dc",
    "mode",
    "r_r_est",
    "r_r_gate",
];

/// One control period, as written to the CSV.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Row {
    /// Time (s).
    pub t: f64,
    /// Ω* (rad/s).
    pub speed_ref: f64,
    /// Ω of the plant (rad/s).
    pub speed: f64,
    /// θ* (rad).
    pub pos_ref: f64,
    /// θ of the plant, unwrapped (rad).
    pub pos: f64,
    /// i_sd* (A).
    pub i_sd_ref: f64,
    /// The plant's stator current in the controller's frame, d (A).
    pub i_sd: f64,
    /// i_sq* (A).
    pub i_sq_ref: f64,
    /// q (A).
    pub i_sq: f64,
    /// Plant phase currents (A).
    pub i_abc: [f64; 3],
    /// The plant's rotor flux in the controller's frame and model (the
    /// inverse-Γ ψ_R for an inverse-Γ controller), d (Wb).
    pub flux_rd: f64,
    /// q (Wb): the orientation error.
    pub flux_rq: f64,
    /// The controller's flux estimate (Wb).
    pub flux_est: f64,
    /// Electromagnetic torque of the plant (N·m).
    pub torque: f64,
    /// Load torque (N·m).
    pub load_torque: f64,
    /// Realized voltage in the controller's frame (V).
    pub u_sd: f64,
    /// q (V).
    pub u_sq: f64,
    /// Duties.
    pub duty: [f64; 3],
    /// S_Ω (rad/s).
    pub s_speed: f64,
    /// S_θ (rad/s).
    pub s_pos: f64,
    /// S_d (A).
    pub s_d: f64,
    /// S_q (A).
    pub s_q: f64,
    /// DC-bus voltage of the plant (V).
    pub u_dc: f64,
    /// The drive's mode code.
    pub mode: u8,
    /// The controller's rotor-resistance estimate R̂_r (Ω).
    pub r_r_est: f64,
    /// The adaptation's gate code (erl-core's `MrasGate`: 0 adapting).
    pub r_r_gate: u8,
}

impl Row {
    /// The row from its values in [`COLUMNS`] order (the inverse of
    /// [`Row::values`]; the mode is rounded back to its code).
    pub fn from_values(v: &[f64; 30]) -> Self {
        Self {
            t: v[0],
            speed_ref: v[1],
            speed: v[2],
            pos_ref: v[3],
            pos: v[4],
            i_sd_ref: v[5],
            i_sd: v[6],
            i_sq_ref: v[7],
            i_sq: v[8],
            i_abc: [v[9], v[10], v[11]],
            flux_rd: v[12],
            flux_rq: v[13],
            flux_est: v[14],
            torque: v[15],
            load_torque: v[16],
            u_sd: v[17],
            u_sq: v[18],
            duty: [v[19], v[20], v[21]],
            s_speed: v[22],
            s_pos: v[23],
            s_d: v[24],
            s_q: v[25],
            u_dc: v[26],
            mode: v[27] as u8,
            r_r_est: v[28],
            r_r_gate: v[29] as u8,
        }
    }

    /// The values in [`COLUMNS`] order.
    pub fn values(&self) -> [f64; 30] {
        [
            self.t,
            self.speed_ref,
            self.speed,
            self.pos_ref,
            self.pos,
            self.i_sd_ref,
            self.i_sd,
            self.i_sq_ref,
            self.i_sq,
            self.i_abc[0],
            self.i_abc[1],
            self.i_abc[2],
            self.flux_rd,
            self.flux_rq,
            self.flux_est,
            self.torque,
            self.load_torque,
            self.u_sd,
            self.u_sq,
            self.duty[0],
            self.duty[1],
            self.duty[2],
            self.s_speed,
            self.s_pos,
            self.s_d,
            self.s_q,
            self.u_dc,
            self.mode as f64,
            self.r_r_est,
            self.r_r_gate as f64,
        ]
    }
}

/// The plant's rotor flux (Wb, αβ) in the controller's model: the T
/// model's ψ_r, or for a controller in the inverse-Γ form (its `l_m` equal
/// to its `l_r`, as commissioning identifies it) the inverse-Γ rotor flux
/// ψ_R = (L_m/L_r)·ψ_r with the plant's present L_m: the secant
/// |ψ_r − L_lr·i_r|/|i_s + i_r| of its magnetizing branch.
fn model_rotor_flux(drive: &Drive, b: &HostBoard) -> [f64; 2] {
    let psi_r = b.plant.fluxes().psi_r;
    let m = &drive.config().settings().motor;
    let p = &b.plant.params().machine;
    let l_lr = p.l_r - p.l_m;
    if m.l_m != m.l_r || l_lr <= 0.0 {
        return psi_r;
    }
    let c = b.plant.currents();
    let i_m = [c.i_s[0] + c.i_r[0], c.i_s[1] + c.i_r[1]];
    let psi_m = [psi_r[0] - l_lr * c.i_r[0], psi_r[1] - l_lr * c.i_r[1]];
    let i = libm::hypot(i_m[0], i_m[1]);
    let l_m = if i > 1e-6 {
        libm::hypot(psi_m[0], psi_m[1]) / i
    } else {
        p.l_m
    };
    let k = l_m / (l_m + l_lr);
    [k * psi_r[0], k * psi_r[1]]
}

/// The row of period time `t`: the plant's true values (currents and fluxes
/// rotated into the controller's frame) and the drive's telemetry.
pub fn record(t: f64, drive: &Drive, b: &HostBoard) -> Row {
    let tel = drive.telemetry();
    let (s, c) = libm::sincos(tel.theta_s as f64);
    let rot = |x: [f64; 2]| [x[0] * c + x[1] * s, -x[0] * s + x[1] * c];
    let i = b.plant.currents();
    let i_dq = rot(i.i_s);
    let psi = rot(model_rotor_flux(drive, b));
    Row {
        t,
        speed_ref: drive.speed_reference().omega as f64,
        speed: b.plant.speed(),
        pos_ref: drive.position_reference().theta as f64,
        pos: b.plant.position(),
        i_sd_ref: tel.i_dq_ref.d as f64,
        i_sd: i_dq[0],
        i_sq_ref: tel.i_dq_ref.q as f64,
        i_sq: i_dq[1],
        i_abc: b.plant.phase_currents(),
        flux_rd: psi[0],
        flux_rq: psi[1],
        flux_est: tel.psi_rd_est as f64,
        torque: b.plant.torque(),
        load_torque: b.plant.load_torque(),
        u_sd: tel.u_dq.d as f64,
        u_sq: tel.u_dq.q as f64,
        duty: [
            tel.duties[0] as f64,
            tel.duties[1] as f64,
            tel.duties[2] as f64,
        ],
        s_speed: tel.s_speed as f64,
        s_pos: tel.s_position as f64,
        s_d: tel.s_dq.d as f64,
        s_q: tel.s_dq.q as f64,
        u_dc: b.plant.u_dc(),
        mode: tel.mode,
        r_r_est: tel.r_r_est as f64,
        r_r_gate: tel.r_r_gate,
    }
}
