//! Checked parameters: settings are checked once into [`Valid`] settings, and only valid
//! settings construct a learner or a babbler (as linfa's `ParamGuard` does).

use crate::error::Result;
use serde::{Deserialize, Deserializer, Serialize};
use std::ops::Deref;

/// Settings that can be checked against their allowed ranges.
///
/// ```
/// use skill_babbling::core::{BabblingParams, Check};
///
/// let ok = BabblingParams::new(10, 0.075).check()?; // Valid<BabblingParams>
/// assert_eq!(ok.rollouts, 10);
/// let err = BabblingParams::new(0, 0.075).check().unwrap_err();
/// assert!(err.to_string().contains("rollouts"), "{err}"); // names the setting
/// # Ok::<(), skill_babbling::Error>(())
/// ```
pub trait Check: Sized {
    /// Checks every setting, naming the first one out of range.
    fn check_ref(&self) -> Result<()>;

    /// Checks the settings and wraps them as [`Valid`], the only form components accept.
    fn check(self) -> Result<Valid<Self>> {
        self.check_ref()?;
        Ok(Valid(self))
    }
}

/// Settings as a constructor takes them: checked ([`Valid`]) or not yet (then checked when
/// the constructor runs, so that the error names the setting there).
pub trait IntoValid<P> {
    /// The settings, checked.
    fn into_valid(self) -> Result<Valid<P>>;
}

impl<P: Check> IntoValid<P> for P {
    fn into_valid(self) -> Result<Valid<P>> {
        self.check()
    }
}

impl<P: Check> IntoValid<P> for Valid<P> {
    fn into_valid(self) -> Result<Valid<P>> {
        Ok(self)
    }
}

/// Settings that passed [`Check::check`]; read them through `Deref`.
///
/// Deserialising a `Valid<P>` checks the settings again, so a file cannot smuggle in a value
/// that the constructor would have refused.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Valid<P>(P);

impl<P> Valid<P> {
    /// The checked settings, unwrapped (to change them and check again).
    pub fn into_inner(self) -> P {
        self.0
    }
}

impl<P> Deref for Valid<P> {
    type Target = P;
    fn deref(&self) -> &P {
        &self.0
    }
}

impl<'de, P: Deserialize<'de> + Check> Deserialize<'de> for Valid<P> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        P::deserialize(deserializer)?
            .check()
            .map_err(serde::de::Error::custom)
    }
}
