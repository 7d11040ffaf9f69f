//! The shipped board profiles and their pin map, each value with its source
//! (the tags are listed in the module above).

use super::{BoardProfile, InrushLimiter, PinMap, TemperatureSensor};

/// The routing of the NUCLEO-G474RE to the 34-pin MC connector through the
/// X-NUCLEO-IHM09M1, as far as ST's data supports it (`docs/boards.md`,
/// "Pin routing": UM1970's own table was not available; continuity-check
/// before power).
pub const IHM09M1_ON_NUCLEO_G474RE: PinMap = PinMap {
    // [G431RB] "DIO - MCT - Pin - CH1/CH2/CH3" default A8, A9, A10.
    pwm_high: ["PA8", "PA9", "PA10"],
    // [G431RB] "DIO - MCT - Pin - CH1N" A7, "CH2N" B0, "CH3N" B1 (the same
    // defaults in NUCLEO-F303RE/F401RE/F446RE/L476RG.xml).
    pwm_low: ["PA7", "PB0", "PB1"],
    // NUCLEO-F401RE/F446RE.xml default BKIN "A6"; ST's NUCLEO-G431RB +
    // IHM08M1 demo: "PA6 … TIM1_BKIN".
    fault_bkin: "PA6",
    // [G431RB] "DIO - MCT - Pin - BKIN" default A11 (TIM1_BKIN2 on G4).
    fault_bkin2: "PA11",
    // NUCLEO-F303RE.xml: phase U "ADC1_IN1 (A0)", V "ADC12_IN7 (C1)",
    // W "ADC12_IN6 (C0)".
    current: ["PA0", "PC1", "PC0"],
    // NUCLEO-F303RE.xml: bus "ADC1_IN2 (A1)".
    bus_voltage: "PA1",
    // NUCLEO-F303RE.xml: temperature "ADC12_IN8 (C2)".
    temperature: "PC2",
    // [G431RB] encoder TIM2 "A15", "B3"; Hall CH3 "B10".
    encoder: ["PA15", "PB3", "PB10"],
    // [G431RB] "DIO - ICL - Port" GPIOC, "Pin" C10.
    inrush: "PC10",
    held_inputs: ["PB12", "PB13", "PB14", "PB15"],
};

