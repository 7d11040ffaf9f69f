//! The firmware's conversions against the vendor's formulas as written in
//! the vendor's files: every constant here is typed from ST's documents
//! (X-CUBE-MCSDK 5.4.3, `Utilities/PC_Software/STMCWB/assets/xml/board/power/`
//! and `Middlewares/ST/MotorControl/MCSDK/MCLib/G4xx/Src/r3_2_g4xx_pwm_curr_fdbk.c`),
//! none is read from the profile's fields.

use firmware_stm32::profile::{BoardProfile, STEVAL_IHM023V3, STEVAL_IHM023V3_LV, STEVAL_IPM15B};

/// NUCLEO-G474RE: 12-bit ADC, VREF+ = 3.3 V.
const LSB_V: f64 = 3.3 / 4095.0;
/// Codes the tests convert.
const CODES: [u16; 7] = [1, 400, 1200, 2048, 2500, 3600, 4094];

/// What one board's documents say.
struct Doc {
    /// "Shunt resistor(s) value" (Ω).
    shunt: f64,
    /// "Amplifying network gain".
    gain: f64,
    /// "SettParamGain - Input" R1..R5 (Ω), Vm (V), and whether R3 is used.
    r: [f64; 5],
    vm: f64,
    r3_used: bool,
    /// Bus "R1", "R2" (kΩ).
    bus_r1: f64,
    bus_r2: f64,
    /// "Temperature sensing - V0" (mV), "T0" (°C), "Ratio V/T" (mV/°C).
    v0_mv: f64,
    t0: f64,
    ratio_mv: f64,
    /// "Max working temperature on sensor" (°C).
    t_max: f64,
    /// "Comparator threshold" (V), "Over current network gain" (V/A),
    /// "Expected over-current threshold" (A).
    comp_v: f64,
    oc_gain: f64,
    oc_expected: f64,
    /// "Min dead-time" (ns), "Tnoise", "Trise" (ns).
    dead_min: u32,
    t_noise: u32,
    t_rise: u32,
}

/// STEVAL-IHM023V3-3Sh-HV.xml (the LV file repeats these values).
const IHM023V3: Doc = Doc {
    shunt: 0.15,
    gain: 1.7,
    r: [1000.0, 3300.0, 820.0, 1000.0, 3300.0],
    vm: 3.3,
    r3_used: true,
    bus_r1: 940.0,
    bus_r2: 7.5,
    v0_mv: 875.0,
    t0: 25.0,
    ratio_mv: 28.0,
    t_max: 70.0,
    comp_v: 0.5,
    oc_gain: 0.08,
    oc_expected: 6.25,
    dead_min: 700,
    t_noise: 2000,
    t_rise: 2000,
};

/// STEVAL-IPM15B-3Sh.xml.
const IPM15B: Doc = Doc {
    shunt: 0.04,
    gain: 2.1,
    r: [1000.0, 2100.0, 1000.0, 1000.0, 2100.0],
    vm: 1.6,
    r3_used: false,
    bus_r1: 940.0,
    bus_r2: 7.5,
    v0_mv: 1400.0,
    t0: 25.0,
    ratio_mv: 19.0,
    t_max: 70.0,
    comp_v: 0.52,
    oc_gain: 0.04,
    oc_expected: 13.0,
    dead_min: 700,
    t_noise: 2000,
    t_rise: 1500,
};

impl Doc {
    /// The amplifier's output at zero shunt voltage: the bias network (R1
    /// from the shunt, R2 from Vm, R3 to ground if used, into the
    /// non-inverting input) times the stage gain 1 + R5/R4.
    fn bias_v(&self) -> f64 {
        let [r1, r2, r3, r4, r5] = self.r;
        let g3 = if self.r3_used { 1.0 / r3 } else { 0.0 };
        (self.vm / r2) / (1.0 / r1 + 1.0 / r2 + g3) * (1.0 + r5 / r4)
    }

    /// ST: "Ia = PhaseAOffset - ADC converted value", in amperes: the code
    /// below the zero-current code, times one code's volts over R·G.
    fn amps(&self, offset_code: f64, code: u16) -> f64 {
        (offset_code - code as f64) * LSB_V / (self.shunt * self.gain)
    }
}

