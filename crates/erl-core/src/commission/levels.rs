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