/// ST's STEVAL-IHM023V3 (1 kW, STGP10H60DF IGBTs with L6390 drivers, three
/// shunts) in its high-voltage configuration, behind the X-NUCLEO-IHM09M1
/// on a NUCLEO-G474RE. Values from ST's data, not measured on a board.
pub const STEVAL_IHM023V3: BoardProfile = BoardProfile {
    name: "STEVAL-IHM023V3 (HV) + X-NUCLEO-IHM09M1 + NUCLEO-G474RE",
    id: "steval-ihm023v3",
    // [WB-HV] "Shunt resistor(s) value" = "0.15"; [DEMO] .stmcx "0.15".
    shunt: 0.15,
    // [WB-HV] "Amplifying network gain" = "1.7".
    amp_gain: 1.7,
    // [R3G4] "Ia = PhaseAOffset - ADC converted value".
    sense_inverted: true,
    // Derived from [WB-HV] "SettParamGain" R1 = 1000, R2 = 3300, R3 = 820,
    // R4 = 1000, R5 = 3300, Vm = 3.3: V+ = (Vs/R1 + Vm/R2)/(1/R1 + 1/R2 +
    // 1/R3), ×(1 + R5/R4) = 1.705·Vs + 1.705 V (gain 1.705 ≈ ST's 1.7).
    amp_bias: 1.705,
    // NUCLEO-G474RE: VDDA = VREF+ = 3.3 V; 12-bit ADC.
    v_ref: 3.3,
    adc_max: 4095,
    // [WB-HV] "R1" = "940" (kΩ), "R2" = "7.5" (kΩ): 7.5/947.5 = 1/126.33;
    // [DEMO] .stmcx "Bus voltage divider" = "126.33333333333333".
    bus_divider: 7.5 / 947.5,
    // [WB-HV] "Min dead-time" = "700" ns; [DEMO] "Dead time" = "800". 1 µs
    // keeps 300 ns of margin.
    dead_time_ns: 1000,
    min_dead_time_ns: 700,
    // [WB-HV] "Tnoise" = "2000", "Trise" = "2000" (ns).
    t_noise_ns: 2000,
    t_rise_ns: 2000,
    // [WB-HV] "U/V/W Driver Low side driving signal polarity" = 0 "Active
    // low", high side = 1 "Active high"; [DEMO] OCNPolarity LOW.
    low_side_active_low: true,
    // [L6390] Table 8: LIN has a pull-up (its logic-0 input current is the
    // pull-up's), HIN a pull-down (its logic-1 current): an undriven input
    // is off.
    gate_inputs_pulled_off: true,
    // [MCT] CHARGE_BOOT_CAP_MS = 10.
    bootstrap_charge_ms: 10,
    pwm_hz: 5000,
    // [WB-HV] "Expected over-current threshold" = "6.25" (A).
    i_hw_trip: 6.25,
    // [PROF] "Output peak current" max "6.5" (A).
    i_rated_peak: 6.5,
    // 90 % of the hardware trip: the software trip acts first.
    i_phase_max: 5.6,
    // [WB-HV] "Max rated voltage" = "350" V; the trip is at ST's rating,
    // inside UM1823's 400 V.
    u_dc_max: 350.0,
    // [WB-HV] "Min rated voltage" = "125" V, less 10 % for ripple.
    u_dc_min: 112.0,
    // [UM1823] / [WB-HV] dc_input_voltage min "125" max "400"; [PROF] "Bus
    // voltage" 125..400.
    u_dc_rated: [125.0, 400.0],
    // [WB-HV] "Temperature sensing - V0" = "875" mV, "T0" = "25", "Ratio
    // V/T" = "28" mV/°C.
    temperature_sensor: TemperatureSensor::Linear {
        v0: 0.875,
        t0: 25.0,
        slope: 0.028,
    },
    // [WB-HV] "Max working temperature on sensor" = "70" °C.
    temperature_max: 70.0,
    // [WB-HV] "Inrush current limiter enable" = "true", polarity = 0 "Active
    // low"; [DEMO] drives M1_ICL_SHUT_OUT low at init. The settle time is
    // this project's choice (not found in ST's data).
    inrush: Some(InrushLimiter {
        active_low: true,
        settle_ms: 100,
    }),
    encoder_lines: 2500,
    pins: &IHM09M1_ON_NUCLEO_G474RE,
};

/// The STEVAL-IHM023V3 reconfigured for low-voltage DC ([UM1823]: "up to
/// 35 VDC"); ST's LV description rates it 18–32 V, nominal 24 V. Everything
/// else as [`STEVAL_IHM023V3`] ([WB-LV] repeats the HV values).
pub const STEVAL_IHM023V3_LV: BoardProfile = BoardProfile {
    name: "STEVAL-IHM023V3 (LV, <=35 V) + X-NUCLEO-IHM09M1 + NUCLEO-G474RE",
    id: "steval-ihm023v3-lv",
    // [WB-LV] "Max rated voltage" = "32".
    u_dc_max: 32.0,
    // [WB-LV] "Min rated voltage" = "18", less 10 %.
    u_dc_min: 16.2,
    // [WB-LV] "Min rated voltage" = "18"; [WB-LV] dc_input_voltage max "35"
    // and [UM1823] "up to 35 VDC".
    u_dc_rated: [18.0, 35.0],
    ..STEVAL_IHM023V3
};

