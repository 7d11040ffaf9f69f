//! The one step shape every controller has.
//!
//! A controller's period is two calls:
//! 1. [`Controller::output`] from the state and this period's input, without
//!    changing the state;
//! 2. [`Controller::update`] with what became of that output downstream (the
//!    [`Controller::Realized`] value: the limited current reference, the
//!    voltage the modulator realized), which advances the state.
//!
//! Anti-windup therefore always lives in `update`, and always sees the output
//! that was actually realized, never a guess made before the limit. The
//! stateless controllers ([`PositionSmc`](crate::position::PositionSmc),
//! [`CurrentSmc`](crate::current::CurrentSmc)) have `State = ()` and an
//! `update` that does nothing, so the drive calls every loop the same way.

/// A sampled controller: `output`, then `update` with the realized output.
pub trait Controller {
    /// What the controller remembers between periods.
    type State;
    /// One period's inputs.
    type Input;
    /// What the controller asks for.
    type Output;
    /// What became of the output downstream (limits, modulator).
    type Realized;

    /// The output for the present state and input; the state is unchanged.
    fn output(&self, st: &Self::State, x: &Self::Input) -> Self::Output;

    /// Advances the state with the input of this period and the realized
    /// output (the anti-windup).
    fn update(&self, st: &mut Self::State, x: &Self::Input, realized: &Self::Realized);
}
