//! Pin routing of the NUCLEO-G474RE to ST's 34-pin motor-control connector
//! through the X-NUCLEO-IHM09M1: the board profile's
//! [`PinMap`](crate::profile::PinMap), [`IHM09M1_ON_NUCLEO_G474RE`](crate::profile::IHM09M1_ON_NUCLEO_G474RE),
//! which `init` implements (checked at compile time). Each MCU pin's
//! alternate function was checked against `stm32-metapac` 21.0.0
//! (`chips/stm32g474re` → `metadata_0363.rs`): PA8/PA9/PA10 TIM1_CH1/2/3
//! AF6, PA7/PB0/PB1 TIM1_CH1N/2N/3N AF6, PA6 TIM1_BKIN AF6, PA11
//! TIM1_BKIN2 AF12. The routing through the adapter follows ST's
//! Nucleo-64 motor-control defaults (docs/boards.md, "Pin routing"); UM1970's
//! table was not available: continuity-check before power.
//!
//! | signal | MC connector | MCU pin | function |
//! |---|---|---|---|
//! | PWM U high / low | 3 / 5 | PA8 / PA7 | TIM1_CH1 / CH1N |
//! | PWM V high / low | 7 / 9 | PA9 / PB0 | TIM1_CH2 / CH2N |
//! | PWM W high / low | 11 / 13 | PA10 / PB1 | TIM1_CH3 / CH3N |
//! | emergency stop (overcurrent) | 1 | PA6 and PA11 | TIM1_BKIN / BKIN2, active low |
//! | current phase A / B / C | 15 / 17 / 19 | PA0 / PC1 / PC0 | ADC1_IN1 / ADC2_IN7 / ADC1_IN6 |
//! | bus voltage | 14 | PA1 | ADC1_IN2 |
//! | NTC bypass relay (inrush limiter) | 21 | PC10 | GPIO output |
//! | heatsink temperature | 26 | PC2 | ADC2_IN8 |
//! | encoder A / B | 31 / 33 | PA15 / PB3 | TIM2_CH1 / CH2 |
//! | encoder Z | 34 | PB10 | (not used by the drive) |
//! | (held inputs, pull-up) | – | PB12–PB15 | never driven |
//! | UART (ST-LINK VCP) | – | PA2 / PA3 | LPUART1 TX / RX |
//! | LED LD2 | – | PA5 | GPIO |

/// Injected ranks on ADC1: phase A, phase C, bus voltage.
pub const ADC1_RANKS: usize = 3;
/// Injected ranks on ADC2: phase B, temperature.
pub const ADC2_RANKS: usize = 2;