/// ST's STEVAL-IPM15B (STGIB15CH60TS-L, 15 A / 600 V SLLIMM IPM, three
/// shunts) behind the X-NUCLEO-IHM09M1 on a NUCLEO-G474RE: the board that
/// can drive the paper's 3 kW motor. Values from ST's data, not measured.
pub const STEVAL_IPM15B: BoardProfile = BoardProfile {
    name: "STEVAL-IPM15B + X-NUCLEO-IHM09M1 + NUCLEO-G474RE",
    id: "steval-ipm15b",
    // [WB-IPM15B] "Shunt resistor(s) value" = "0.04".
    shunt: 0.04,
    // [WB-IPM15B] "Amplifying network gain" = "2.1".
    amp_gain: 2.1,
    // [R3G4]: the same driver, the same low-side shunts.
    sense_inverted: true,
    // Derived from [WB-IPM15B] "SettParamGain" R1 = 1000, R2 = 2100, R4 =
    // 1000, R5 = 2100, R3 unused, Vm = 1.6: (Vs·R2 + Vm·R1)/(R1 + R2)·(1 +
    // R5/R4) = 2.1·Vs + 1.6 V (gain exactly ST's 2.1).
    amp_bias: 1.6,
    v_ref: 3.3,
    adc_max: 4095,
    // [WB-IPM15B] "R1" = "940", "R2" = "7.5", "Bus voltage divider" "126".
    bus_divider: 7.5 / 947.5,
    // [WB-IPM15B] "Min dead-time" = "700" ns.
    dead_time_ns: 1000,
    min_dead_time_ns: 700,
    // [WB-IPM15B] "Tnoise" = "2000", "Trise" = "1500" (ns).
    t_noise_ns: 2000,
    t_rise_ns: 1500,
    // [WB-IPM15B] "U/V/W Driver High side" and "Low side driving signal
    // polarity" = 1 "Active high".
    low_side_active_low: false,
    // [SLLIMM] the SLLIMM inputs' pull-downs (about 375 kΩ, 40 µA at
    // 15 V): an undriven input is off.
    gate_inputs_pulled_off: true,
    // [MCT] CHARGE_BOOT_CAP_MS = 10.
    bootstrap_charge_ms: 10,
    pwm_hz: 5000,
    // [WB-IPM15B] "Expected over-current threshold" = "13" (comparator
    // "0.52" V over "Over current network gain" "0.04" V/A).
    i_hw_trip: 13.0,
    // [WB-IPM15B] features output_current max "15"; [PROF] "Output peak
    // current" max "20" A. The IPM's 15 A is the rating used.
    i_rated_peak: 15.0,
    // Below the 13 A hardware trip.
    i_phase_max: 12.0,
    // [WB-IPM15B] "Max rated voltage" = "400"; dc_input_voltage max "400".
    u_dc_max: 400.0,
    // [WB-IPM15B] dc_input_voltage min "125", less 10 %.
    u_dc_min: 112.0,
    // [WB-IPM15B] dc_input_voltage 125..400; [PROF] "Bus voltage" 125..400.
    u_dc_rated: [125.0, 400.0],
    // [WB-IPM15B] "Temperature sensing - V0" = "1400" mV, "T0" = "25",
    // "Ratio V/T" = "19" mV/°C.
    temperature_sensor: TemperatureSensor::Linear {
        v0: 1.4,
        t0: 25.0,
        slope: 0.019,
    },
    // [WB-IPM15B] "Max working temperature on sensor" = "70" °C.
    temperature_max: 70.0,
    // [WB-IPM15B] "Inrush current limiter enable" = "false".
    inrush: None,
    encoder_lines: 2500,
    pins: &IHM09M1_ON_NUCLEO_G474RE,
};

/// The STEVAL-IPM15B for its first spin from a bench supply: everything as
/// [`STEVAL_IPM15B`] but the bus range. The IPM's gate drive runs from its
/// own 15 V VCC, so the power stage switches at any bus voltage; the limit
/// is this project's choice, not ST's: 60 V, the extra-low-voltage DC limit
/// under which the bus is safe to touch, with the trip below it. The
/// current limits stay the board's; the motor-versus-board check then
/// bounds the speed the bus can reach.
pub const STEVAL_IPM15B_LV: BoardProfile = BoardProfile {
    name: "STEVAL-IPM15B (bench supply, <=60 V) + X-NUCLEO-IHM09M1 + NUCLEO-G474RE",
    id: "steval-ipm15b-lv",
    // 60 V ELV limit (the bus must never reach it: the trip is 4 V below).
    u_dc_max: 56.0,
    // 20 V less 10 %.
    u_dc_min: 18.0,
    u_dc_rated: [20.0, 60.0],
    ..STEVAL_IPM15B
};
