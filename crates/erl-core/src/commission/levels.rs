//! The DC levels' running sums and the settling test of the standstill
//! stage.

/// The sums of one DC level, from the sample its target was set.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct LevelSums {
    pub n: f64,
    /// Σ V_k (V), the voltage applied over interval k.
    pub sv: f64,
    /// Σ (k + ½)·V_k.
    pub skv: f64,
    /// Σ i_k (A), the interval's mean current.
    pub si: f64,
    /// Σ (k + ½)·i_k.
    pub ski: f64,
    /// Samples with a positive current (the reversal's, before it crosses
    /// zero).
    pub n_pos: f64,
}

impl LevelSums {
    pub fn add(&mut self, v: f64, i: f64) {
        let k = self.n + 0.5;
        self.n += 1.0;
        self.sv += v;
        self.skv += k * v;
        self.si += i;
        self.ski += k * i;
        if i > 0.0 {
            self.n_pos += 1.0;
        }
    }

    /// The mean rise time of the voltage above its final value `v_end`
    /// (steps): for an exponential tail, its time constant.
    pub fn voltage_moment(&self, v_end: f64) -> Option<f64> {
        let area = self.sv - self.n * v_end;
        if !(area.abs() > 1e-9 * self.n * v_end.abs().max(1.0)) {
            return None;
        }
        Some((self.skv - v_end * 0.5 * self.n * self.n) / area)
    }
}

/// A finished level: its sums and its final window's means.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Level {
    pub sums: LevelSums,
    /// Mean voltage (V) and current (A) of the final window.
    pub v: f64,
    pub i: f64,
}

/// Running means over windows, and the settling test.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Windows {
    pub v: f64,
    pub i: f64,
    pub n: u32,
    pub count: u32,
    pub last: Option<(f64, f64)>,
}

impl Windows {
    /// Adds a sample; at the end of a window returns (previous window's mean
    /// voltage, this window's means).
    pub fn add(&mut self, v: f64, i: f64, len: u32) -> Option<(Option<f64>, f64, f64)> {
        self.v += v;
        self.i += i;
        self.n += 1;
        if self.n < len {
            return None;
        }
        let n = f64::from(self.n);
        let (mv, mi) = (self.v / n, self.i / n);
        let prev = self.last.map(|p| p.0);
        *self = Self {
            count: self.count + 1,
            last: Some((mv, mi)),
            ..Self::default()
        };
        Some((prev, mv, mi))
    }
}

/// The final mean of a level, taken over windows that begin once the level
/// has been found steady: the stopping rule looks at the window means, so a
/// mean it has stopped on is biased in the direction that makes the level
/// look settled (a high final voltage lowers the voltage's first moment and
/// ends the level early), and that bias would enter every chord's lag
/// through the level's residual, amplified by the level's length.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct FinalMean {
    /// Windows to average (a quarter of those the level took to settle).
    pub len: u32,
    pub v: f64,
    pub i: f64,
    pub n: u32,
}

impl FinalMean {
    /// Adds a window's means; `Some((v, i))` once `len` windows are in.
    pub fn add(&mut self, v: f64, i: f64) -> Option<(f64, f64)> {
        self.v += v;
        self.i += i;
        self.n += 1;
        if self.n < self.len {
            return None;
        }
        let n = f64::from(self.n);
        Some((self.v / n, self.i / n))
    }
}

/// The settling tolerance of a window mean of `v` volts: 5 mV, or 0.02 %
/// of a large voltage.
pub(super) fn settle_tolerance(v: f64) -> f64 {
    0.005f64.max(2e-4 * v.abs())
}

/// The levels' steady voltage at a current, V(i): the piecewise-linear
/// interpolation of the finished up-levels' (Ī_k, v̄_k), k = 0..n, extended
/// beyond the last level along the last chord. It is R_s·i + g(i) with the
/// inverter's error g interpolated the same way, so v − V(i) is the flux's
/// rate without R_s being known yet. `None` below the first level's current
/// (where the inverter's error is not known) or with fewer than two levels.
pub(super) fn level_voltage(levels: &[Level], i: f64) -> Option<f64> {
    let first = levels.first()?;
    if i < first.i {
        return None;
    }
    // The segment that holds i, or the last one (extrapolation above).
    let mut pair = None;
    for w in levels.windows(2) {
        pair = Some(w);
        if i <= w[1].i {
            break;
        }
    }
    let [a, b] = pair? else { return None };
    let di = b.i - a.i;
    if !(di > 0.0) {
        return None;
    }
    Some(a.v + (b.v - a.v) * (i - a.i) / di)
}

/// The reversal's sums: from the top level to −I_max along ramps, with a
/// fast crossing of the band |i| < I₁ where the inverter's error is not
/// known. Outside the band the flux's rate is v − V(i) (positive currents)
/// or v + V(|i|) + δ (negative ones, δ = the reversed level's own steady
/// voltage plus the top level's: the inverter's error is odd up to that
/// asymmetry, and with it the steady tail at −I_max adds nothing); inside
/// it, v − R_s·i ∓ g₁ with the first level's residual, evaluated once R_s
/// is fitted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct ReversalSums {
    /// Σ(v − V(i)) over samples with i ≥ I₁ (V).
    pub pos: f64,
    /// Σ(v + V(|i|)) over samples with i ≤ −I₁ (V).
    pub neg: f64,
    /// Samples in `neg`.
    pub n_neg: f64,
    /// Σv over the band's samples (V).
    pub band_v: f64,
    /// Σi over the band's samples (A).
    pub band_i: f64,
    /// The band's samples with a positive current, and a negative one.
    pub band_pos: f64,
    /// See `band_pos`.
    pub band_neg: f64,
}

