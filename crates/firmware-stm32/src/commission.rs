//! Commissioning on the board: erl-core's sequence
//! ([`erl_core::commission::sequence`]) between the console and a periodic
//! context.
//!
//! # Design
//! [`Commissioning`] holds the running [`Sequence`]. It is shared between
//! two contexts, neither of them the current-loop interrupt:
//!
//! - a periodic one, once per PWM period after the current loop (on the
//!   board an RTIC task just below the current loop's priority, spawned by
//!   it; on the virtual board the period's hook): [`Commissioning::poll`]
//!   runs [`Sequence::advance`] under the drive's lock, short by
//!   construction (it copies a finished stage's outcome, steps the
//!   mechanical stage, applies what an evaluation prepared);
//! - the console, at low priority: it starts and aborts the sequence,
//!   reports its progress, and runs the long evaluations (the standstill
//!   fits, the gain designs; milliseconds on the M4F):
//!   [`Commissioning::job`] copies the sequence out (a short lock),
//!   [`Sequence::evaluate`] runs on the copy with no lock held, and
//!   [`Commissioning::finish_job`] puts it back, unless the sequence was
//!   aborted or has failed meanwhile (a generation number tells).
//!
//! The current-loop interrupt is therefore held off only for
//! [`Sequence::advance`], never for an evaluation.

use erl_core::commission::Stage;
use erl_core::commission::sequence::{Progress, Sequence};
use erl_core::design::Board;
use erl_core::{Drive, DriveSettings, VoltageLimit};

use crate::console::DriveAccess;
use crate::profile::BoardProfile;

/// The running commissioning, shared by the console and the periodic
/// context (see the module's documentation).
#[derive(Debug, Default)]
pub struct Commissioning {
    seq: Option<Sequence>,
    generation: u32,
}

impl Commissioning {
    /// Nothing running.
    pub const fn new() -> Self {
        Self {
            seq: None,
            generation: 0,
        }
    }

    /// A sequence is running or has finished and not yet been reported.
    pub fn is_active(&self) -> bool {
        self.seq.is_some()
    }

    /// Starts `seq` (replacing any other).
    pub fn start(&mut self, seq: Sequence) {
        self.seq = Some(seq);
        self.generation = self.generation.wrapping_add(1);
    }

    /// Forgets the sequence (the caller stops the drive).
    pub fn abort(&mut self) {
        self.seq = None;
        self.generation = self.generation.wrapping_add(1);
    }

    /// The periodic part, once per PWM period: [`Sequence::advance`] with
    /// the drive (short). True while a sequence runs.
    pub fn poll(&mut self, drive: &mut impl DriveAccess) -> bool {
        match &mut self.seq {
            Some(s) if !s.is_finished() => {
                drive.with(|d| s.advance(d));
                true
            }
            _ => false,
        }
    }

    /// The stage running (or the last one), if a sequence is active.
    pub fn stage(&self) -> Option<Stage> {
        self.seq.as_ref().map(Sequence::stage)
    }

    /// A copy of the sequence when an outcome waits for
    /// [`Sequence::evaluate`], with the generation to hand back.
    pub fn job(&self) -> Option<(u32, Sequence)> {
        match &self.seq {
            Some(s) if s.needs_evaluation() => Some((self.generation, *s)),
            _ => None,
        }
    }

    /// Puts an evaluated copy back, if the same sequence still waits for
    /// it (not aborted, restarted or failed since [`job`](Self::job)).
    pub fn finish_job(&mut self, generation: u32, seq: Sequence) {
        if generation == self.generation
            && let Some(s) = &mut self.seq
            && s.needs_evaluation()
        {
            *s = seq;
        }
    }

    /// The outcome of a finished sequence, which is then forgotten.
    pub fn take_finished(&mut self) -> Option<Progress> {
        let p = self.seq.as_ref()?.outcome()?;
        self.seq = None;
        Some(p)
    }
}

/// The console context's part: when an outcome waits, the sequence is
/// copied out (a short access), [`Sequence::evaluate`]d with nothing held,
/// and put back. True if it evaluated something.
pub fn evaluate_pending(access: &mut impl DriveAccess) -> bool {
    let Some(Some((generation, mut seq))) = access.commissioning(|c| c.job()) else {
        return false;
    };
    seq.evaluate();
    access.commissioning(|c| c.finish_job(generation, seq));
    true
}

/// The board as the design sees it, from the profile and the settings in
/// use, with the bus `u_dc` (V) measured when commissioning starts:
/// - the continuous current limit: the software trip over 1.5 (the smaller
///   of the profile's and the settings'), as host-sim's `commission`
///   assumes without `[commission] i_max`;
/// - the period, the delay, the encoder counts, the voltage circle and the
///   fault limits: the settings';
/// - the current-sensor noise: one ADC code (A), the profile's resolution
///   (the board's noise is not measured);
/// - the dead time: the profile's.
pub fn board_of(profile: &BoardProfile, s: &DriveSettings, u_dc: f32) -> Board {
    let trip = if profile.i_phase_max < s.limits.i_phase_max {
        profile.i_phase_max
    } else {
        s.limits.i_phase_max
    };
    Board {
        u_dc,
        i_max: trip / 1.5,
        t_s: s.t_s,
        delay: s.delay,
        encoder_counts_per_rev: s.encoder_counts_per_rev,
        current_noise_rms: libm::fabsf(profile.amps_per_code()),
        voltage_fraction: match s.voltage_limit {
            VoltageLimit::DPriority { fraction } => fraction,
            VoltageLimit::Hexagon => 1.0,
        },
        dead_time: profile.dead_time_ns as f32 * 1e-9,
        limits: s.limits,
    }
}

/// The drive and the commissioning together, as the console reaches them
/// on the host (the tests, the virtual board); the firmware has its own
/// pair of RTIC locks.
pub struct WithCommissioning<'a> {
    /// The drive.
    pub drive: &'a mut Drive,
    /// The commissioning.
    pub commissioning: &'a mut Commissioning,
}

impl DriveAccess for WithCommissioning<'_> {
    fn with<R>(&mut self, f: impl FnOnce(&mut Drive) -> R) -> R {
        f(self.drive)
    }

    fn commissioning<R>(&mut self, f: impl FnOnce(&mut Commissioning) -> R) -> Option<R> {
        Some(f(self.commissioning))
    }
}