fn check(p: &BoardProfile, d: &Doc) {
    let offset = d.bias_v() / LSB_V;
    for c in CODES {
        let fw = p.current(c) as f64;
        let st = d.amps(offset, c);
        assert!(
            (fw - st).abs() < 2e-3 + 1e-3 * st.abs(),
            "{} code {c}: firmware {fw} A, ST {st} A",
            p.id
        );
        // Bus: V_bus = V_pin · (R1 + R2)/R2.
        let st = c as f64 * LSB_V * (d.bus_r1 + d.bus_r2) / d.bus_r2;
        let fw = p.bus_voltage(c) as f64;
        assert!(
            (fw - st).abs() < 1e-4 * st,
            "{} bus code {c}: {fw} V, ST {st} V",
            p.id
        );
        // Temperature: T = T0 + (V − V0)/(V/T ratio).
        let v_mv = c as f64 * LSB_V * 1000.0;
        let st = d.t0 + (v_mv - d.v0_mv) / d.ratio_mv;
        let fw = p.temperature(c).expect("a code inside the rails") as f64;
        assert!(
            (fw - st).abs() < 1e-3 * (1.0 + st.abs()),
            "{} temperature code {c}: {fw}, ST {st}",
            p.id
        );
    }
    // One code more is less current (the inverted sense), by one LSB/(R·G).
    let step = (p.current(2001) - p.current(2000)) as f64;
    assert!(
        (step + LSB_V / (d.shunt * d.gain)).abs() < 1e-6,
        "{} {step}",
        p.id
    );
    // The hardware trip is ST's comparator threshold over its network gain.
    assert!((d.comp_v / d.oc_gain - d.oc_expected).abs() < 1e-9);
    assert!(
        (p.i_hw_trip as f64 - d.oc_expected).abs() < 1e-6,
        "{}",
        p.id
    );
    assert!((p.i_phase_max as f64) < d.oc_expected);
    assert!(p.temperature_max as f64 <= d.t_max);
    assert!(p.dead_time_ns >= d.dead_min);
    assert_eq!(
        (p.t_noise_ns, p.t_rise_ns),
        (d.t_noise, d.t_rise),
        "{}",
        p.id
    );
}

#[test]
fn steval_ihm023v3_converts_as_st_documents() {
    // The network gives the documented gain: 1.705 ≈ "1.7".
    let [r1, r2, r3, r4, r5] = IHM023V3.r;
    let g = (1.0 / r1) / (1.0 / r1 + 1.0 / r2 + 1.0 / r3) * (1.0 + r5 / r4);
    assert!((g - IHM023V3.gain).abs() < 0.01, "{g}");
    check(&STEVAL_IHM023V3, &IHM023V3);
    // HV: "Max rated voltage" 350 (the trip), UM1823 "125 VDC to 400 VDC".
    assert_eq!(STEVAL_IHM023V3.u_dc_max, 350.0);
    assert_eq!(STEVAL_IHM023V3.u_dc_rated, [125.0, 400.0]);
}

#[test]
fn steval_ihm023v3_lv_converts_as_st_documents() {
    check(&STEVAL_IHM023V3_LV, &IHM023V3);
    // -3Sh-LV.xml: "Max rated voltage" 32, "Min rated voltage" 18,
    // dc_input_voltage max 35 (UM1823: "up to 35 VDC").
    assert_eq!(STEVAL_IHM023V3_LV.u_dc_max, 32.0);
    assert_eq!(STEVAL_IHM023V3_LV.u_dc_rated, [18.0, 35.0]);
}

#[test]
fn steval_ipm15b_converts_as_st_documents() {
    // Without R3 the network's gain is exactly the documented 2.1.
    let [r1, r2, _, r4, r5] = IPM15B.r;
    let g = r2 / (r1 + r2) * (1.0 + r5 / r4);
    assert!((g - IPM15B.gain).abs() < 1e-9, "{g}");
    check(&STEVAL_IPM15B, &IPM15B);
    // "Max rated voltage" 400; dc_input_voltage 125..400.
    assert_eq!(STEVAL_IPM15B.u_dc_max, 400.0);
    // Both driver inputs "Active high".
    assert_eq!(
        [
            STEVAL_IPM15B.low_side_active_low,
            STEVAL_IHM023V3.low_side_active_low
        ],
        [false, true]
    );
}