impl ReversalSums {
    /// Adds a sample: `v` (V) applied over the interval, `i` its mean
    /// current (A), against the finished up-levels.
    pub fn add(&mut self, levels: &[Level], v: f64, i: f64) {
        if let Some(vl) = level_voltage(levels, i) {
            self.pos += v - vl;
        } else if let Some(vl) = level_voltage(levels, -i) {
            self.neg += v + vl;
            self.n_neg += 1.0;
        } else {
            self.band_v += v;
            self.band_i += i;
            if i > 0.0 {
                self.band_pos += 1.0;
            } else {
                self.band_neg += 1.0;
            }
        }
    }

    /// The flux change of the reversal divided by T_s (V·periods): with
    /// the fitted `r_s` (Ω), the first level's residual `g1` (V) and the
    /// asymmetry `delta` (V).
    pub fn flux(&self, r_s: f64, g1: f64, delta: f64) -> f64 {
        self.pos + self.neg - self.n_neg * delta + self.band_v
            - r_s * self.band_i
            - g1 * (self.band_pos - self.band_neg)
    }
}

/// The balance of phases b and c over a window: the mean of i_b − i_c
/// against the mean of i_a.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Balance {
    gap: f64,
    ia: f64,
    n: f64,
    /// Windows in a row that showed an imbalance.
    pub strikes: u32,
}

impl Balance {
    /// Adds a sample of the three phase currents (A).
    pub fn add(&mut self, i_abc: [f32; 3]) {
        self.gap += f64::from(i_abc[1] - i_abc[2]);
        self.ia += f64::from(i_abc[0]);
        self.n += 1.0;
    }

    /// At the end of a window: the means (|gap|, |i_a|) (A), the sums
    /// cleared.
    pub fn take(&mut self) -> (f64, f64) {
        let n = self.n.max(1.0);
        let out = ((self.gap / n).abs(), (self.ia / n).abs());
        self.gap = 0.0;
        self.ia = 0.0;
        self.n = 0.0;
        out
    }
}

/// Blocks of window means a level's [`History`] keeps.
const BLOCKS: usize = 32;

/// A level's window means, kept in up to [`BLOCKS`] blocks whose length
/// doubles (adjacent blocks merged) whenever they fill: the means over the
/// level's third and fourth quarters at any length, in fixed memory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct History {
    sums: [f64; BLOCKS],
    len: usize,
    /// Windows per block.
    block: u32,
    /// The block being filled: its sum and windows.
    partial: f64,
    partial_n: u32,
}

impl Default for History {
    fn default() -> Self {
        Self {
            sums: [0.0; BLOCKS],
            len: 0,
            block: 1,
            partial: 0.0,
            partial_n: 0,
        }
    }
}

impl History {
    /// Adds a window's mean.
    pub fn push(&mut self, w: f64) {
        self.partial += w;
        self.partial_n += 1;
        if self.partial_n < self.block {
            return;
        }
        if let Some(s) = self.sums.get_mut(self.len) {
            *s = self.partial;
        }
        self.len += 1;
        self.partial = 0.0;
        self.partial_n = 0;
        // Full: merge pairs now, so that the next block is filled to the
        // new length (a block merged while half-filled would weigh half).
        if self.len == BLOCKS {
            for k in 0..BLOCKS / 2 {
                self.sums[k] = self.sums[2 * k] + self.sums[2 * k + 1];
            }
            self.len = BLOCKS / 2;
            self.block *= 2;
        }
    }

    /// The mean of the level's third quarter and of its fourth (by whole
    /// blocks; `None` before eight blocks).
    pub fn quarters(&self) -> Option<(f64, f64)> {
        let n = self.len;
        if n < 8 {
            return None;
        }
        let q = n / 4;
        // In the interrupt: `get` instead of a slice index, no panic path.
        let mean = |a: usize, b: usize| {
            let s: f64 = self.sums.get(a..b).unwrap_or(&[]).iter().sum();
            s / ((b - a) as f64 * f64::from(self.block))
        };
        Some((mean(n - 2 * q, n - q), mean(n - q, n)))
    }
}

#[cfg(test)]
mod tests {
    use super::History;

    #[test]
    fn history_quarters_of_a_constant_are_the_constant_at_every_length() {
        let mut h = History::default();
        for n in 1..5000 {
            h.push(102.7);
            if let Some((q3, q4)) = h.quarters() {
                assert!(
                    (q3 - 102.7).abs() < 1e-9 && (q4 - 102.7).abs() < 1e-9,
                    "{n}: {q3} {q4}"
                );
            } else {
                assert!(n < 8, "{n}");
            }
        }
    }

    #[test]
    fn history_quarters_of_a_ramp_are_its_quarter_means() {
        // w_j = j: the means over whole blocks of the third and fourth
        // quarters, a quarter of the history apart.
        let mut h = History::default();
        for j in 0..3000 {
            h.push(f64::from(j));
        }
        let (q3, q4) = h.quarters().unwrap();
        assert!(q4 > q3 && q4 < 3000.0 && q3 > 1000.0, "{q3} {q4}");
        // Blocks of 128 windows, 23 full (2944 windows): quarters of 5 blocks.
        let mean = |a: u32, b: u32| f64::from(a + b - 1) / 2.0;
        assert!((q4 - mean(18 * 128, 23 * 128)).abs() < 1e-9, "{q4}");
        assert!((q3 - mean(13 * 128, 18 * 128)).abs() < 1e-9, "{q3}");
    }
}
